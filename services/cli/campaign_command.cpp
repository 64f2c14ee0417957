// `rigloop campaign`: one drive-correction campaign, as the DDS process graph (default) or in
// one process. Both modes run the same CampaignRunner and write the same campaign directory:
// a copy of the settings, identification.csv, model.json, iterations/NNN_{drive,response}.csv,
// session_state.txt, drive_final.csv, drive_final.drv (RPC III) and summary.json (rigloop.campaign/2).
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <CLI/CLI.hpp>
#include <spdlog/logger.h>

#include "correction/correction_session.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/graph_campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/model_file.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/campaign/step_progress.hpp"
#include "services/cli/campaign_options.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/dds_options.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/config/yaml_keys.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
#include "services/io/json_reader.hpp"
#include "services/io/output_path.hpp"
#include "services/logging.hpp"
#include "services/report/campaign_report.hpp"
#include "services/security/lab_credentials.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace fs = std::filesystem;
namespace {

YAML::Node LoadYaml(const std::string& text, const std::string& source) {
  try {
    YAML::Node root = ParseYaml(text);
    return root.IsNull() ? YAML::Node(YAML::NodeType::Map) : root;
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
}

// `root` with the command line's overrides applied, as YAML text: what the corrector receives
// and what the campaign directory keeps.
std::string WithOverrides(YAML::Node root, const CampaignCliOptions& options) {
  if (!options.method.empty()) root["method"] = options.method;
  if (options.tolerance_percent) {
    root["correction"]["tolerance_percent"] = *options.tolerance_percent;
  }
  if (options.max_iterations) root["correction"]["max_iterations"] = *options.max_iterations;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

// Every scalar of a settings tree as dotted key -> text, numbers in one canonical form, so that
// two files that say the same compare equal.
void Flatten(const YAML::Node& node, const std::string& key,
             std::map<std::string, std::string>* out) {
  if (node.IsMap()) {
    for (const auto& entry : node) {
      const std::string name = entry.first.Scalar();
      Flatten(entry.second, key.empty() ? name : key + "." + name, out);
    }
  } else if (node.IsSequence()) {
    std::string joined = "[";
    for (std::size_t i = 0; i < node.size(); ++i) {
      joined += (i ? ", " : "") + node[i].as<std::string>("?");
    }
    (*out)[key] = joined + "]";
  } else if (node.IsScalar()) {
    double number = 0;
    std::string text = node.Scalar();
    if (YAML::convert<double>::decode(node, number)) {
      std::ostringstream canonical;
      canonical.precision(17);
      canonical << number;
      text = canonical.str();
    }
    (*out)[key] = text;
  }
}

// The first setting that differs between two settings texts, named with both values.
std::string SettingsDifference(const std::string& stored, const std::string& given) {
  std::map<std::string, std::string> a, b;
  Flatten(LoadYaml(stored, "campaign.yaml"), "", &a);
  Flatten(LoadYaml(given, "the command line"), "", &b);
  for (const auto& [key, value] : b) {
    const auto it = a.find(key);
    if (it == a.end()) return key + " is " + value + " here but not set in the campaign";
    if (it->second != value) return key + " is " + value + " here but " + it->second + " in the campaign";
  }
  for (const auto& [key, value] : a) {
    if (!b.count(key)) return key + " is " + value + " in the campaign but not set here";
  }
  return {};
}

std::string DefaultOutDir() {
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&now));
  return std::string("campaigns/") + stamp;
}

// "noise floor: 0.0345 % (rig); final e_rel 5.51x the floor" from summary.json's text, or
// "noise floor: not known (...)"; "" without a summary (a failed campaign's).
std::string NoiseFloorLine(const std::string& summary_json) {
  if (summary_json.empty()) return {};
  io::JsonValue summary;
  try {
    summary = io::ParseJson(summary_json);
  } catch (const std::invalid_argument&) {
    return {};
  }
  const double floor = summary.NumberAt("noise_floor_percent");
  std::ostringstream line;
  if (!(floor > 0)) {
    line << "noise floor: not known (the rig does not know its transducer noise and the setting "
            "measurement_noise_rms_m is not given)";
  } else {
    line << "noise floor: " << floor << " % (" << summary.TextAt("noise_floor_source")
         << "); final e_rel " << std::setprecision(3) << summary.NumberAt("noise_floor_ratio")
         << "x the floor";
  }
  // The kept drive honestly: its e_rel over its replays and how much a single replay scatters
  // (docs/correction.md, "Stopping at the floor"); absent from an older summary.
  const io::JsonValue* kept = summary.Find("kept_drive_rel_rms_error_percent");
  const io::JsonValue* scatter = summary.Find("replay_scatter_percent");
  if (kept != nullptr && scatter != nullptr) {
    line << "\nkept drive: e_rel " << std::setprecision(4) << kept->Number() << " % over "
         << summary.NumberAt("kept_drive_replays") << " replay(s); ";
    if (scatter->Number() > 0) {
      line << "a single replay scatters by up to +-" << std::setprecision(3) << scatter->Number()
           << " %";
      const double measured = summary.NumberAt("non_repeating_floor_percent");
      if (measured > 0) {
        line << " (non-repeating floor " << std::setprecision(3) << measured
             << " % measured from its replays)";
      } else {
        line << " (from the noise floor)";
      }
    } else {
      line << "the replay scatter is not known";
    }
  }
  return line.str();
}

// The result lines and the exit code, the same in both modes (ExitCode of the outcome).
int Report(CampaignOutcome outcome, double error_percent, int replays, const std::string& dir,
           const std::string& message, const std::string& summary_json) {
  std::cout << "campaign " << ToString(outcome) << ": final e_rel " << error_percent << " % after "
            << replays << " replays\n";
  if (const std::string floor = NoiseFloorLine(summary_json); !floor.empty()) {
    std::cout << floor << "\n";
  }
  // Only the files there are: a campaign stopped before its first replay has no drive_final,
  // and one stopped before the summary was written (or an attached one whose corrector writes
  // on another host) has none here either.
  if (fs::exists(dir + "/drive_final.csv")) {
    std::cout << "drive file: " << dir << "/drive_final.csv (RPC III: drive_final.drv)\n";
  }
  if (fs::exists(dir + "/summary.json")) std::cout << "summary:    " << dir << "/summary.json\n";
  if (!message.empty()) std::cerr << "campaign: " << message << "\n";
  // Stopped by a signal: the directory holds every finished iteration and can be resumed.
  if (StopRequested()) return ExitCode(CampaignOutcome::kStopped);
  return ExitCode(outcome);
}

// DIR/report.html, whatever the outcome; a report that cannot be written is a warning, never
// the campaign's failure.
template <class Log>
void WriteReport(const std::string& dir, CampaignOutcome outcome, const std::string& message,
                 Log& log) {
  try {
    report::ReportContext context;
    context.outcome = StopRequested() ? CampaignOutcome::kStopped : outcome;
    context.message = message;
    const auto t = std::chrono::steady_clock::now();
    const std::string file = report::WriteCampaignReport(dir, context);
    log.info("report: {} ({:.2f} s)", file,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count());
  } catch (const std::exception& e) {
    log.warn("no report written: {}", e.what());
  }
}

int RunCampaign(CampaignCliOptions options) {
  auto log = Logger("campaign");
  if (options.mode != "processes" && options.mode != "in-process") {
    throw std::invalid_argument("--mode must be processes or in-process, not '" + options.mode +
                                "'");
  }
  if (options.attach && options.mode != "processes") {
    throw std::invalid_argument("--attach needs --mode processes");
  }
  if (options.tolerance_percent &&
      !(std::isfinite(*options.tolerance_percent) && *options.tolerance_percent >= 0)) {
    throw std::invalid_argument("--tolerance must be a finite percentage >= 0, not " +
                                std::to_string(*options.tolerance_percent));
  }
  if (options.max_iterations && *options.max_iterations < 0) {
    throw std::invalid_argument("--max-iterations must be >= 0, not " +
                                std::to_string(*options.max_iterations));
  }
  if (!options.model_file.empty() && !options.resume_dir.empty()) {
    throw std::invalid_argument(
        "--model starts a campaign with an earlier campaign's model; --resume DIR continues "
        "with the model DIR records: leave out --model");
  }
  // A road simulator: the multi-channel campaign (its own settings keys and defaults file).
  // Resumed with the settings and the rig DIR records, as one channel's.
  if (!options.resume_dir.empty() && IsRoadRigConfig(options.resume_dir + "/rig.yaml")) {
    if (!options.out_dir.empty() && options.out_dir != options.resume_dir) {
      throw std::invalid_argument("--resume DIR continues in DIR; leave out --out");
    }
    options.out_dir = options.resume_dir;
    const std::string stored_settings =
        io::ReadTextFile(options.resume_dir + "/campaign.yaml", "campaign settings");
    const std::string given = WithOverrides(
        options.config_given
            ? LoadYaml(io::ReadTextFile(options.config_file, "campaign config"), options.config_file)
            : LoadYaml(stored_settings, "campaign.yaml"),
        options);
    const std::string settings_change = SettingsDifference(stored_settings, given);
    if (!settings_change.empty()) {
      throw std::invalid_argument("--resume " + options.resume_dir + ": " + settings_change +
                                  " (a resumed campaign keeps its settings)");
    }
    return RunMultiChannelCampaignCommand(options, options.resume_dir + "/campaign.yaml",
                                          stored_settings);
  }
  if (options.resume_dir.empty() && IsRoadRigConfig(options.rig_file)) {
    const std::string config_file =
        options.config_given ? options.config_file
                             : dds::ConfigDir() + "/campaigns/multi_axis_default.yaml";
    return RunMultiChannelCampaignCommand(
        options, config_file,
        WithOverrides(LoadYaml(io::ReadTextFile(config_file, "campaign config"), config_file), options));
  }
  std::string settings_yaml;
  rig_sim::Msp25Config rig_config;
  bool stored_rig_completed = false;  // DIR's rig.yaml predates keys LoadRecordedRigConfig filled
  if (!options.resume_dir.empty()) {
    if (!options.out_dir.empty() && options.out_dir != options.resume_dir) {
      throw std::invalid_argument("--resume DIR continues in DIR; leave out --out");
    }
    if (!fs::is_directory(options.resume_dir)) {
      throw std::invalid_argument("--resume: no campaign directory " + options.resume_dir);
    }
    options.out_dir = options.resume_dir;
    // A resumed campaign runs with its own settings and on its own rig, as DIR states them;
    // anything given here that differs is refused, so campaign.yaml and rig.yaml stay true.
    const std::string stored_settings = io::ReadTextFile(options.resume_dir + "/campaign.yaml", "campaign settings");
    const std::string given = WithOverrides(
        options.config_given ? LoadYaml(io::ReadTextFile(options.config_file, "campaign config"), options.config_file)
                             : LoadYaml(stored_settings, "campaign.yaml"),
        options);
    const std::string settings_change = SettingsDifference(stored_settings, given);
    if (!settings_change.empty()) {
      throw std::invalid_argument("--resume " + options.resume_dir + ": " + settings_change +
                                  " (a resumed campaign keeps its settings)");
    }
    settings_yaml = stored_settings;
    const std::string stored_rig = options.resume_dir + "/rig.yaml";
    if (!fs::exists(stored_rig)) {
      throw std::invalid_argument("--resume " + options.resume_dir +
                                  ": no rig.yaml (the rig the campaign ran on is not recorded)");
    }
    rig_config = LoadRecordedRigConfig(stored_rig, &stored_rig_completed);
    if (options.rig_given || !options.rig_id.empty()) {
      rig_sim::Msp25Config given_rig = options.rig_given ? LoadRigConfig(options.rig_file) : rig_config;
      if (!options.rig_id.empty()) given_rig.rig_id = options.rig_id;
      const std::string rig_change = RigConfigDifference(rig_config, given_rig);
      if (!rig_change.empty()) {
        throw std::invalid_argument("--resume " + options.resume_dir + ": the rig differs from " +
                                    stored_rig + " (" + rig_change +
                                    "); a campaign resumes on the rig it ran on");
      }
    }
  } else {
    settings_yaml = WithOverrides(LoadYaml(io::ReadTextFile(options.config_file, "campaign config"),
                                           options.config_file),
                                  options);
    rig_config = LoadRigConfig(options.rig_file);
    if (!options.rig_id.empty()) rig_config.rig_id = options.rig_id;
  }
  CampaignSettings settings = ParseCampaignSettings(settings_yaml, options.config_file);
  // With --attach the rig is elsewhere: its rate comes from its RigInfo, checked by the
  // corrector; locally only the file's own uniformity is checked.
  const double rate = options.attach ? 0.0 : rig_config.rates.output_hz;
  ReferenceFileOptions reference_options;
  reference_options.channel = options.reference_channel;
  reference_options.units = options.reference_units;
  reference_options.format = io::TimeHistoryFormatFromString(options.reference_format);
  const SignalCsv reference = ReadReferenceFile(options.reference_file, rate, reference_options);
  // --model: read and checked (a model of this rig's rate that can be inverted) before anything
  // is played; with --attach the corrector checks the rate against the rig it reaches.
  std::optional<SavedModel> given_model;
  if (!options.model_file.empty()) {
    if (settings.method != CorrectionMethod::kParametric) {
      throw std::invalid_argument("--model needs the parametric method (the settings say " +
                                  ToString(settings.method) + ")");
    }
    given_model = LoadSavedModel(options.model_file, rate);
  }
  if (!options.attach) {
    RequireWithinBounds(settings, rig_config.rates.output_hz);
    RequireFittableCandidates(settings, rig_config.rates.output_hz);
    // Under safety.policy: refuse an excitation beyond the limits would be refused only once
    // the nodes run (exit 1 as the graph, 2 in process): it depends on nothing but the settings
    // and the rig, so it is checked here, in both modes.
    (void)IdentificationDrive(settings, rig_config.rates.output_hz, rig_config.limits);
    // All of the reference's checks before a node starts or anything is played, in both modes.
    try {
      correction::RequireUsableReference(reference.values, reference.sample_rate_hz,
                                         rig_config.limits, settings.correction);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.reference_file + ": " + e.what());
    }
  }
  // A secured lab: every identity this campaign's processes take verifies before anything is
  // written or started (a node would refuse later, with the same line, in its log).
  const std::string security_dir = options.dds.EffectiveSecurityDir();
  if (options.mode == "processes" && !security_dir.empty()) {
    (void)security::VerifyIdentity(security_dir, options.dds.EffectiveIdentity());
    if (!options.attach) {
      for (const char* node : {"rig-sim", "identifier", "corrector"}) {
        (void)security::VerifyIdentity(security_dir, node);
      }
    }
  }
  if (options.out_dir.empty()) options.out_dir = DefaultOutDir();
  const std::string dir = fs::absolute(options.out_dir).lexically_normal().string();
  // Unique on the domain, readable in logs: the directory's name plus when and by whom.
  settings.campaign_id = fs::path(dir).filename().string() + "-" +
                         std::to_string(std::time(nullptr)) + "-" + std::to_string(::getpid());
  // Held to the end, taken before anything is written to DIR: a campaign running there (this
  // front end's or its corrector's) is never touched by this one (in every mode).
  FrontEndDirectory front_end(dir, LockHolder(settings.campaign_id), !options.resume_dir.empty());
  const bool recorded = fs::exists(dir + "/session_state.txt");
  if (options.resume_dir.empty() && recorded) {
    throw std::invalid_argument(dir + " holds an earlier campaign: continue it with --resume " +
                                options.out_dir + ", or choose another --out");
  }
  const std::string rig_yaml = dir + "/rig.yaml";
  if (options.resume_dir.empty()) {  // a resumed campaign's are DIR's own, unchanged
    io::WriteFileAtomically(dir + "/campaign.yaml", settings_yaml);
    io::WriteFileAtomically(rig_yaml, RigConfigYaml(rig_config));
  } else if (recorded) {
    // The reference the session records, checked before reference.csv would be written over.
    try {
      RequireResumedReference(
          correction::DeserializeSessionState(
              io::ReadTextFile(dir + "/session_state.txt", "session state")),
          reference.values);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--resume " + options.resume_dir + ": " + e.what() + " (" +
                                  options.reference_file + ")");
    }
  }
  // A rig.yaml from before the solver keys gets the values the campaign ran on written in, so
  // that it states the rig that runs now too (processes mode's rig node reads the file).
  if (stored_rig_completed) io::WriteFileAtomically(rig_yaml, RigConfigYaml(rig_config));
  // The reference as the campaign reproduces it (m, at its rate), for the report.
  WriteSignalCsv(dir + "/reference.csv", reference.sample_rate_hz, {"reference"}, {&reference.values});
  log->info("campaign {} on rig {} ({} mode): {} s of reference, results in {}",
            settings.campaign_id, rig_config.rig_id, options.mode,
            static_cast<double>(reference.values.size()) / reference.sample_rate_hz, dir);
  log->info("identification run: {} s at {} Hz, about {:.0f} MB while it is fitted",
            settings.excitation.duration_s, rig_config.rates.output_hz,
            IdentificationMemoryBytes(settings, rig_config.rates.output_hz) / 1e6);

