#include "services/nodes/multi_channel_corrector.hpp"

#include <cmath>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include <spdlog/logger.h>

#include "core/drive_check.hpp"
#include "correction/multi_channel_session.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/dds_multi_channel_plant.hpp"
#include "services/campaign/drive_subset_plant.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
#include "services/report/multi_channel_report.hpp"

namespace rigloop::services {
namespace fs = std::filesystem;
namespace {

// DIR/report.html, whatever the outcome, as the in-process campaign writes it; a report that
// cannot be written is a warning, never the campaign's failure.
void WriteReport(const std::string& dir, spdlog::logger& log) {
  try {
    log.info("report: {}", report::WriteMultiChannelReport(dir));
  } catch (const std::exception& e) {
    log.warn("no report written: {}", e.what());
  }
}

std::string Joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

// The campaign directory's steps forwarded to it, and each one published as a CampaignStatus.
class MultiChannelStatusObserver final : public MultiChannelCampaignObserver {
 public:
  MultiChannelStatusObserver(MultiChannelCampaignDirectory& directory, CampaignStatusRecord base,
                             std::vector<std::string> controlled,
                             const MultiChannelServeContext& context)
      : directory_(directory),
        status_(std::move(base)),
        controlled_(std::move(controlled)),
        context_(context) {}

  void Publish(CampaignPhase phase, const std::string& message) {
    status_.phase = phase;
    status_.message = message;
    context_.publish(status_);
  }

  void OnIdentification(const Eigen::MatrixXd& drive_m, const Eigen::MatrixXd& response) override {
    directory_.OnIdentification(drive_m, response);
    status_.replays = 1;
    Publish(CampaignPhase::kIdentifying, "identification run played; fitting the candidates");
  }

  void OnModel(const MultiChannelCampaignResult& so_far) override {
    directory_.OnModel(so_far);
    status_.model_spec = so_far.model;
    context_.log->info("model {}; {}", so_far.model, so_far.convergence_check.message);
    Publish(CampaignPhase::kIterating,
            "model " + so_far.model + ": " + so_far.convergence_check.message);
  }

  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd& drive_m,
                   const Eigen::MatrixXd& response) override {
    directory_.OnIteration(record, drive_m, response);
    status_.iteration = static_cast<std::uint32_t>(record.index);
    status_.channels = controlled_;
    status_.channel_rel_rms_error_percent = record.metrics.rel_rms_error_percent;
    status_.rel_rms_error_percent = record.worst_percent;
    status_.peak_error = 0.0;  // per channel in its own unit: no one figure
    status_.drive_peak = 0.0;
    for (double peak : record.metrics.drive_peak_m) {
      status_.drive_peak = std::max(status_.drive_peak, peak);
    }
    status_.clipped = record.clipped;
    status_.rolled_back = record.rolled_back;
    if (record.rolled_back) ++status_.rollbacks;
    ++status_.replays;
    context_.log->info("iteration {}: worst e_rel {:.4f} %{}", record.index, record.worst_percent,
                       record.rolled_back ? " (rolled back)" : "");
    Publish(CampaignPhase::kIterating, record.note);
  }

  void OnSessionState(const correction::MultiChannelSessionState& state) override {
    directory_.OnSessionState(state);
  }
  bool StopRequested() override { return context_.stop() || directory_.StopRequested(); }
  const core::StopFlag* FitStopFlag() override { return directory_.FitStopFlag(); }

  CampaignStatusRecord& status() { return status_; }

 private:
  MultiChannelCampaignDirectory& directory_;
  CampaignStatusRecord status_;
  std::vector<std::string> controlled_;
  const MultiChannelServeContext& context_;
};

}  // namespace

