// `rigloop campaign` on a road simulator (two_post_halfcar.yaml, four_poster.yaml): the
// multi-channel campaign (services/campaign/multi_channel_campaign) with its settings from YAML
// (services/config/multi_channel_campaign_config), its reference from a CSV or RPC III file with
// one named channel per controlled channel, and the campaign directory of
// services/campaign/multi_channel_directory. In process by default; `--mode processes` starts
// the rig node (`rigloop node rig-sim` on DIR/rig.yaml) as a child process and plays every drive
// through it over DDS (services/campaign/dds_multi_channel_plant). Every input is checked before
// a directory is written or anything is played: one line, exit 2. --resume DIR continues from
// DIR's session state and recorded identification run (the same model fitted again), or DIR/
// model.json for a campaign started with --model FILE (an earlier campaign's model.json,
// services/campaign/multi_channel_model_file: no identification run). DIR/report.html
// (services/report/multi_channel_report) whatever the outcome. `--mode processes --attach`
// sends the campaign to the corrector node that serves the rig (services/nodes/
// multi_channel_corrector), which runs it and writes the directory on its host.
#include <yaml-cpp/yaml.h>

#include <unistd.h>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <spdlog/logger.h>

#include "core/drive_check.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/multi_channel_session.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/dds_multi_channel_plant.hpp"
#include "services/campaign/drive_subset_plant.hpp"
#include "services/campaign/graph_campaign.hpp"
#include "services/campaign/step_progress.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/campaign/multi_channel_reference.hpp"
#include "services/cli/campaign_options.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/config/yaml_keys.hpp"
#include "services/dds/participant.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
#include "services/io/output_path.hpp"
#include "services/logging.hpp"
#include "services/report/multi_channel_report.hpp"
#include "services/stop_signal.hpp"
#include "services/supervisor.hpp"

namespace rigloop::services::cli {
namespace fs = std::filesystem;
namespace {

// The options a multi-channel campaign does not take (yet), refused by name.
void RequireSupportedOptions(const CampaignCliOptions& o) {
  const auto refuse = [](const std::string& what) {
    throw std::invalid_argument(what +
                                " (a road simulator's campaign, docs/correction.md "
                                "\"Several channels from the command line\")");
  };
  if (!o.reference_channel.empty() || !o.reference_units.empty()) {
    refuse(
        "--reference-channel and --units: a multi-channel reference names every channel "
        "and its unit itself");
  }
  if (!o.reference_given && o.resume_dir.empty()) {
    refuse(
        "--reference FILE is needed: a CSV (t and one column per controlled channel) or an "
        "RPC III file with those channel names");
  }
}

std::string DefaultOutDir() {
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&now));
  return std::string("campaigns/") + stamp;
}

// DIR/report.html, whatever the outcome; a report that cannot be written is a warning.
template <class Log>
void WriteReport(const std::string& dir, Log& log) {
  try {
    log.info("report: {}", report::WriteMultiChannelReport(dir));
  } catch (const std::exception& e) {
    log.warn("no report written: {}", e.what());
  }
}


