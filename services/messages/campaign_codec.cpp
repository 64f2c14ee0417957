#include "services/messages/campaign_codec.hpp"

#include <span>
#include <stdexcept>

#include "core/checksum.hpp"

namespace rigloop::services {
namespace {

// The IDL enums and the domain ones, one to one by name.
msg::CampaignPhase ToIdl(CampaignPhase phase) {
  switch (phase) {
    case CampaignPhase::kPending:
      return msg::CAMPAIGN_PENDING;
    case CampaignPhase::kExciting:
      return msg::CAMPAIGN_EXCITING;
    case CampaignPhase::kIdentifying:
      return msg::CAMPAIGN_IDENTIFYING;
    case CampaignPhase::kIterating:
      return msg::CAMPAIGN_ITERATING;
  }
  return msg::CAMPAIGN_PENDING;
}

CampaignPhase FromIdl(msg::CampaignPhase phase) {
  switch (phase) {
    case msg::CAMPAIGN_PENDING:
      return CampaignPhase::kPending;
    case msg::CAMPAIGN_EXCITING:
      return CampaignPhase::kExciting;
    case msg::CAMPAIGN_IDENTIFYING:
      return CampaignPhase::kIdentifying;
    case msg::CAMPAIGN_ITERATING:
      return CampaignPhase::kIterating;
  }
  throw MessageRejected("unknown campaign phase " + std::to_string(static_cast<long>(phase)));
}

msg::CampaignOutcome ToIdl(CampaignOutcome outcome) {
  switch (outcome) {
    case CampaignOutcome::kConverged:
      return msg::OUTCOME_CONVERGED;
    case CampaignOutcome::kStalled:
      return msg::OUTCOME_STALLED;
    case CampaignOutcome::kMaxIterations:
      return msg::OUTCOME_MAX_ITERATIONS;
    case CampaignOutcome::kDiverged:
      return msg::OUTCOME_DIVERGED;
    case CampaignOutcome::kRefused:
      return msg::OUTCOME_REFUSED;
    case CampaignOutcome::kFailed:
      return msg::OUTCOME_FAILED;
    case CampaignOutcome::kStopped:
      return msg::OUTCOME_STOPPED;
    case CampaignOutcome::kAtFloor:
      return msg::OUTCOME_AT_FLOOR;
  }
  return msg::OUTCOME_FAILED;
}

CampaignOutcome FromIdl(msg::CampaignOutcome outcome) {
  switch (outcome) {
    case msg::OUTCOME_CONVERGED:
      return CampaignOutcome::kConverged;
    case msg::OUTCOME_STALLED:
      return CampaignOutcome::kStalled;
    case msg::OUTCOME_MAX_ITERATIONS:
      return CampaignOutcome::kMaxIterations;
    case msg::OUTCOME_DIVERGED:
      return CampaignOutcome::kDiverged;
    case msg::OUTCOME_REFUSED:
      return CampaignOutcome::kRefused;
    case msg::OUTCOME_FAILED:
      return CampaignOutcome::kFailed;
    case msg::OUTCOME_STOPPED:
      return CampaignOutcome::kStopped;
    case msg::OUTCOME_AT_FLOOR:
      return CampaignOutcome::kAtFloor;
  }
  throw MessageRejected("unknown campaign outcome " + std::to_string(static_cast<long>(outcome)));
}

std::uint64_t Checksum(const std::vector<double>& samples) {
  return core::SampleChecksum(std::span<const double>(samples.data(), samples.size()));
}

}  // namespace

std::string ToString(CampaignPhase phase) {
  switch (phase) {
    case CampaignPhase::kPending:
      return "pending";
    case CampaignPhase::kExciting:
      return "exciting";
    case CampaignPhase::kIdentifying:
      return "identifying";
    case CampaignPhase::kIterating:
      return "iterating";
  }
  return "pending";
}

CampaignPhase CampaignPhaseFromString(const std::string& text) {
  for (const CampaignPhase phase : {CampaignPhase::kPending, CampaignPhase::kExciting,
                                    CampaignPhase::kIdentifying, CampaignPhase::kIterating}) {
    if (text == ToString(phase)) return phase;
  }
  throw std::invalid_argument("unknown campaign phase '" + text +
                              "' (expected pending, exciting, identifying or iterating)");
}

msg::CampaignRequest ToMessage(const CampaignRequestRecord& record) {
  msg::CampaignRequest message;
  message.rig_id(record.rig_id);
  message.campaign_id(record.campaign_id);
  message.sample_rate_hz(record.sample_rate_hz);
  message.samples(static_cast<std::uint64_t>(record.reference_m.size()));
  message.reference().assign(record.reference_m.data(),
                             record.reference_m.data() + record.reference_m.size());
  message.checksum(Checksum(message.reference()));
  message.config_yaml(record.config_yaml);
  message.output_dir(record.output_dir);
  message.resume(record.resume);
  message.model_json(record.model_json);
  return message;
}

CampaignRequestRecord FromMessage(const msg::CampaignRequest& message) {
  if (message.reference().size() != message.samples()) {
    throw MessageRejected("campaign request " + message.campaign_id() + " length mismatch: " +
                          std::to_string(message.reference().size()) + " samples, expected " +
                          std::to_string(message.samples()));
  }
  if (Checksum(message.reference()) != message.checksum()) {
    throw MessageRejected("campaign request " + message.campaign_id() + " checksum mismatch");
  }
  CampaignRequestRecord record;
  record.rig_id = message.rig_id();
  record.campaign_id = message.campaign_id();
  record.sample_rate_hz = message.sample_rate_hz();
  record.reference_m = Eigen::Map<const Eigen::VectorXd>(
      message.reference().data(), static_cast<Eigen::Index>(message.reference().size()));
  record.config_yaml = message.config_yaml();
  record.output_dir = message.output_dir();
  record.resume = message.resume();
  record.model_json = message.model_json();
  return record;
}

msg::CampaignStatus ToMessage(const CampaignStatusRecord& record) {
  msg::CampaignStatus message;
  message.rig_id(record.rig_id);
  message.campaign_id(record.campaign_id);
  message.phase(ToIdl(record.phase));
  message.finished(record.finished);
  message.outcome(ToIdl(record.outcome));
  message.iteration(record.iteration);
  message.rel_rms_error_percent(record.rel_rms_error_percent);
  message.peak_error(record.peak_error);
  message.drive_peak(record.drive_peak);
  message.clipped(record.clipped);
  message.rolled_back(record.rolled_back);
  message.rollbacks(record.rollbacks);
  message.replays(record.replays);
  message.model_spec(record.model_spec);
  message.message(record.message);
  message.summary_json(record.summary_json);
  return message;
}

CampaignStatusRecord FromMessage(const msg::CampaignStatus& message) {
  CampaignStatusRecord record;
  record.rig_id = message.rig_id();
  record.campaign_id = message.campaign_id();
  record.phase = FromIdl(message.phase());
  record.finished = message.finished();
  record.outcome = FromIdl(message.outcome());
  record.iteration = message.iteration();
  record.rel_rms_error_percent = message.rel_rms_error_percent();
  record.peak_error = message.peak_error();
  record.drive_peak = message.drive_peak();
  record.clipped = message.clipped();
  record.rolled_back = message.rolled_back();
  record.rollbacks = message.rollbacks();
  record.replays = message.replays();
  record.model_spec = message.model_spec();
  record.message = message.message();
  record.summary_json = message.summary_json();
  return record;
}

}  // namespace rigloop::services
