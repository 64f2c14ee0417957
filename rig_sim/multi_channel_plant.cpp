#include "rig_sim/multi_channel_plant.hpp"

#include <stdexcept>
#include <utility>

#include "core/drive_check.hpp"

namespace rigloop::rig_sim {

std::string ToString(ChannelQuantity quantity) {
  switch (quantity) {
    case ChannelQuantity::kDisplacement:
      return "displacement";
    case ChannelQuantity::kForce:
      return "force";
    case ChannelQuantity::kAcceleration:
      return "acceleration";
  }
  return "unknown";
}

std::string UnitOf(ChannelQuantity quantity) {
  switch (quantity) {
    case ChannelQuantity::kDisplacement:
      return "m";
    case ChannelQuantity::kForce:
      return "N";
    case ChannelQuantity::kAcceleration:
      return "m/s^2";
  }
  return "";
}

void RequireSafeDrives(const Eigen::MatrixXd& drives, double sample_rate_hz,
                       double expected_rate_hz, const std::vector<DriveChannel>& channels) {
  if (drives.cols() != static_cast<Eigen::Index>(channels.size())) {
    throw std::invalid_argument("drive refused: " + std::to_string(drives.cols()) +
                                " drive channels given, the rig has " +
                                std::to_string(channels.size()));
  }
  for (Eigen::Index c = 0; c < drives.cols(); ++c) {
    const DriveChannel& channel = channels[static_cast<std::size_t>(c)];
    const Eigen::VectorXd column = drives.col(c);
    const core::DriveVerdict verdict =
        core::CheckDrive(column, sample_rate_hz, expected_rate_hz, channel.limits);
    if (!verdict.accepted) {
      throw std::invalid_argument("drive refused: " + channel.name + ": " + verdict.message);
    }
  }
}

SingleChannelAdapter::SingleChannelAdapter(std::shared_ptr<Plant> plant)
    : plant_(std::move(plant)) {
  if (plant_ == nullptr) throw std::invalid_argument("SingleChannelAdapter: no plant");
  drives_.push_back(DriveChannel{"drive", plant_->limits()});
  responses_.push_back(ResponseChannel{"displacement", ChannelQuantity::kDisplacement,
                                       plant_->measurement_noise_rms_m()});
}

MultiChannelResponse SingleChannelAdapter::Play(const Eigen::MatrixXd& drives,
                                                double sample_rate_hz,
                                                const PlayOptions& options) {
  RequireSafeDrives(drives, sample_rate_hz, plant_->sample_rate_hz(), drives_);
  const PlantResponse response = plant_->Play(drives.col(0), sample_rate_hz, options);
  MultiChannelResponse out;
  out.samples = response.displacement_m;
  out.stroke_limit_hit = response.stroke_limit_hit;
  out.valve_saturated = response.valve_saturated;
  return out;
}

}  // namespace rigloop::rig_sim
