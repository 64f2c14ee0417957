// Campaign requests and status reports: records for the nodes and their DDS messages.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "idl/generated_campaign.hpp"
#include "services/campaign/campaign_outcome.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services {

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
  std::string summary_json;  // rigloop.campaign/2 once finished
};

msg::CampaignRequest ToMessage(const CampaignRequestRecord& record);
// @throws MessageRejected if the length or the checksum does not match.
CampaignRequestRecord FromMessage(const msg::CampaignRequest& message);

msg::CampaignStatus ToMessage(const CampaignStatusRecord& record);
// @throws MessageRejected if the phase or the outcome is not one this build knows.
CampaignStatusRecord FromMessage(const msg::CampaignStatus& message);

}  // namespace rigloop::services