CampaignStatusRecord ServeMultiChannelCampaign(const CampaignRequestRecord& request,
                                               const CampaignStatusRecord& base,
                                               const MultiChannelServeContext& context) {
  const std::string source = "campaign " + request.campaign_id;
  if (request.output_dir.empty()) {
    throw std::invalid_argument(source +
                                ": a multi-channel campaign needs output_dir (its directory on "
                                "the corrector's host)");
  }
  // The rig file is what the rig node is checked against (below) and what DIR/rig.yaml, the
  // report and a resume take the rig from: without it nothing says which rig the campaign is for.
  if (request.rig_yaml.empty()) {
    throw std::invalid_argument(source +
                                ": a multi-channel campaign needs rig_yaml (the front end's rig "
                                "file, checked against the rig node before anything is played; "
                                "a front end of an older build sends none: update it)");
  }
  MultiChannelCampaignConfig config = ParseMultiChannelCampaignConfig(request.config_yaml, source);
  const std::string& dir = request.output_dir;

  DdsRigPortOptions rig_options = context.rig;
  rig_options.rig_id = request.rig_id;
  rig_options.campaign_id = request.campaign_id;
  DdsMultiChannelPlant rig(*context.participant, rig_options, context.log);
  // The rig file the directory will keep (DIR/rig.yaml: the report's drive limits, what a resume
  // runs on) must be the rig this corrector plays on, as the front end checked its own: a
  // request with another rig's file is refused before anything is written or played: the rate,
  // channels and limits RigInfo announces, then the rig id and the simulator's parameters.
  {
    const rig_sim::RoadSimulatorConfig file =
        ParseRoadRigConfig(request.rig_yaml, source + ": the request's rig_yaml");
    const rig_sim::RoadSimulatorRig file_rig(file);
    try {
      RequireSameRig(file_rig, rig.info());
      RequireSameRigParameters(file, rig.info());
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(source + ": the request's rig_yaml is not this rig: " +
                                  e.what());
    }
  }
  try {
    ResolveMultiChannelChannels(rig, &config);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  MultiChannelCampaignSettings& settings = config.settings;
  DriveSubsetPlant plant(rig, config.drives);
  const double fs_hz = rig.sample_rate_hz();

  // The reference against the rig this corrector reaches: its channels are the controlled ones,
  // in their order and units, at the rig's rate.
  if (request.reference_channels != settings.controlled) {
    throw std::invalid_argument(source + ": the reference's channels (" +
                                Joined(request.reference_channels) +
                                ") are not the controlled channels (" +
                                Joined(settings.controlled) + ") of rig " + request.rig_id);
  }
  const std::vector<std::string> controlled_units =
      UnitsOfChannels(settings.controlled, rig.response_channels());
  std::vector<std::string> drive_names;
  for (const auto& d : plant.drive_channels()) drive_names.push_back(d.name);

  // `rigloop campaign --attach --resume DIR` sends no reference when DIR holds none on its host
  // (the corrector's directory is on another one): the campaign's own is in the session state
  // here. The directory is locked before it is read, as for every campaign; a resume of nothing
  // is refused (no directory is made for it).
  std::unique_ptr<CampaignDirectoryLock> lock;
  std::optional<MultiChannelResumePoint> resume;
  Eigen::MatrixXd reference = request.reference;
  double reference_rate_hz = request.sample_rate_hz;
  if (request.resume && request.reference.rows() == 0) {
    if (!fs::exists(dir + "/session_state.txt")) {
      throw std::invalid_argument(source + ": nothing to resume in " + dir +
                                  " on the corrector's host (no session_state.txt); give "
                                  "--reference to start it again");
    }
    lock = std::make_unique<CampaignDirectoryLock>(dir, LockHolder(request.campaign_id));
    resume = LoadMultiChannelResumePoint(dir, drive_names, settings.controlled);
    if (!resume) {
      throw std::invalid_argument(source + ": nothing to resume in " + dir);
    }
    reference = resume->state.reference;
    reference_rate_hz = resume->state.sample_rate_hz;
  }
  for (std::size_t i = 0; i < controlled_units.size(); ++i) {
    if (request.reference_units[i] != controlled_units[i]) {
      throw std::invalid_argument(source + ": the reference's " + settings.controlled[i] +
                                  " is in " + request.reference_units[i] + ", rig " +
                                  request.rig_id + " measures it in " + controlled_units[i]);
    }
  }
  if (!core::SameSampleRate(reference_rate_hz, fs_hz)) {
    throw std::invalid_argument(source + ": the reference is sampled at " +
                                std::to_string(reference_rate_hz) + " Hz but rig " +
                                request.rig_id + " runs at " + std::to_string(fs_hz) + " Hz");
  }
  std::vector<correction::DriveChannelLimits> limits;
  for (const auto& d : plant.drive_channels()) limits.push_back({d.name, d.limits});
  try {
    correction::RequireUsableMultiChannelReference(reference, fs_hz, limits,
                                                   settings.controlled, settings.correction);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }

  // The request checked, the directory made and locked before it is read or anything is played
  // (a refused request leaves no directory behind): a second corrector for it stops here.
  if (!lock) {
    fs::create_directories(dir);
    lock = std::make_unique<CampaignDirectoryLock>(dir, LockHolder(request.campaign_id));
    // A directory with a session state is continued, never overwritten (a restarted corrector,
    // or --attach --resume with the reference); a campaign started with a given model records
    // it in model.json (model_given.txt).
    resume = LoadMultiChannelResumePoint(dir, drive_names, settings.controlled);
  }
  if (request.resume && !resume) {
    context.log->warn("nothing to resume in {}: starting the campaign from the beginning", dir);
  }
  std::shared_ptr<const MultiChannelModel> given;
  if (resume && resume->model) {
    given = resume->model;
  } else if (!resume && !request.model_json.empty()) {
    given = std::make_shared<const MultiChannelModel>(
        ParseMultiChannelModel(request.model_json, source + ": the given model"));
  }
  if (given) {
    RequireModelFits(*given, source + ": the given model", fs_hz, drive_names, settings.controlled,
                     controlled_units, settings.method);
  }
  if (resume && (resume->state.reference.rows() != reference.rows() ||
                 resume->state.reference.cols() != reference.cols() ||
                 resume->state.reference != reference)) {
    throw std::invalid_argument(source + ": " + dir +
                                " holds a campaign with another reference; choose another "
                                "directory");
  }

  MultiChannelSummaryContext summary =
      MakeSummaryContext(request.rig_id, plant, rig.response_channels(), settings, reference);
  summary.model_given = given != nullptr;  // true even if the campaign ends before taking it
  // What continues it: the front end attached again (a corrector serving the rig running).
  summary.resume_options = "--mode processes --attach";
  MultiChannelCampaignDirectory directory(dir, summary, settings.controlled, nullptr);
  if (!fs::exists(dir + "/campaign.yaml")) {
    io::WriteFileAtomically(dir + "/campaign.yaml", request.config_yaml);
  }
  // The rig file checked above against this rig node (the report's drive limits).
  if (!fs::exists(dir + "/rig.yaml")) {
    io::WriteFileAtomically(dir + "/rig.yaml", request.rig_yaml);
  }
  CampaignStatusRecord status = base;
  if (resume) {
    directory.ContinueFrom(*resume);
    status.replays = static_cast<std::uint32_t>((resume->model ? 0 : 1) +
                                                resume->state.history.size());
    for (const auto& record : resume->state.history) status.rollbacks += record.rolled_back;
    context.log->info("resuming {} after {} recorded iteration(s)", dir,
                      resume->state.history.size());
  } else {
    directory.WriteReference(reference);
  }
  const std::uint32_t replays_before = status.replays;  // a resumed campaign's, played before
  MultiChannelStatusObserver observer(directory, status, settings.controlled, context);
  context.log->info("multi-channel campaign {} on rig {}: drives {}; controlled {}; {} samples",
                    request.campaign_id, request.rig_id, Joined(drive_names),
                    Joined(settings.controlled), reference.rows());

  MultiChannelCampaignResult result;
  try {
    if (resume) {
      observer.Publish(CampaignPhase::kIdentifying, "resuming: fitting the model again");
      result = ResumeMultiChannelCampaign(plant, *resume, settings, &observer);
    } else if (given) {
      observer.Publish(CampaignPhase::kIterating,
                       "inverting the given model " + given->name + " (no identification run)");
      result = RunMultiChannelCampaignWithModel(plant, reference, fs_hz, *given, settings,
                                                &observer);
    } else {
      observer.Publish(CampaignPhase::kExciting, "playing the identification run");
      result = RunMultiChannelCampaign(plant, reference, fs_hz, settings, &observer);
    }
  } catch (const std::exception& e) {
    // The rig lost, or a stop that ended the wait for its answer: the iterations so far stay.
    // So for bad input found only once a replay was played here (no such case is known: an
    // frf.segment_length longer than the identification run, once found by the H1 after it, is
    // refused before the run now): a failure, not a refusal (that would be exit 2 for a campaign
    // that played, and its front end would remove a DIR it made).
    const bool played = observer.status().replays > replays_before;
    if (dynamic_cast<const std::runtime_error*>(&e) == nullptr &&
        !(played && dynamic_cast<const std::invalid_argument*>(&e) != nullptr)) {
      throw;
    }
    CampaignStatusRecord& final_status = observer.status();
    final_status.finished = true;
    final_status.outcome = observer.StopRequested() ? CampaignOutcome::kStopped
                                                    : CampaignOutcome::kFailed;
    final_status.message = e.what();  // a stop's says "stopped while waiting for the rig"
    if (final_status.outcome == CampaignOutcome::kStopped) {
      final_status.message += "; " + directory.ContinueCommand();
    }
    directory.WriteFailure(final_status.message, final_status.outcome);
    final_status.summary_json = io::ReadTextFile(dir + "/summary.json", "summary");
    WriteReport(dir, *context.log);
    return final_status;
  }
  CampaignStatusRecord& final_status = observer.status();
  final_status.finished = true;
  final_status.outcome = directory.WriteResult(result);
  final_status.message = result.message;
  if (final_status.outcome == CampaignOutcome::kStopped && final_status.message.empty()) {
    final_status.message = "stopped; " + directory.ContinueCommand();
  }
  final_status.replays = static_cast<std::uint32_t>(result.replays);
  final_status.rel_rms_error_percent = result.final_worst_percent;
  final_status.channels = result.controlled;
  final_status.channel_rel_rms_error_percent = result.final_percent;
  if (final_status.channels.size() != final_status.channel_rel_rms_error_percent.size()) {
    final_status.channels.clear();  // no best iteration (stopped before iteration 0)
    final_status.channel_rel_rms_error_percent.clear();
  }
  if (fs::exists(dir + "/summary.json")) {
    final_status.summary_json = io::ReadTextFile(dir + "/summary.json", "summary");
  }
  WriteReport(dir, *context.log);
  return final_status;
}

}  // namespace rigloop::services
