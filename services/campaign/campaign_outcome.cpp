#include "services/campaign/campaign_outcome.hpp"

#include <stdexcept>

#include "services/stop_signal.hpp"

namespace rigloop::services {

std::string ToString(CampaignOutcome outcome) {
  switch (outcome) {
    case CampaignOutcome::kConverged:
      return "converged";
    case CampaignOutcome::kStalled:
      return "stalled";
    case CampaignOutcome::kMaxIterations:
      return "max_iterations";
    case CampaignOutcome::kDiverged:
      return "diverged";
    case CampaignOutcome::kRefused:
      return "refused";
    case CampaignOutcome::kFailed:
      return "failed";
    case CampaignOutcome::kStopped:
      return "stopped";
    case CampaignOutcome::kAtFloor:
      return "at_floor";
  }
  return "failed";
}

CampaignOutcome CampaignOutcomeFromString(const std::string& text) {
  for (const CampaignOutcome outcome :
       {CampaignOutcome::kConverged, CampaignOutcome::kStalled, CampaignOutcome::kMaxIterations,
        CampaignOutcome::kDiverged, CampaignOutcome::kRefused, CampaignOutcome::kFailed,
        CampaignOutcome::kStopped, CampaignOutcome::kAtFloor}) {
    if (text == ToString(outcome)) return outcome;
  }
  throw std::invalid_argument("unknown campaign outcome '" + text +
                              "' (expected converged, stalled, max_iterations, diverged, refused, "
                              "failed, stopped or at_floor)");
}

CampaignOutcome OutcomeOf(correction::SessionStatus status) {
  switch (status) {
    case correction::SessionStatus::kConverged:
      return CampaignOutcome::kConverged;
    case correction::SessionStatus::kStalled:
      return CampaignOutcome::kStalled;
    case correction::SessionStatus::kMaxIterations:
      return CampaignOutcome::kMaxIterations;
    case correction::SessionStatus::kDiverged:
      return CampaignOutcome::kDiverged;
    case correction::SessionStatus::kRefused:
      return CampaignOutcome::kRefused;
    case correction::SessionStatus::kAtFloor:
      return CampaignOutcome::kAtFloor;
    case correction::SessionStatus::kRunning:
      break;
  }
  throw std::logic_error("a running correction session has no outcome yet");
}

int ExitCode(CampaignOutcome outcome) {
  switch (outcome) {
    case CampaignOutcome::kConverged:
    case CampaignOutcome::kAtFloor:
    case CampaignOutcome::kStalled:
    case CampaignOutcome::kMaxIterations:
      return 0;
    case CampaignOutcome::kDiverged:
      return kExitCampaignDiverged;
    case CampaignOutcome::kRefused:
      return kExitCampaignRefused;
    case CampaignOutcome::kFailed:
      return 1;
    case CampaignOutcome::kStopped:
      return kExitStoppedBySignal;
  }
  return 1;
}

}  // namespace rigloop::services
