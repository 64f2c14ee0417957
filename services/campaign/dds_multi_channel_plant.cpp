#include "services/campaign/dds_multi_channel_plant.hpp"

#include <algorithm>
#include <charconv>
#include <stdexcept>

#include "services/config/road_rig_config.hpp"

namespace rigloop::services {
namespace {

// The shortest text that reads back as `value` (two limits that differ never print alike).
std::string Shortest(double value) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, value).ptr;
  return std::string(text, end);
}

template <class Channel>
std::string Names(const std::vector<Channel>& channels) {
  std::string text;
  for (const Channel& c : channels) text += (text.empty() ? "" : ", ") + c.name;
  return text;
}

template <class Channel>
bool SameNames(const std::vector<Channel>& a, const std::vector<Channel>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](const Channel& x, const Channel& y) { return x.name == y.name; });
}

// The first limit of `node` that is not `file`'s, "stroke 0.1 m; the file's 0.12 m"; empty if
// none differs.
std::string LimitDifference(const core::RigLimits& node, const core::RigLimits& file) {
  const auto differs = [](const char* what, double a, double b, const char* unit) {
    return std::string(what) + " " + Shortest(a) + " " + unit + "; the file's " + Shortest(b) +
           " " + unit;
  };
  if (node.stroke_m != file.stroke_m) return differs("stroke", node.stroke_m, file.stroke_m, "m");
  if (node.velocity_m_s != file.velocity_m_s) {
    return differs("velocity", node.velocity_m_s, file.velocity_m_s, "m/s");
  }
  if (node.acceleration_m_s2 != file.acceleration_m_s2) {
    return differs("acceleration", node.acceleration_m_s2, file.acceleration_m_s2, "m/s^2");
  }
  return "";
}

[[noreturn]] void Refuse(const RigInfoRecord& remote, const std::string& why) {
  throw std::runtime_error("the rig node of '" + remote.rig_id + "' (node " + remote.node_id +
                           ") announces " + why + "; refusing to play");
}

}  // namespace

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

void RequireSameRig(const rig_sim::MultiChannelPlant& local, const RigInfoRecord& remote) {
  const auto& file_drives = local.drive_channels();
  const auto& node_drives = remote.drive_channels;
  std::string why;
  if (node_drives.empty()) {
    why = "a single-channel rig (no drive channels), not the rig file's";
  } else if (local.sample_rate_hz() != remote.sample_rate_hz) {
    why = "another sample rate than the rig file (" + Shortest(remote.sample_rate_hz) +
          " Hz; the file's " + Shortest(local.sample_rate_hz()) + " Hz)";
  } else if (!SameNames(node_drives, file_drives)) {
    why = "other drive channels or limits than the rig file (" + Names(node_drives) +
          "; the file's " + Names(file_drives) + ")";
  } else {
    for (std::size_t i = 0; why.empty() && i < node_drives.size(); ++i) {
      const std::string limit = LimitDifference(node_drives[i].limits, file_drives[i].limits);
      if (!limit.empty()) {
        why = "other drive channels or limits than the rig file (" + node_drives[i].name + ": " +
              limit + ")";
      }
    }
  }
  const auto& file_responses = local.response_channels();
  const auto& node_responses = remote.response_channels;
  if (why.empty() && !SameNames(node_responses, file_responses)) {
    std::size_t i = 0;
    while (i < node_responses.size() && i < file_responses.size() &&
           node_responses[i].name == file_responses[i].name) {
      ++i;
    }
    const bool both = i < node_responses.size() && i < file_responses.size();
    why = "other response channels than the rig file (" +
          (both ? "channel " + std::to_string(i + 1) + " '" + node_responses[i].name +
                      "'; the file's '" + file_responses[i].name + "'"
                : std::to_string(node_responses.size()) + " channels; the file's " +
                      std::to_string(file_responses.size())) +
          ")";
  }
  if (!why.empty()) Refuse(remote, why);
}

void RequireSameRigParameters(const rig_sim::RoadSimulatorConfig& file,
                              const RigInfoRecord& remote) {
  if (file.rig_id != remote.rig_id) {
    Refuse(remote, "another rig id than the rig file ('" + remote.rig_id + "'; the file's '" +
                       file.rig_id + "')");
  }
  if (remote.config_digest.empty()) {
    if (remote.kind == kRoadSimKind) {
      Refuse(remote,
             "no config digest (a road simulator's node of an older build: update it), so the "
             "rig file's simulator parameters cannot be compared");
    }
    return;  // a controller bridge: no simulator parameters; RequireSameRig compared the rest
  }
  const std::string digest = RoadRigConfigDigest(file);
  if (remote.config_digest != digest) {
    // A node that announces its values is named the key; an older one only the digest.
    const std::string key =
        remote.config_values.empty()
            ? std::string()
            : FirstDifferingConfigKey(remote.config_values, RoadRigConfigDigestText(file));
    Refuse(remote, "other simulator parameters than the rig file (config digest " +
                       remote.config_digest + "; the file's " + digest + ": " +
                       (key.empty() ? "a key RigInfo does not carry differs, such as a mass, a "
                                      "spring, a damper, a controller gain, a transducer or the "
                                      "seed"
                                    : key) +
                       ")");
  }
}

}  // namespace rigloop::services
