#include "services/campaign/dds_multi_channel_plant.hpp"

#include <stdexcept>

namespace rigloop::services {

DdsMultiChannelPlant::DdsMultiChannelPlant(dds::Participant& participant,
                                           const DdsRigPortOptions& options,
                                           std::shared_ptr<spdlog::logger> log)
    : port_(participant, options, std::move(log)), campaign_id_(options.campaign_id) {
  if (!port_.info().multi_channel()) {
    throw std::runtime_error("rig '" + options.rig_id + "' (node " + port_.info().node_id + ", " +
                             port_.info().kind +
                             ") announces one drive channel, not a multi-channel rig");
  }
}

rig_sim::MultiChannelResponse DdsMultiChannelPlant::Play(const Eigen::MatrixXd& drives,
                                                         double sample_rate_hz,
                                                         const rig_sim::PlayOptions& options) {
  // Before anything is published: the check the rig node repeats before it plays.
  rig_sim::RequireSafeDrives(drives, sample_rate_hz, port_.info().sample_rate_hz,
                             drive_channels());
  DriveRecord drive;
  drive.rig_id = port_.info().rig_id;
  drive.campaign_id = campaign_id_;
  drive.iteration = static_cast<std::uint32_t>(plays_);
  drive.kind = plays_ == 0 ? DriveKind::kIdentification : DriveKind::kCorrection;
  drive.noise_stream = options.noise_stream;
  drive.sample_rate_hz = sample_rate_hz;
  for (const auto& channel : drive_channels()) drive.channel_names.push_back(channel.name);
  drive.channels_m = drives;
  ++plays_;
  ResponseRecord response = port_.Play(drive);
  if (response.rejected) throw std::invalid_argument(response.error);
  std::vector<std::string> expected;
  for (const auto& channel : response_channels()) expected.push_back(channel.name);
  if (response.channel_names != expected ||
      response.channels.rows() != drives.rows()) {
    throw std::runtime_error("rig '" + drive.rig_id + "' answered drive " +
                             std::to_string(drive.iteration) + " with " +
                             std::to_string(response.channel_names.size()) + " channels of " +
                             std::to_string(response.channels.rows()) + " samples; it announced " +
                             std::to_string(expected.size()) + " channels and was sent " +
                             std::to_string(drives.rows()));
  }
  rig_sim::MultiChannelResponse out;
  out.samples = std::move(response.channels);
  out.stroke_limit_hit = response.stroke_limit_hit;
  out.valve_saturated = response.valve_saturated;
  return out;
}

}  // namespace rigloop::services
