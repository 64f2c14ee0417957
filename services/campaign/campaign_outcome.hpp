// How a campaign ended: the one outcome type of both modes. CampaignRunner decides it, the
// corrector carries it in CampaignStatus.outcome (idl/campaign.idl, through
// services/messages/campaign_codec), summary.json states it as "status", and `rigloop campaign`
// turns it into its exit code, the same in process and as the process graph.
#pragma once

#include <string>

#include "correction/correction_session.hpp"

namespace rigloop::services {

// The first five and kAtFloor are the correction session's own ends (correction::SessionStatus,
// see correction/correction_session.hpp); kFailed is a campaign that could not go on (the rig
// rejected a drive, no candidate could be fitted, a node was lost); kStopped is not a session
// outcome but the end a stop request (SIGINT/SIGTERM) gives a campaign between two steps: its
// directory stays resumable.
enum class CampaignOutcome {
  kConverged,      // e_rel within the tolerance
  kStalled,        // the improvement fell below the stall threshold
  kMaxIterations,  // the iteration limit was reached
  kDiverged,       // max_consecutive_rollbacks worse iterations in a row; the best drive is kept
  kRefused,        // safety.policy refuse: the next drive would exceed the limits; best kept
  kFailed,
  kStopped,
  // The error stopped falling within the replay scatter, the kept drive within 1.5x the
  // non-repeating floor (correction::SessionStatus::kAtFloor): the floor run's success.
  kAtFloor,
};

// "converged", "stalled", "max_iterations", "diverged", "refused", "failed", "stopped",
// "at_floor".
std::string ToString(CampaignOutcome outcome);
// @throws std::invalid_argument naming the text if it is none of ToString's names.
CampaignOutcome CampaignOutcomeFromString(const std::string& text);

// The outcome of a session that is done.
// @throws std::logic_error for SessionStatus::kRunning (a running session has none).
CampaignOutcome OutcomeOf(correction::SessionStatus status);

// The exit code of `rigloop campaign` for each outcome (README, "Campaigns"): 0 for converged,
// at_floor, stalled and max_iterations (the summary says which), 3 diverged, 4 refused, 1 failed,
// 130 stopped. (2, bad input, is refused before a campaign has an outcome.)
inline constexpr int kExitCampaignDiverged = 3;
inline constexpr int kExitCampaignRefused = 4;
int ExitCode(CampaignOutcome outcome);

}  // namespace rigloop::services
