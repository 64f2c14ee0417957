// Campaign requests and status reports: records for the nodes and their DDS messages.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "idl/generated_campaign.hpp"
#include "services/campaign/campaign_outcome.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services {

// CampaignRequest::settings_schema of a multi-channel campaign (a road simulator's): config_yaml
// has the keys of services/config/multi_channel_campaign_config.hpp and the reference is
// `reference` (several named channels). "" is the single-channel request.
inline constexpr const char* kMultiChannelSettingsSchema = "rigloop.multi_channel_settings/1";

// A campaign for one rig: the reference to reproduce and the campaign settings (YAML text of
// config/campaigns/*.yaml), persisted by the corrector under output_dir.
struct CampaignRequestRecord {
  std::string rig_id;
  std::string campaign_id;
  double sample_rate_hz = 0.0;
  Eigen::VectorXd reference_m;
  std::string config_yaml;
  std::string output_dir;
  bool resume = false;
  // An earlier campaign's model.json to invert instead of identifying (rigloop campaign
  // --model); empty: identify.
  std::string model_json;
  // "" (one channel: reference_m) or kMultiChannelSettingsSchema (several: reference).
  std::string settings_schema;
  std::vector<std::string> reference_channels;  // the controlled channels, reference's columns
  std::vector<std::string> reference_units;     // each one's SI unit (rig_sim::UnitOf)
  Eigen::MatrixXd reference;                    // N x reference_channels.size()
  // The front end's rig file (YAML) checked against the rig node, for DIR/rig.yaml; may be empty.
  std::string rig_yaml;

  bool multi_channel() const { return settings_schema == kMultiChannelSettingsSchema; }
};

// Where a campaign is; a final status keeps the phase it ended in.
enum class CampaignPhase { kPending, kExciting, kIdentifying, kIterating };
// "pending", "exciting", "identifying", "iterating".
std::string ToString(CampaignPhase phase);
// @throws std::invalid_argument naming the text if it is none of ToString's names.
CampaignPhase CampaignPhaseFromString(const std::string& text);

struct CampaignStatusRecord {
  std::string rig_id;
  std::string campaign_id;
  CampaignPhase phase = CampaignPhase::kPending;
  bool finished = false;
  CampaignOutcome outcome = CampaignOutcome::kFailed;  // how it ended; meaningful when finished
  std::uint32_t iteration = 0;
  double rel_rms_error_percent = 0.0;
  double peak_error = 0.0;
  double drive_peak = 0.0;
  bool clipped = false;
  bool rolled_back = false;     // the iteration was worse than the best so far: discarded
  std::uint32_t rollbacks = 0;  // iterations rolled back so far
  std::uint32_t replays = 0;
  std::string model_spec;
  std::string message;
  std::string summary_json;  // rigloop.campaign/2 (multi-channel: /1 of that one) once finished
  // A multi-channel campaign: the controlled channels and each one's e_rel (the iteration's, or
  // the best iteration's once finished); rel_rms_error_percent is then the worst. Empty: one
  // channel.
  std::vector<std::string> channels;
  std::vector<double> channel_rel_rms_error_percent;
  // Finished with kFailed because the corrector refused the request's input before anything
  // was played; `message` says why in one line (the front end's exit code 2).
  bool input_refused = false;
};

msg::CampaignRequest ToMessage(const CampaignRequestRecord& record);
// @throws MessageRejected if the length or the checksum does not match, the settings schema is
//         not one this build knows, or a multi-channel request's channels, units and samples
//         do not make one block per channel.
CampaignRequestRecord FromMessage(const msg::CampaignRequest& message);

msg::CampaignStatus ToMessage(const CampaignStatusRecord& record);
// @throws MessageRejected if the phase or the outcome is not one this build knows, or the
//         per-channel figures are not one per channel.
CampaignStatusRecord FromMessage(const msg::CampaignStatus& message);

}  // namespace rigloop::services
