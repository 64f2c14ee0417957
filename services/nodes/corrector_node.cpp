#include "services/nodes/corrector_node.hpp"

#include <filesystem>
#include <optional>
#include <stdexcept>

#include <spdlog/logger.h>

#include "core/drive_check.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/model_file.hpp"
#include "services/config/campaign_config.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/campaign_codec.hpp"
#include "services/nodes/multi_channel_corrector.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

struct CorrectorNode::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : requests(participant, dds::kCampaignRequestTopic.topic,
                 dds::kCampaignRequestTopic.reader_profile),
        status(participant, dds::kCampaignStatusTopic.topic,
               dds::kCampaignStatusTopic.writer_profile) {
    requests.WatchWriters();
  }

  dds::Reader<msg::CampaignRequest, msg::CampaignRequestPubSub> requests;
  dds::Writer<msg::CampaignStatus, msg::CampaignStatusPubSub> status;
};

namespace {

// Publishes a CampaignStatus for every step of the campaign and forwards the steps to the
// campaign directory, if there is one.
class StatusPublisher final : public CampaignObserver {
 public:
  // `played` is set once a replay has been played (an error after it is no refusal of input).
  StatusPublisher(dds::Writer<msg::CampaignStatus, msg::CampaignStatusPubSub>& writer,
                  CampaignStatusRecord base, CampaignDirectory* directory,
                  std::shared_ptr<spdlog::logger> log, bool* played)
      : writer_(writer),
        status_(std::move(base)),
        directory_(directory),
        log_(std::move(log)),
        played_(played) {}

  void Publish(CampaignPhase phase, const std::string& message) {
    status_.phase = phase;
    status_.message = message;
    writer_.Write(ToMessage(status_));
  }

  // The final status: the phase it ended in, and how.
  void Finish(CampaignOutcome outcome, const std::string& message) {
    status_.finished = true;
    status_.outcome = outcome;
    status_.message = message;
    writer_.Write(ToMessage(status_));
  }

  void OnIdentificationRun(const Eigen::VectorXd& drive_m,
                           const Eigen::VectorXd& response_m) override {
    if (directory_ != nullptr) directory_->OnIdentificationRun(drive_m, response_m);
    *played_ = true;
    status_.replays = 1;
    Publish(CampaignPhase::kIdentifying, "identification run played; fitting the candidates");
  }

  void OnTrajectoryRun(const Eigen::VectorXd& excitation_m,
                       const Eigen::VectorXd& response_change_m) override {
    if (directory_ != nullptr) directory_->OnTrajectoryRun(excitation_m, response_change_m);
    *played_ = true;
    ++status_.replays;
  }

  void OnBandChoice(const std::string& band_choice) override {
    if (directory_ != nullptr) directory_->OnBandChoice(band_choice);
    log_->info("{}", band_choice);
  }

  void OnModel(const CampaignResult& partial) override {
    if (directory_ != nullptr) directory_->OnModel(partial);
    status_.model_spec = partial.model_spec;
    log_->info("model {} (validation fit {:.2f} %); {}", partial.model_spec, partial.model_fit,
               partial.convergence_check.message);
    Publish(CampaignPhase::kIterating, "model " + partial.model_spec + ": " +
                                           partial.convergence_check.message);
  }

  void OnIteration(const correction::PendingDrive& drive, const Eigen::VectorXd& response_m,
                   const correction::IterationRecord& record,
                   const correction::SessionState& state) override {
    if (directory_ != nullptr) directory_->OnIteration(drive, response_m, record, state);
    *played_ = true;
    status_.iteration = static_cast<std::uint32_t>(record.index);
    status_.rel_rms_error_percent = record.metrics.rel_rms_error_percent;
    status_.peak_error = record.metrics.peak_error_m;
    status_.drive_peak = record.metrics.drive_peak_m;
    status_.clipped = record.clipped;
    status_.rolled_back = record.rolled_back;
    if (record.rolled_back) ++status_.rollbacks;
    ++status_.replays;
    log_->info("iteration {}: e_rel {:.4f} %, peak error {:.3e} m, drive peak {:.4f} m{}",
               record.index, record.metrics.rel_rms_error_percent, record.metrics.peak_error_m,
               record.metrics.drive_peak_m, record.rolled_back ? " (rolled back)" : "");
    Publish(CampaignPhase::kIterating, record.note);
  }

