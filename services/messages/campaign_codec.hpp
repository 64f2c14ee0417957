// Campaign requests and status reports: records for the nodes and their DDS messages.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "idl/generated_campaign.hpp"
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
};

enum class CampaignState {
  kPending,
  kExciting,
  kIdentifying,
  kIterating,
  kConverged,
  kStalled,
  kMaxIterations,
  kDiverged,
  kFailed
};
// "pending", "exciting", "identifying", "iterating", "converged", "stalled", "max_iterations",
// "diverged", "failed".
const char* ToString(CampaignState state);
bool IsFinal(CampaignState state);

struct CampaignStatusRecord {
  std::string rig_id;
  std::string campaign_id;
  CampaignState state = CampaignState::kPending;
  bool finished = false;
  std::uint32_t iteration = 0;
  double rel_rms_error_percent = 0.0;
  double peak_error = 0.0;
  double drive_peak = 0.0;
  bool clipped = false;
  std::uint32_t replays = 0;
  std::string model_spec;
  std::string message;
  std::string summary_json;  // rigloop.campaign/1 once finished
};

msg::CampaignRequest ToMessage(const CampaignRequestRecord& record);
// @throws MessageRejected if the length or the checksum does not match.
CampaignRequestRecord FromMessage(const msg::CampaignRequest& message);

msg::CampaignStatus ToMessage(const CampaignStatusRecord& record);
CampaignStatusRecord FromMessage(const msg::CampaignStatus& message);

}  // namespace rigloop::services