  if (options.mode == "in-process") {
    front_end.Keep();
    rig_sim::Msp25Rig rig(rig_config);
    PlantRigPort rig_port(rig, "msp25-sim");
    LocalIdentifier identifier(StopRequestFlag());
    CampaignRunner runner(rig_port, identifier, settings);
    if (given_model) runner.UseModel(*given_model);
    CampaignDirectory directory(dir, reference.sample_rate_hz, &std::cerr);
    directory.ShowSteps(IsTerminal(STDERR_FILENO));
    std::optional<ResumePoint> resume;
    if (!options.resume_dir.empty()) resume = LoadResumePoint(dir);
    if (!options.resume_dir.empty() && !resume) {
      log->warn("nothing to resume in {}: starting from the identification run", dir);
    }
    const CampaignResult result = resume ? runner.Resume(reference.values, *resume, &directory)
                                         : runner.Run(reference.values, &directory);
    directory.WriteResult(result);
    WriteReport(dir, result.outcome, result.message, *log);
    return Report(result.outcome, result.final_rel_rms_error_percent, result.replays, dir,
                  result.message, CampaignSummaryJson(result));
  }

  GraphCampaignOptions graph;
  graph.campaign_id = settings.campaign_id;
  graph.rig_id = rig_config.rig_id;
  graph.rig_file = rig_yaml;  // the rig as the directory states it
  graph.settings_yaml = settings_yaml;
  graph.reference_m = reference.values;
  graph.sample_rate_hz = reference.sample_rate_hz;
  graph.out_dir = dir;
  graph.show_steps = true;
  graph.live_steps = IsTerminal(STDERR_FILENO);
  graph.attach = options.attach;
  graph.resume = !options.resume_dir.empty();
  if (given_model) graph.model_json = given_model->json;
  graph.dds_profile = options.dds.profile_file;
  graph.dds_domain = options.dds.domain_id;
  graph.dds_partition = options.dds.EffectivePartition();
  if (!security_dir.empty()) {
    graph.security_dir = fs::absolute(security_dir).lexically_normal().string();
    graph.identity = options.dds.EffectiveIdentity();
  }
  // Nodes started here log in DIR/logs: kept from now on. Attached, nothing but this command's
  // own files is in DIR until the corrector has taken the request.
  if (!options.attach) front_end.Keep();
  const CampaignStatusRecord status = RunGraphCampaign(graph, std::cerr, log);
  // The corrector refused the request's input before anything was played: bad input, its one
  // line, exit 2, and DIR as it was before this command (FrontEndDirectory).
  if (status.finished && status.input_refused) throw std::invalid_argument(status.message);
  front_end.Keep();
  WriteReport(dir, status.outcome, status.message, *log);
  return Report(status.outcome, status.rel_rms_error_percent,
                static_cast<int>(status.replays), dir, status.message, status.summary_json);
}

}  // namespace