// --attach: the campaign runs in the corrector node that serves the rig (on its host, in the
// directory `dir` names there), sent as a CampaignRequest of the multi-channel settings schema;
// this process prints its progress and keeps campaign.yaml, rig.yaml and summary.json (the
// corrector writes the whole directory, the report included, on its host). The rig node's
// RigInfo must announce the rig of the local file before anything is sent (exit 2 otherwise); a
// refusal of the request's input by the corrector is bad input too (exit 2, its line).
template <class Log>
int RunAttached(const CampaignCliOptions& options, const rig_sim::MultiChannelPlant& rig,
                const rig_sim::RoadSimulatorConfig& rig_config, const std::string& rig_id,
                const std::string& settings_yaml, const std::vector<std::string>& controlled,
                const std::vector<std::string>& controlled_units,
                const MultiChannelReference& reference, const std::string& model_json,
                const std::string& dir, FrontEndDirectory& front_end, Log& log) {
  GraphCampaignOptions graph;
  graph.campaign_id = fs::path(dir).filename().string() + "-" +
                      std::to_string(std::time(nullptr)) + "-" + std::to_string(::getpid());
  graph.rig_id = rig_id;
  graph.settings_yaml = settings_yaml;
  graph.sample_rate_hz = reference.sample_rate_hz;
  graph.settings_schema = kMultiChannelSettingsSchema;
  graph.reference_channels = controlled;
  graph.reference_units = controlled_units;
  graph.reference = reference.values;
  // DIR/rig.yaml as this command wrote it (or the resumed campaign's own), for the corrector's
  // directory on its host.
  graph.rig_yaml = io::ReadTextFile(dir + "/rig.yaml", "rig config");
  graph.out_dir = dir;
  graph.attach = true;
  // --resume: the corrector continues its directory's session state (with no reference here,
  // the one recorded there).
  graph.resume = !options.resume_dir.empty();
  graph.model_json = model_json;
  graph.dds_profile = options.dds.profile_file;
  graph.dds_domain = options.dds.domain_id;
  graph.dds_partition = options.dds.EffectivePartition();
  const std::string security_dir = options.dds.EffectiveSecurityDir();
  if (!security_dir.empty()) {
    graph.security_dir = fs::absolute(security_dir).lexically_normal().string();
    graph.identity = options.dds.EffectiveIdentity();
  }
  graph.show_steps = true;
  graph.live_steps = IsTerminal(STDERR_FILENO);
  graph.check_rig = [&rig, &rig_config](const RigInfoRecord& info) {
    try {
      RequireSameRig(rig, info);
      RequireSameRigParameters(rig_config, info);
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(e.what());
    }
  };
  log.info("campaign {} for the corrector of rig {} (--attach): its directory is {} on the "
           "corrector's host",
           graph.campaign_id, rig_id, dir);
  const CampaignStatusRecord status = RunGraphCampaign(graph, std::cerr, Logger("graph"));
  // The corrector refused the request's input before anything was played: bad input, its one
  // line, exit 2, and DIR as it was before this command (FrontEndDirectory).
  if (status.finished && status.input_refused) throw std::invalid_argument(status.message);
  front_end.Keep();
  std::cout << "campaign " << ToString(status.outcome) << ": final worst e_rel "
            << status.rel_rms_error_percent << " % after " << status.replays << " replays\n";
  for (std::size_t i = 0; i < status.channels.size(); ++i) {
    std::cout << "  " << status.channels[i] << ": " << status.channel_rel_rms_error_percent[i]
              << " %\n";
  }
  // Named only once written (a front end stopped by a signal may end before the summary).
  if (fs::exists(dir + "/summary.json")) std::cout << "summary:    " << dir << "/summary.json\n";
  if (!status.message.empty()) std::cerr << "campaign: " << status.message << "\n";
  return ExitCode(status.outcome);
}

}  // namespace

