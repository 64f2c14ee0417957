// The domain side of the drive and response messages: what nodes work with once a sample has
// been verified. No IDL types here; conversion lives in services/messages/drive_codec.hpp.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rig_sim/multi_channel_plant.hpp"

namespace rigloop::services {

enum class DriveKind { kIdentification, kCorrection, kVerification };
const char* ToString(DriveKind kind);
// @throws std::invalid_argument naming the text if it is not identification, correction or
//         verification.
DriveKind DriveKindFromString(const std::string& text);

// One drive file for one rig: the displacement command (m) at sample_rate_hz. A single-channel
// rig's drive is drive_m (the channel "drive"); a multi-channel rig's (RigInfoRecord::
// drive_channels not empty) is channels_m, one column per name of channel_names, drive_m empty.
struct DriveRecord {
  std::string rig_id;
  std::string campaign_id;
  std::uint32_t iteration = 0;
  DriveKind kind = DriveKind::kCorrection;
  std::uint64_t noise_stream = 0;
  double sample_rate_hz = 0.0;
  Eigen::VectorXd drive_m;
  std::string node_id;  // the rig node it is for; empty: any node of rig_id
  std::vector<std::string> channel_names;  // empty: the single channel drive_m
  Eigen::MatrixXd channels_m;              // N x channel_names.size(), m

  bool multi_channel() const { return !channel_names.empty(); }
  // Samples per channel: drive_m's, or channels_m's rows.
  Eigen::Index samples_per_channel() const {
    return multi_channel() ? channels_m.rows() : drive_m.size();
  }
};

// The rig's answer to one drive file.
struct ResponseRecord {
  std::string rig_id;
  std::string campaign_id;
  std::uint32_t iteration = 0;
  DriveKind kind = DriveKind::kCorrection;
  double sample_rate_hz = 0.0;
  std::uint64_t drive_checksum = 0;  // ties the response to exactly one drive
  Eigen::VectorXd displacement_m;
  Eigen::VectorXd force_n;  // empty when the rig has no force channel
  bool rejected = false;    // the drive was not played; error says why
  bool stroke_limit_hit = false;
  bool valve_saturated = false;
  std::string error;
  // Receiver side, not in the message: the answering rig node (its writer's GUID prefix).
  std::string node_id;
  // A multi-channel rig's answer: every response channel by name, one column each (N x
  // channel_names.size(), each in its SI unit); displacement_m and force_n are then empty.
  std::vector<std::string> channel_names;
  Eigen::MatrixXd channels;
};

}  // namespace rigloop::services

#include "core/rig_limits.hpp"

namespace rigloop::services {

// What a rig node announces: its id, kind, sample rate and limits, and its claim.
struct RigInfoRecord {
  std::string rig_id;
  std::string kind;
  double sample_rate_hz = 0.0;
  core::RigLimits limits;
  // rms of the displacement measurement's noise and quantisation, m (rig_sim::Plant::
  // measurement_noise_rms_m); 0: not known (a controller bridge: the real transducer's is not
  // in the rig YAML).
  double measurement_noise_rms_m = 0.0;
  std::string node_id;              // unique per node process (participant GUID prefix)
  std::uint64_t announced_ns = 0;   // first announcement, ns since the Unix epoch
  std::string serving_campaign_id;  // the campaign holding the rig; empty: free
  // A multi-channel rig (a road simulator): every drive channel with its own limits (`limits`
  // is then the first one's) and every response channel, in the column order of its drives and
  // responses. Both empty: a single-channel rig.
  std::vector<rig_sim::DriveChannel> drive_channels;
  std::vector<rig_sim::ResponseChannel> response_channels;
  // A simulator's RoadRigConfigDigest of the config it runs (services/config/road_rig_config.hpp);
  // empty: a controller bridge (no simulator parameters) or a node of an older build.
  std::string config_digest;
  // The "key: value" lines that digest is taken over (RoadRigConfigDigestText); empty: not
  // announced (a controller bridge, or a node of a build before it).
  std::string config_values;
  bool multi_channel() const { return !drive_channels.empty(); }
};

}  // namespace rigloop::services