std::unique_ptr<CampaignDirectoryLock> LockOrRefuse(const std::string& dir,
                                                    const std::string& holder, bool resuming) {
  try {
    return LockForFrontEnd(dir, holder);
  } catch (const DirectoryInUse& e) {
    throw std::invalid_argument(std::string(e.what()) +
                                (resuming ? ": resume it once that campaign has ended"
                                          : ": wait for it to end, or choose another --out"));
  }
}

FrontEndDirectory::FrontEndDirectory(const std::string& dir, const std::string& holder,
                                     bool resuming)
    : dir_(dir), made_(!fs::exists(dir)) {
  io::MakeOutputDirectory("--out", dir);
  try {
    lock_ = LockOrRefuse(dir, holder, resuming);
  } catch (...) {
    if (made_) fs::remove_all(dir);  // empty but for a lock file of ours
    throw;
  }
}

FrontEndDirectory::~FrontEndDirectory() {
  if (!kept_) Refuse();
}

void FrontEndDirectory::Refuse() {
  if (!lock_) return;
  lock_->Discard();
  lock_.reset();
  // Everything in a DIR this command made was written by it, under its lock.
  std::error_code ignored;
  if (made_) fs::remove_all(dir_, ignored);
}

void RegisterCampaignCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<CampaignCliOptions>();
  const std::string config = dds::ConfigDir();
  options->config_file = config + "/campaigns/default.yaml";
  options->reference_file = config + "/references/road_profile_60s.csv";
  options->rig_file = config + "/rigs/msp25_bypass_closed.yaml";
  CLI::App* cmd = root.add_subcommand(
      "campaign",
      "Find the drive that makes the rig follow a reference: excite, identify, iterate.\n"
      "Exit code 0 when the campaign finished (converged, at_floor, stalled or at the iteration "
      "limit; the status says which), 3 when it diverged (the best drive is kept), 4 when a drive "
      "was refused (by safety.policy: refuse or by the rig; the best drive so far is kept), 1 when "
      "it failed, "
      "2 for bad input, 130 when stopped by SIGINT/SIGTERM (DIR can be resumed); the same in "
      "both modes.");
  cmd->add_option("--mode", options->mode,
                  "processes: rig-sim, identifier and corrector as DDS processes; "
                  "in-process: everything in this process (a road simulator's campaign runs in "
                  "process unless --mode processes is given: then only its rig node is a "
                  "process, reached over DDS)")
      ->capture_default_str();
  cmd->add_option("--config", options->config_file,
                  "Campaign settings (YAML); on a road simulator the multi-channel keys, "
                  "default config/campaigns/multi_axis_default.yaml (with correction.model: "
                  "nonlinear every drive is solved on the vehicle model that "
                  "correction.vehicle_model.file names, a road-simulator rig YAML relative to the "
                  "working directory, fitted to the identification run, and with "
                  "correction.vehicle_model.refit: replays fitted again after every replay on "
                  "the run and the replays so far; kept in DIR as vehicle_model.yaml; not with "
                  "--attach)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--reference", options->reference_file,
                  "Reference: CSV (header, t in s, one value column in m) or RPC III (.rsp .drv "
                  ".tim .rpc; the channel in the length unit it names). On a road simulator "
                  "(required): one named column per controlled channel, any order (CSV in SI "
                  "units; RPC III channels by DESC in the units they name)")
      ->capture_default_str();
  cmd->add_option("--reference-format", options->reference_format,
                  "format of --reference: auto (by extension), csv, rpc3")
      ->capture_default_str();
  cmd->add_option("--reference-channel", options->reference_channel,
                  "RPC III reference: the channel to reproduce, by name (DESC) or 1-based number "
                  "(needed when the file has several)");
  cmd->add_option("--units", options->reference_units,
                  "Length unit of the reference's values when its file names none or another "
                  "(m, mm, cm, um, in, ft)");
  cmd->add_option("--rig", options->rig_file,
                  "Rig config (config/rigs/*.yaml); a road simulator (two_post_halfcar.yaml, "
                  "four_poster.yaml) runs the multi-channel campaign")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--method", options->method,
                  "parametric or frf; on a road simulator ss, ssest or frf (overrides the "
                  "config)");
  cmd->add_option("--tolerance", options->tolerance_percent,
                  "Converged when e_rel <= this, percent (overrides the config)");
  cmd->add_option("--max-iterations", options->max_iterations,
                  "Correction iterations after the first replay (overrides the config)");
  cmd->add_option("--out", options->out_dir,
                  "Campaign directory (default: campaigns/YYYYmmdd-HHMMSS)");
  cmd->add_option("--rig-id", options->rig_id, "Rig id on the DDS domain (default: the config's)");
  cmd->add_flag("--attach", options->attach,
                "Use nodes that already run (other hosts, a controller bridge) instead of "
                "starting them (needs --mode processes); on a road simulator the running "
                "corrector runs the multi-channel campaign on the running rig node, which must "
                "announce the rig of --rig, and writes DIR on its host; with --resume DIR the "
                "corrector continues its directory's session state");
  cmd->add_option("--resume", options->resume_dir,
                  "Continue the interrupted campaign in DIR from its last recorded iteration, "
                  "with the settings and rig DIR records (campaign.yaml, rig.yaml); a --config, "
                  "--rig, --rig-id or override that differs is refused; give the same "
                  "--reference (a road simulator's campaign takes its reference from DIR: "
                  "--reference, if given, must be the same)");
  cmd->add_option("--model", options->model_file,
                  "Invert the model of an earlier campaign (its DIR/model.json) instead of "
                  "identifying one: no identification replay (the rig and specimen must not have "
                  "changed); refused when missing, malformed, an frf campaign's or fitted at "
                  "another sample rate; on a road simulator a multi-channel campaign's "
                  "model.json, refused unless its rate, drive and controlled channels, units "
                  "and method are this campaign's");
  AddDdsOptions(*cmd, options->dds, "campaign");
  cmd->callback([options, cmd, &context] {
    options->config_given = cmd->count("--config") > 0;
    options->mode_given = cmd->count("--mode") > 0;
    options->reference_given = cmd->count("--reference") > 0;
    options->rig_given = cmd->count("--rig") > 0;
    context.exit_code = RunCampaign(*options);
  });
}

}  // namespace rigloop::services::cli