int RunMultiChannelCampaignCommand(const CampaignCliOptions& options,
                                   const std::string& settings_source,
                                   const std::string& settings_yaml) {
  auto log = Logger("campaign");
  RequireSupportedOptions(options);
  // The rig, and the rig.yaml the directory keeps: the file's own keys, with --rig-id applied.
  // A resumed campaign runs on the rig DIR/rig.yaml records; a --rig or --rig-id that differs
  // is refused.
  const bool resuming = !options.resume_dir.empty();
  const std::string rig_file = resuming ? options.resume_dir + "/rig.yaml" : options.rig_file;
  rig_sim::RoadSimulatorConfig rig_config = LoadRoadRigConfig(rig_file);
  YAML::Node rig_yaml = ParseYaml(io::ReadTextFile(rig_file, "rig config"));
  if (resuming && (options.rig_given || !options.rig_id.empty())) {
    YAML::Node given = options.rig_given ? ParseYaml(io::ReadTextFile(options.rig_file, "rig config"))
                                         : ParseYaml(io::ReadTextFile(rig_file, "rig config"));
    if (!options.rig_id.empty()) given["rig_id"] = options.rig_id;
    YAML::Emitter a, b;
    a << rig_yaml;
    b << given;
    if (std::string(a.c_str()) != std::string(b.c_str())) {
      throw std::invalid_argument("--resume " + options.resume_dir + ": the rig differs from " +
                                  rig_file + "; a campaign resumes on the rig it ran on");
    }
  }
  if (!resuming && !options.rig_id.empty()) {
    rig_config.rig_id = options.rig_id;
    rig_yaml["rig_id"] = options.rig_id;
  }
  rig_sim::RoadSimulatorRig rig(rig_config);
  const double fs_hz = rig.sample_rate_hz();

  MultiChannelCampaignConfig config =
      ParseMultiChannelCampaignConfig(settings_yaml, settings_source);
  // correction.model nonlinear: the vehicle model's rig YAML (the file named, relative to the
  // working directory; resumed, the copy DIR/vehicle_model.yaml), before anything is written.
  VehicleModelOptions& vehicle = config.settings.vehicle_model;
  std::string vehicle_text;
  const std::string vehicle_file =
      resuming ? options.resume_dir + "/vehicle_model.yaml" : vehicle.file;
  if (vehicle.model == CorrectionModel::kNonlinear) {
    if (options.attach) {
      throw std::invalid_argument(settings_source +
                                  ": correction.model nonlinear runs in this process only (not "
                                  "with --attach: the corrector node has no vehicle model)");
    }
    if (!options.model_file.empty() && vehicle.fit_linearisations > 0) {
      throw std::invalid_argument(
          settings_source +
          ": correction.vehicle_model.fit_linearisations fits the vehicle model to the "
          "identification run, which --model skips (set it to 0 to correct on the model as "
          "given)");
    }
    vehicle_text = io::ReadTextFile(vehicle_file, "correction.vehicle_model.file");
    try {
      vehicle.start = ParseRoadRigConfig(vehicle_text, vehicle_file);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(settings_source + ": correction.vehicle_model.file: " + e.what());
    }
  }
  try {
    ResolveMultiChannelChannels(rig, &config);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(settings_source + ": " + e.what());
  }
  MultiChannelCampaignSettings& settings = config.settings;
  DriveSubsetPlant plant(rig, config.drives);
  if (vehicle.model == CorrectionModel::kNonlinear) {
    // Every drive of the rig (a `drives:` subset is refused by the drive channels' names).
    rig_sim::RoadSimulatorRig model(NoiseFreeModel(*vehicle.start));
    RequireVehicleModelFits(model, plant,
                            settings_source + ": correction.vehicle_model.file " + vehicle_file);
  }

  // The settings that need the rig's rate, and the identification drive itself (a refuse policy
  // refuses it here, not after the directory is made).
  correction::ExcitationOptions excitation = settings.excitation;
  excitation.sample_rate_hz = fs_hz;
  std::string why;
  if (!excitation.Validate(&why)) {
    throw std::invalid_argument(settings_source + ": identification: " + why);
  }
  if (excitation.duration_s > kMaxIdentificationDuration_s) {
    std::ostringstream msg;
    msg << settings_source << ": identification.duration_s is " << excitation.duration_s
        << " s; at most " << kMaxIdentificationDuration_s << " s";
    throw std::invalid_argument(msg.str());
  }
  if (!settings.inverse.Validate(fs_hz, &why)) {
    throw std::invalid_argument(settings_source + ": inverse: " + why);
  }
  std::vector<correction::DriveChannelLimits> limits;
  std::vector<std::string> drive_names;
  for (const auto& d : plant.drive_channels()) {
    limits.push_back({d.name, d.limits});
    drive_names.push_back(d.name);
  }
  const std::vector<std::string> controlled_units =
      UnitsOfChannels(settings.controlled, rig.response_channels());

  // A resumed campaign: its recorded identification run and session state (none if it was
  // stopped before its model: it starts again from the identification run, in DIR), or the
  // model DIR/model.json records for a campaign started with --model.
  std::optional<MultiChannelResumePoint> resume;
  std::shared_ptr<const MultiChannelModel> given;
  std::string model_source;
  if (!options.model_file.empty()) {
    model_source = "--model " + options.model_file;
    given = std::make_shared<const MultiChannelModel>(
        LoadMultiChannelModel(options.model_file, "--model"));
  }
  if (resuming) {
    resume = LoadMultiChannelResumePoint(options.resume_dir, drive_names, settings.controlled);
    const std::string stored = options.resume_dir + "/model.json";
    if (resume && resume->model) {
      given = resume->model;
      model_source = stored;
    } else if (!resume && fs::exists(options.resume_dir + "/model_given.txt")) {
      given = std::make_shared<const MultiChannelModel>(LoadMultiChannelModel(stored, "--resume"));
      model_source = stored;
    }
    // Attached, the session state is in the corrector's directory, on its host: without one
    // here (DIR not shared with it) the corrector takes the reference from its own.
    if (!resume && !options.reference_given && !options.attach) {
      throw std::invalid_argument("--resume " + options.resume_dir +
                                  ": nothing to resume (no session_state.txt); give --reference "
                                  "to start it again from " +
                                  (given ? "its model.json" : "the identification run"));
    }
  }
  if (given) {
    // Checked here, before a directory is written or a rig node started.
    RequireModelFits(*given, model_source, fs_hz, drive_names, settings.controlled,
                     controlled_units, settings.method);
  } else {
    correction::MultiChannelExcitation id_drive;
    try {
      id_drive = correction::GenerateMultiChannelExcitation(excitation, limits,
                                                            settings.correction.safety,
                                                            settings.excitation_shape);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(settings_source + ": " + e.what());
    }
    // A vehicle model to be fitted must simulate the start of that run (checked here too, before
    // a directory is written; a resume plays no run and fits nothing).
    if (vehicle.model == CorrectionModel::kNonlinear && vehicle.fit_linearisations > 0 &&
        !resume) {
      RequireVehicleModelSimulates(
          NoiseFreeModel(*vehicle.start), id_drive.drive_m, fs_hz, vehicle,
          settings_source + ": correction.vehicle_model.file " + vehicle_file);
    }
  }
  // The reference: every controlled channel by name, at the rig's rate, usable; resumed, the
  // session's own (a --reference given must be the same).
  MultiChannelReference reference;
  if (options.reference_given) {
    reference = ReadMultiChannelReference(
        options.reference_file, io::TimeHistoryFormatFromString(options.reference_format),
        settings.controlled, rig.response_channels());
  }
  if (resume) {
    const Eigen::MatrixXd& stored = resume->state.reference;
    if (options.reference_given &&
        (reference.values.rows() != stored.rows() || reference.values.cols() != stored.cols() ||
         reference.values != stored)) {
      throw std::invalid_argument("--resume " + options.resume_dir + ": " +
                                  options.reference_file +
                                  " is not the reference the campaign ran with (leave it out: "
                                  "the campaign's own is in its session state)");
    }
    reference.values = stored;
    reference.sample_rate_hz = resume->state.sample_rate_hz;
  }
  // --attach --resume with no session state here and no --reference: the corrector's own
  // reference, checked there against its session state and the rig.
  const bool reference_in_corrector = resuming && options.attach && !resume &&
                                      !options.reference_given;
  if (reference_in_corrector) {
    reference.values.resize(0, static_cast<Eigen::Index>(settings.controlled.size()));
    reference.sample_rate_hz = fs_hz;
  }
  if (!core::SameSampleRate(reference.sample_rate_hz, fs_hz)) {
    std::ostringstream msg;
    msg << options.reference_file << ": the reference is at " << reference.sample_rate_hz
        << " Hz, the rig " << rig_config.rig_id << " runs at " << fs_hz << " Hz";
    throw std::invalid_argument(msg.str());
  }
  try {
    if (!reference_in_corrector) {
      correction::RequireUsableMultiChannelReference(reference.values, fs_hz, limits,
                                                     settings.controlled, settings.correction);
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(options.reference_file + ": " + e.what());
  }

  const std::string dir = fs::absolute(options.out_dir.empty() ? DefaultOutDir() : options.out_dir)
                              .lexically_normal()
                              .string();
  // Held to the end, taken before anything is written to DIR: a campaign running there is never
  // touched by this one (the front end writes DIR itself, in both modes).
  const std::string campaign_id = fs::path(dir).filename().string() + "-" +
                                  std::to_string(std::time(nullptr)) + "-" +
                                  std::to_string(::getpid());
  FrontEndDirectory front_end(dir, LockHolder(campaign_id), resuming);
  if (!resuming &&
      (fs::exists(dir + "/identification.csv") || fs::exists(dir + "/model.json") ||
       fs::exists(dir + "/session_state.txt") || fs::exists(dir + "/summary.json"))) {
    throw std::invalid_argument(dir + " holds an earlier campaign: continue it with --resume " +
                                dir + ", or choose another --out");
  }
  if (!resuming) {  // a resumed campaign's are DIR's own, unchanged
    io::WriteFileAtomically(dir + "/campaign.yaml", settings_yaml);
    YAML::Emitter out;
    out << rig_yaml;
    io::WriteFileAtomically(dir + "/rig.yaml", std::string(out.c_str()) + "\n");
    // The vehicle model as read: what a resumed campaign corrects on.
    if (!vehicle_text.empty()) io::WriteFileAtomically(dir + "/vehicle_model.yaml", vehicle_text);
  }
  if (options.attach) {
    // The model the corrector inverts when it starts the campaign (again): --model, or a
    // resumed campaign's own model.json when it was started with one and recorded nothing.
    std::string model_json;
    if (!options.model_file.empty()) {
      model_json = io::ReadTextFile(options.model_file, "--model");
    } else if (resuming && !resume && given) {
      model_json = io::ReadTextFile(model_source, "--resume");
    }
    return RunAttached(options, rig, rig_config, rig_config.rig_id, settings_yaml,
                       settings.controlled, controlled_units, reference, model_json, dir, front_end,
                       *log);
  }
  front_end.Keep();
  MultiChannelSummaryContext context = MakeSummaryContext(
      rig_config.rig_id, plant, rig.response_channels(), settings, reference.values);
  context.model_given = given != nullptr;
  if (options.reference_given) context.reference_file = options.reference_file;
  context.model_file = options.model_file;
  MultiChannelCampaignDirectory directory(dir, context, settings.controlled, &std::cerr);
  if (resume) {
    directory.ContinueFrom(*resume);
    log->info("resuming {} after {} recorded iteration(s)", dir, resume->state.history.size());
  } else {
    directory.WriteReference(reference.values);
  }

  std::string drives_text, controlled_text;
  for (const std::string& d : context.drives) drives_text += (drives_text.empty() ? "" : ", ") + d;
  for (const std::string& c : settings.controlled) {
    controlled_text += (controlled_text.empty() ? "" : ", ") + c;
  }
  log->info(
      "multi-channel campaign on rig {} ({}): drives {}; controlled {}; {} s of "
      "reference; method {}, coupling {}; results in {}",
      rig_config.rig_id,
      options.mode_given && options.mode == "processes" ? "rig node over DDS" : "in process",
      drives_text, controlled_text,
      static_cast<double>(reference.values.rows()) / fs_hz, ToString(settings.method),
      correction::ToString(settings.coupling), dir);
  if (!resume && given) {
    std::cerr << "campaign: model " << given->name << " from " << model_source
              << ", no identification run\n";
  } else if (!resume) {
    std::cerr << "campaign: identification run: " << excitation.duration_s << " s at " << fs_hz
              << " Hz on " << context.drives.size() << " drive channels\n";
  }

  if (StopRequested()) return kExitStoppedBySignal;
  // --mode processes: the rig node as a child process on DIR/rig.yaml (the rig as the directory
  // states it), reached over DDS; the campaign runs here, unchanged, on its plant. A rig node
  // that dies is not restarted: the campaign fails with the reason (summary.json: failed).
  const bool processes = options.mode_given && options.mode == "processes";
  Supervisor supervisor;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<DdsMultiChannelPlant> remote;
  const auto rig_down = [&supervisor](const std::string& why) {
    const std::string exited = supervisor.FirstExited();
    return exited.empty() ? why : why + " (rig node down: " + exited + ")";
  };
  rig_sim::MultiChannelPlant* target = &rig;
  if (processes) {
    const std::string logs = dir + "/logs";
    fs::create_directories(logs);
    ChildSpec child;
    child.name = "rig-sim";
    child.argv = {Supervisor::SelfExecutable(), "node", "rig-sim", "--rig", dir + "/rig.yaml",
                  "--rig-id", rig_config.rig_id, "--dds-domain",
                  std::to_string(options.dds.domain_id), "--dds-partition",
                  options.dds.EffectivePartition()};
    if (!options.dds.profile_file.empty()) {
      child.argv.insert(child.argv.end(), {"--dds-profile", options.dds.profile_file});
    }
    const std::string security_dir = options.dds.EffectiveSecurityDir();
    if (!security_dir.empty()) {
      child.argv.insert(child.argv.end(), {"--security", fs::absolute(security_dir).string(),
                                           "--identity", "rig-sim"});
    }
    child.log_file = logs + "/rig-sim.log";
    supervisor.Start(child);
    participant =
        std::make_unique<dds::Participant>(options.dds.ToParticipantOptions("rigloop campaign"));
    log->info("DDS: {} ({}); campaign {}", participant->profile_file(), participant->Where(),
              campaign_id);
    DdsRigPortOptions port;
    port.rig_id = rig_config.rig_id;
    port.campaign_id = campaign_id;
    port.max_sends = 1;  // its node is not restarted: a lost node ends the campaign
    // The node's start on a loaded host: exec, DDS discovery, its 2 s check for a rival.
    port.discovery_timeout = std::chrono::milliseconds(60000);
    try {
      remote = std::make_unique<DdsMultiChannelPlant>(*participant, port, Logger("rig-port"));
      RequireSameRig(rig, remote->info());
      RequireSameRigParameters(rig_config, remote->info());
    } catch (const std::runtime_error& e) {
      const std::string why = rig_down(e.what());
      directory.WriteFailure(why);
      WriteReport(dir, *log);
      std::cerr << "campaign failed: " << why << "\n";
      return ExitCode(CampaignOutcome::kFailed);
    }
    target = remote.get();
  }
  DriveSubsetPlant played_on(*target, config.drives);
  MultiChannelCampaignResult result;
  try {
    if (resume) {
      result = ResumeMultiChannelCampaign(played_on, *resume, settings, &directory);
    } else if (given) {
      result = RunMultiChannelCampaignWithModel(played_on, reference.values, fs_hz, *given,
                                                settings, &directory);
    } else {
      result = RunMultiChannelCampaign(played_on, reference.values, fs_hz, settings, &directory);
    }
  } catch (const std::runtime_error& e) {
    if (!processes) throw;
    if (StopRequested()) {
      directory.WriteFailure(std::string("stopped while waiting for the rig: ") + e.what() +
                                 "; " + directory.ContinueCommand(),
                             CampaignOutcome::kStopped);
      WriteReport(dir, *log);
      return ExitCode(CampaignOutcome::kStopped);
    }
    const std::string why = rig_down(e.what());
    directory.WriteFailure(why);
    WriteReport(dir, *log);
    std::cerr << "campaign failed: " << why << "\n";
    return ExitCode(CampaignOutcome::kFailed);
  }
  const CampaignOutcome outcome = directory.WriteResult(result);
  WriteReport(dir, *log);

  std::cout << "campaign " << ToString(outcome) << ": final worst e_rel "
            << result.final_worst_percent << " % after " << result.replays << " replays\n";
  for (std::size_t i = 0; i < result.controlled.size() && i < result.final_percent.size(); ++i) {
    std::cout << "  " << result.controlled[i] << ": " << result.final_percent[i] << " %";
    if (i < context.noise_floor_percent.size()) {
      std::cout << " (noise floor " << context.noise_floor_percent[i] << " %)";
    }
    std::cout << "\n";
  }
  // Only the files there are: a campaign stopped before iteration 0 has no drive_final.
  if (result.final_drive_m.size() > 0) {
    std::cout << "drive file: " << dir << "/drive_final.csv (RPC III: drive_final.drv)\n";
  }
  std::cout << "summary:    " << dir << "/summary.json\n";
  if (!result.message.empty()) {
    std::cerr << "campaign: " << result.message << "\n";
  } else if (outcome == CampaignOutcome::kStopped) {
    std::cerr << "campaign: stopped; " << directory.ContinueCommand() << "\n";
  }
  if (StopRequested()) return ExitCode(CampaignOutcome::kStopped);
  return ExitCode(outcome);
}

}  // namespace rigloop::services::cli
