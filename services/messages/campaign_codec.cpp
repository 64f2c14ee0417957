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
  // Eigen's column-major storage of N x n is the channel-major layout of DriveFile.
  const double* reference = record.multi_channel() ? record.reference.data() : record.reference_m.data();
  const Eigen::Index samples =
      record.multi_channel() ? record.reference.size() : record.reference_m.size();
  message.samples(static_cast<std::uint64_t>(samples));
  message.reference().assign(reference, reference + samples);
  message.checksum(Checksum(message.reference()));
  message.config_yaml(record.config_yaml);
  message.output_dir(record.output_dir);
  message.resume(record.resume);
  message.model_json(record.model_json);
  message.settings_schema(record.settings_schema);
  message.reference_channels(record.reference_channels);
  message.reference_units(record.reference_units);
  message.rig_yaml(record.rig_yaml);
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
  record.settings_schema = message.settings_schema();
  record.rig_yaml = message.rig_yaml();
  const std::string what = "campaign request " + message.campaign_id();
  if (!record.settings_schema.empty() && !record.multi_channel()) {
    throw MessageRejected(what + ": settings schema '" + record.settings_schema +
                          "' is not one this build knows ('' for one channel, " +
                          kMultiChannelSettingsSchema + "); update this node");
  }
  if (!record.multi_channel()) {
    if (!message.reference_channels().empty()) {
      throw MessageRejected(what + ": reference channels without the multi-channel schema");
    }
    return record;
  }
  record.reference_channels = message.reference_channels();
  record.reference_units = message.reference_units();
  const std::size_t n = record.reference_channels.size();
  if (n == 0 || record.reference_units.size() != n || message.reference().size() % n != 0) {
    throw MessageRejected(what + ": " + std::to_string(n) + " reference channel(s) with " +
                          std::to_string(record.reference_units.size()) + " unit(s) and " +
                          std::to_string(message.reference().size()) +
                          " samples do not make one block per channel");
  }
  record.reference = Eigen::Map<const Eigen::MatrixXd>(
      message.reference().data(), static_cast<Eigen::Index>(message.reference().size() / n),
      static_cast<Eigen::Index>(n));
  record.reference_m.resize(0);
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
  message.channels(record.channels);
  message.channel_rel_rms_error_percent(record.channel_rel_rms_error_percent);
  message.input_refused(record.input_refused);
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
  record.channels = message.channels();
  record.channel_rel_rms_error_percent = message.channel_rel_rms_error_percent();
  record.input_refused = message.input_refused();
  if (record.input_refused && !(record.finished && record.outcome == CampaignOutcome::kFailed)) {
    throw MessageRejected("campaign status " + message.campaign_id() +
                          ": input_refused on a status that is not a failed campaign's end");
  }
  if (record.channels.size() != record.channel_rel_rms_error_percent.size()) {
    throw MessageRejected("campaign status " + message.campaign_id() + ": " +
                          std::to_string(record.channels.size()) + " channel(s) with " +
                          std::to_string(record.channel_rel_rms_error_percent.size()) +
                          " e_rel figure(s)");
  }
  return record;
}

}  // namespace rigloop::services
