#include "services/messages/campaign_codec.hpp"

#include <span>

#include "core/checksum.hpp"

namespace rigloop::services {
namespace {

std::uint64_t Checksum(const std::vector<double>& samples) {
  return core::SampleChecksum(std::span<const double>(samples.data(), samples.size()));
}

}  // namespace

const char* ToString(CampaignState state) {
  switch (state) {
    case CampaignState::kPending:
      return "pending";
    case CampaignState::kExciting:
      return "exciting";
    case CampaignState::kIdentifying:
      return "identifying";
    case CampaignState::kIterating:
      return "iterating";
    case CampaignState::kConverged:
      return "converged";
    case CampaignState::kStalled:
      return "stalled";
    case CampaignState::kMaxIterations:
      return "max_iterations";
    case CampaignState::kDiverged:
      return "diverged";
    case CampaignState::kFailed:
      return "failed";
  }
  return "failed";
}

bool IsFinal(CampaignState state) {
  return state == CampaignState::kConverged || state == CampaignState::kStalled ||
         state == CampaignState::kMaxIterations || state == CampaignState::kDiverged ||
         state == CampaignState::kFailed;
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
  return record;
}

msg::CampaignStatus ToMessage(const CampaignStatusRecord& record) {
  msg::CampaignStatus message;
  message.rig_id(record.rig_id);
  message.campaign_id(record.campaign_id);
  message.state(static_cast<msg::CampaignState>(static_cast<int>(record.state)));
  message.finished(record.finished);
  message.iteration(record.iteration);
  message.rel_rms_error_percent(record.rel_rms_error_percent);
  message.peak_error(record.peak_error);
  message.drive_peak(record.drive_peak);
  message.clipped(record.clipped);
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
  const int state = static_cast<int>(message.state());
  if (state < 0 || state > static_cast<int>(CampaignState::kFailed)) {
    throw MessageRejected("unknown campaign state " + std::to_string(state));
  }
  record.state = static_cast<CampaignState>(state);
  record.finished = message.finished();
  record.iteration = message.iteration();
  record.rel_rms_error_percent = message.rel_rms_error_percent();
  record.peak_error = message.peak_error();
  record.drive_peak = message.drive_peak();
  record.clipped = message.clipped();
  record.replays = message.replays();
  record.model_spec = message.model_spec();
  record.message = message.message();
  record.summary_json = message.summary_json();
  return record;
}

}  // namespace rigloop::services