  CampaignStatusRecord& status() { return status_; }

 private:
  dds::Writer<msg::CampaignStatus, msg::CampaignStatusPubSub>& writer_;
  CampaignStatusRecord status_;
  CampaignDirectory* directory_;
  std::shared_ptr<spdlog::logger> log_;
  bool* played_;
};

}  // namespace

CorrectorNode::CorrectorNode(dds::Participant& participant, CorrectorNodeOptions options,
                             std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)),
      participant_(participant),
      options_(std::move(options)),
      log_(std::move(log)) {}

CorrectorNode::~CorrectorNode() = default;

void CorrectorNode::Stop() { stop_ = true; }

void CorrectorNode::Run() {
  log_->info("corrector ready{}", options_.rig_id.empty() ? "" : " for rig " + options_.rig_id);
  while (!stop_ && !StopRequested()) ServeOne(std::chrono::milliseconds(200));
  log_->info("corrector stopped");
}

bool CorrectorNode::ServeOne(std::chrono::milliseconds timeout) {
  auto taken = endpoints_->requests.TakeWithWriter(timeout);
  for (const auto& event : endpoints_->requests.WriterEvents()) {
    if (event.kind == dds::WriterEvent::kUnmatched) gone_.insert(event.writer);
  }
  if (!taken) return false;
  if (gone_.count(taken->second) > 0) {
    // A request kept for us while we were busy, by a front end that has gone since: nobody
    // waits for that campaign any more.
    log_->info("skipped campaign {}: its front end is gone", taken->first.campaign_id());
    return false;
  }
  const msg::CampaignRequest* message = &taken->first;
  if (!options_.rig_id.empty() && message->rig_id() != options_.rig_id) return false;
  if (!options_.campaign_id.empty() && message->campaign_id() != options_.campaign_id) {
    return false;  // another campaign's request: its own corrector runs it
  }
  if (!served_.emplace(message->rig_id(), message->campaign_id()).second) return false;

  CampaignStatusRecord base;
  base.rig_id = message->rig_id();
  base.campaign_id = message->campaign_id();
  // `refused`: the request's input was refused before anything was played (the front end
  // exits 2 with `why`, the one line).
  auto fail = [&](const std::string& why, bool refused) {
    log_->error("campaign {} {}: {}", base.campaign_id, refused ? "refused" : "failed", why);
    CampaignStatusRecord status = base;
    status.finished = true;
    status.outcome = CampaignOutcome::kFailed;
    status.message = why;
    status.input_refused = refused;
    endpoints_->status.Write(ToMessage(status));
    if (stop_ || StopRequested()) AcknowledgeBeforeStopping();
    return true;
  };

  CampaignRequestRecord request;
  CampaignSettings settings;
  try {
    request = FromMessage(*message);
  } catch (const std::exception& e) {
    return fail(e.what(), true);
  }
  if (request.multi_channel()) return ServeMultiChannel(request, base);
  try {
    settings = ParseCampaignSettings(request.config_yaml, "campaign " + request.campaign_id);
    settings.campaign_id = request.campaign_id;
  } catch (const std::exception& e) {
    return fail(e.what(), true);
  }
  bool played = false;  // a replay of this campaign was played here
  log_->info("campaign {} for rig {}: {} samples at {} Hz{}", request.campaign_id,
             request.rig_id, request.reference_m.size(), request.sample_rate_hz,
             request.output_dir.empty() ? "" : ", persisted in " + request.output_dir);

  try {
    std::optional<CampaignDirectory> directory;
    if (!request.output_dir.empty()) {
      // Locked before anything is played: a second corrector for this directory stops here.
      directory.emplace(request.output_dir, request.sample_rate_hz, nullptr,
                        LockHolder(request.campaign_id));
    }
    DdsRigPortOptions rig_options = options_.rig;
    rig_options.rig_id = request.rig_id;
    rig_options.campaign_id = request.campaign_id;
    DdsRigPort rig(participant_, rig_options, log_);
    if (!rig.info().drive_channels.empty()) {
      // An older front end's request (no settings schema) for a road simulator.
      return fail("rig " + request.rig_id + " has " +
                  std::to_string(rig.info().drive_channels.size()) +
                  " drive channels: a single-channel request (one reference channel in m) "
                  "cannot run on it; send a multi-channel one (rigloop campaign --attach --rig "
                  "with the road simulator's rig file)",
                  true);
    }
    DdsIdentifierPort identifier(participant_, options_.identifier, log_);
    if (!core::SameSampleRate(rig.info().sample_rate_hz, request.sample_rate_hz)) {
      return fail("the reference is sampled at " + std::to_string(request.sample_rate_hz) +
                  " Hz but rig " + request.rig_id + " runs at " +
                  std::to_string(rig.info().sample_rate_hz) + " Hz",
                  true);
    }
    std::optional<ResumePoint> resume;
    // A campaign directory with a recorded iteration is always continued, never overwritten:
    // a corrector restarted after a crash picks the campaign up where it was.
    if (!request.output_dir.empty()) resume = LoadResumePoint(request.output_dir);
    if (resume) {
      base.replays = static_cast<std::uint32_t>(RecordedReplays(*resume));
      for (const correction::IterationRecord& record : resume->state.history) {
        base.rollbacks += record.rolled_back ? 1 : 0;
      }
      log_->info("resuming after iteration {} ({} replays so far)",
                 resume->state.history.empty() ? -1 : resume->state.history.back().index,
                 base.replays);
    } else if (request.resume) {
      log_->warn("nothing to resume in {}: starting the campaign from the identification run",
                 request.output_dir);
    }
    StatusPublisher publisher(endpoints_->status, base, directory ? &*directory : nullptr, log_,
                              &played);
    CampaignRunner runner(rig, identifier, settings);
    // rigloop campaign --model: checked there, and here against the rig's own rate (--attach).
    if (!resume && !request.model_json.empty()) {
      runner.UseModel(ParseSavedModel(request.model_json, "campaign " + request.campaign_id +
                                                             ": the given model",
                                      rig.info().sample_rate_hz));
    }
    CampaignResult result;
    if (resume) {
      publisher.Publish(CampaignPhase::kIdentifying, "resuming: fitting the model again");
      result = runner.Resume(request.reference_m, *resume, &publisher);
    } else {
      publisher.Publish(request.model_json.empty() ? CampaignPhase::kExciting : CampaignPhase::kIterating,
                        request.model_json.empty() ? "playing the identification run"
                                                   : "inverting the given model (no identification run)");
      result = runner.Run(request.reference_m, &publisher);
    }
    CampaignStatusRecord& status = publisher.status();
    if (StopRequested() || stop_) {
      // Interrupted (Ctrl-C, or the campaign process died and took us with it), not failed:
      // no "failed" result over the directory and no wait for a front end that may be gone.
      // Stopped between two replays, the runner reports kStopped with every iteration so far,
      // the summary the in-process mode writes too; stopped mid-play it has nothing to say.
      if (result.outcome == CampaignOutcome::kStopped) {
        if (directory) directory->WriteResult(result);
        status.summary_json = CampaignSummaryJson(result);
      }
      log_->warn("campaign {} interrupted: {}; {} stays resumable", request.campaign_id,
                 result.message, request.output_dir.empty() ? "nothing" : request.output_dir);
      publisher.Finish(CampaignOutcome::kStopped, "interrupted: " + result.message);
      AcknowledgeBeforeStopping();
      return true;
    }
    if (directory && !directory->WriteResult(result)) {
      log_->warn("campaign {} failed; summary.json not written: {} stays resumable",
                 request.campaign_id, request.output_dir);
    }
    status.replays = static_cast<std::uint32_t>(result.replays);
    status.rollbacks = static_cast<std::uint32_t>(result.rollbacks());
    status.rel_rms_error_percent = result.final_rel_rms_error_percent;
    if (request.output_dir.empty() || ResultMayOverwrite(request.output_dir, result.outcome)) {
      status.summary_json = CampaignSummaryJson(result);
    }
    publisher.Finish(result.outcome, result.message);
    log_->info("campaign {} {}: e_rel {:.4f} % after {} replays", request.campaign_id,
               ToString(result.outcome), result.final_rel_rms_error_percent, result.replays);
    endpoints_->status.WaitForAcknowledgments(std::chrono::milliseconds(5000));
  } catch (const std::invalid_argument& e) {
    return fail(e.what(), !played);  // the reference or model, before anything is played
  } catch (const DirectoryInUse& e) {
    return fail(e.what(), true);
  } catch (const std::exception& e) {
    return fail(e.what(), false);
  }
  return true;
}

