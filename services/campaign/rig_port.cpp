#include "services/campaign/rig_port.hpp"

#include <stdexcept>

#include "core/drive_check.hpp"
#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/plant.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services {

ResponseRecord PlayOnPlant(rig_sim::Plant& plant, const DriveRecord& drive) {
  ResponseRecord response = ResponseTo(drive);
  try {
    rig_sim::PlayOptions options;
    options.noise_stream = drive.noise_stream;
    rig_sim::PlantResponse played = plant.Play(drive.drive_m, drive.sample_rate_hz, options);
    response.displacement_m = std::move(played.displacement_m);
    response.force_n = std::move(played.force_n);
    response.stroke_limit_hit = played.stroke_limit_hit;
    response.valve_saturated = played.valve_saturated;
  } catch (const std::invalid_argument& e) {
    response.rejected = true;
    response.error = e.what();
  }
  return response;
}

PlantRigPort::PlantRigPort(rig_sim::Plant& plant, std::string kind) : plant_(plant) {
  info_.rig_id = plant.rig_id();
  info_.kind = std::move(kind);
  info_.sample_rate_hz = plant.sample_rate_hz();
  info_.limits = plant.limits();
  info_.measurement_noise_rms_m = plant.measurement_noise_rms_m();
}

ResponseRecord PlantRigPort::Play(const DriveRecord& drive) { return PlayOnPlant(plant_, drive); }

namespace {

std::string Joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

std::vector<std::string> DriveNames(const RigInfoRecord& rig) {
  std::vector<std::string> names;
  for (const auto& channel : rig.drive_channels) names.push_back(channel.name);
  return names;
}

}  // namespace

MultiChannelPlantRigPort::MultiChannelPlantRigPort(rig_sim::MultiChannelPlant& plant,
                                                   std::string kind, std::string config_digest,
                                                   std::string config_values)
    : plant_(plant) {
  info_.rig_id = plant.rig_id();
  info_.kind = std::move(kind);
  info_.config_digest = std::move(config_digest);
  info_.config_values = std::move(config_values);
  info_.sample_rate_hz = plant.sample_rate_hz();
  info_.drive_channels = plant.drive_channels();
  info_.response_channels = plant.response_channels();
  if (info_.drive_channels.empty() || info_.response_channels.empty()) {
    throw std::invalid_argument("rig " + info_.rig_id + " has no drive or no response channel");
  }
  info_.limits = info_.drive_channels.front().limits;
}

ResponseRecord MultiChannelPlantRigPort::Play(const DriveRecord& drive) {
  ResponseRecord response = ResponseTo(drive);
  const std::string refusal = DriveRefusal(drive, info_);
  if (!refusal.empty()) {
    response.rejected = true;
    response.error = refusal;
    return response;
  }
  try {
    rig_sim::PlayOptions options;
    options.noise_stream = drive.noise_stream;
    rig_sim::MultiChannelResponse played =
        plant_.Play(drive.channels_m, drive.sample_rate_hz, options);
    for (const auto& channel : info_.response_channels) {
      response.channel_names.push_back(channel.name);
    }
    response.channels = std::move(played.samples);
    response.stroke_limit_hit = played.stroke_limit_hit;
    response.valve_saturated = played.valve_saturated;
  } catch (const std::invalid_argument& e) {
    response.rejected = true;
    response.error = e.what();
  }
  return response;
}

std::string DriveRefusal(const DriveRecord& drive, const RigInfoRecord& rig) {
  if (!rig.multi_channel()) {
    if (drive.multi_channel()) {
      return "drive refused: it has " + std::to_string(drive.channel_names.size()) +
             " channels (" + Joined(drive.channel_names) + "); rig " + rig.rig_id +
             " takes one";
    }
    const core::DriveVerdict verdict =
        core::CheckDrive(drive.drive_m, drive.sample_rate_hz, rig.sample_rate_hz, rig.limits);
    return verdict.accepted ? std::string() : "drive refused: " + verdict.message;
  }
  const std::vector<std::string> expected = DriveNames(rig);
  if (drive.channel_names != expected) {
    return "drive refused: its channels are [" +
           (drive.multi_channel() ? Joined(drive.channel_names) : std::string("drive")) +
           "], rig " + rig.rig_id + " takes [" + Joined(expected) + "]";
  }
  try {
    rig_sim::RequireSafeDrives(drive.channels_m, drive.sample_rate_hz, rig.sample_rate_hz,
                               rig.drive_channels);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

}  // namespace rigloop::services