void CorrectorNode::AcknowledgeBeforeStopping() {
  // A front end that is still there (--attach: not this node's parent) gets the final status
  // before the node goes (1 s at most; without it an attached front end missed the status and
  // waited out its status timeout); one that is gone is not waited for.
  if (endpoints_->requests.present_writers() > 0) {
    endpoints_->status.WaitForAcknowledgments(std::chrono::milliseconds(1000));
  }
}

bool CorrectorNode::ServeMultiChannel(const CampaignRequestRecord& request,
                                      const CampaignStatusRecord& base) {
  log_->info("multi-channel campaign {} for rig {}: {} channel(s) x {} samples at {} Hz, "
             "persisted in {}",
             request.campaign_id, request.rig_id, request.reference.cols(),
             request.reference.rows(), request.sample_rate_hz, request.output_dir);
  MultiChannelServeContext context;
  context.participant = &participant_;
  context.rig = options_.rig;
  context.publish = [this](const CampaignStatusRecord& status) {
    endpoints_->status.Write(ToMessage(status));
  };
  context.stop = [this] { return stop_ || StopRequested(); };
  context.log = log_;
  CampaignStatusRecord status;
  try {
    status = ServeMultiChannelCampaign(request, base, context);
  } catch (const std::exception& e) {
    status = base;
    status.finished = true;
    status.outcome = CampaignOutcome::kFailed;
    status.message = e.what();
    // Bad input (ServeMultiChannelCampaign's std::invalid_argument, a directory another
    // campaign writes) is refused before anything is played: the front end exits 2.
    status.input_refused = dynamic_cast<const std::invalid_argument*>(&e) != nullptr ||
                           dynamic_cast<const DirectoryInUse*>(&e) != nullptr;
    log_->error("campaign {} {}: {}", base.campaign_id,
                status.input_refused ? "refused" : "failed", status.message);
  }
  endpoints_->status.Write(ToMessage(status));
  if (StopRequested() || stop_) {
    // Interrupted; the directory stays resumable.
    AcknowledgeBeforeStopping();
    log_->warn("campaign {} interrupted; {} stays resumable", request.campaign_id,
               request.output_dir);
    return true;
  }
  log_->info("campaign {} {}: worst e_rel {:.4f} % after {} replays", request.campaign_id,
             ToString(status.outcome), status.rel_rms_error_percent, status.replays);
  endpoints_->status.WaitForAcknowledgments(std::chrono::milliseconds(5000));
  return true;
}

}  // namespace rigloop::services
