// `rigloop campaign`: one drive-correction campaign, as the DDS process graph (default) or in
// one process. Both modes run the same CampaignRunner and write the same campaign directory:
// a copy of the settings, identification.csv, model.json, iterations/NNN_{drive,response}.csv,
// session_state.txt, drive_final.csv and summary.json (rigloop.campaign/1).
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/graph_campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/dds_options.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/logging.hpp"

namespace rigloop::services::cli {
namespace fs = std::filesystem;
namespace {

constexpr int kExitDiverged = 3;

struct CampaignCliOptions {
  std::string mode = "processes";
  std::string config_file;
  std::string reference_file;
  std::string rig_file;
  std::string method;
  double tolerance_percent = -1.0;
  int max_iterations = -1;
  std::string out_dir;
  std::string rig_id;
  bool attach = false;
  std::string resume_dir;
  DdsCliOptions dds;
};

std::string Slurp(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(std::string("cannot read ") + what + " " + path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The settings file with the command line's overrides applied, as YAML text: what the corrector
// receives and what the campaign directory keeps.
std::string EffectiveSettingsYaml(const CampaignCliOptions& options) {
  YAML::Node root;
  try {
    root = YAML::Load(Slurp(options.config_file, "campaign config"));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(options.config_file + ": malformed YAML: " + e.what());
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!options.method.empty()) root["method"] = options.method;
  if (options.tolerance_percent >= 0) {
    root["correction"]["tolerance_percent"] = options.tolerance_percent;
  }
  if (options.max_iterations >= 0) root["correction"]["max_iterations"] = options.max_iterations;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

std::string DefaultOutDir() {
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&now));
  return std::string("campaigns/") + stamp;
}

int Report(const std::string& status, double error_percent, int replays, const std::string& dir,
           const std::string& message) {
  std::cout << "campaign " << status << ": final e_rel " << error_percent << " % after "
            << replays << " replays\n"
            << "drive file: " << dir << "/drive_final.csv\n"
            << "summary:    " << dir << "/summary.json\n";
  if (!message.empty()) std::cerr << "campaign: " << message << "\n";
  if (status == "failed") return 1;
  if (status == "diverged") return kExitDiverged;
  return 0;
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
  const std::string settings_yaml = EffectiveSettingsYaml(options);
  CampaignSettings settings = ParseCampaignSettings(settings_yaml, options.config_file);
  rig_sim::Msp25Config rig_config = LoadRigConfig(options.rig_file);
  if (!options.rig_id.empty()) rig_config.rig_id = options.rig_id;
  // With --attach the rig is elsewhere: its rate comes from its RigInfo, checked by the
  // corrector; locally only the file's own uniformity is checked.
  const double rate = options.attach ? 0.0 : rig_config.rates.output_hz;
  const SignalCsv reference = ReadReferenceCsv(options.reference_file, rate);
  if (!options.resume_dir.empty()) {
    if (!options.out_dir.empty() && options.out_dir != options.resume_dir) {
      throw std::invalid_argument("--resume DIR continues in DIR; leave out --out");
    }
    if (!fs::is_directory(options.resume_dir)) {
      throw std::invalid_argument("--resume: no campaign directory " + options.resume_dir);
    }
    options.out_dir = options.resume_dir;
  }
  if (options.out_dir.empty()) options.out_dir = DefaultOutDir();
  const std::string dir = fs::absolute(options.out_dir).lexically_normal().string();
  if (options.resume_dir.empty() && fs::exists(dir + "/session_state.txt")) {
    throw std::invalid_argument(dir + " holds an earlier campaign: continue it with --resume " +
                                options.out_dir + ", or choose another --out");
  }
  fs::create_directories(dir);
  io::WriteFileAtomically(dir + "/campaign.yaml", settings_yaml);
  // Unique on the domain, readable in logs: the directory's name plus when and by whom.
  settings.campaign_id = fs::path(dir).filename().string() + "-" +
                         std::to_string(std::time(nullptr)) + "-" + std::to_string(::getpid());
  log->info("campaign {} on rig {} ({} mode): {} s of reference, results in {}",
            settings.campaign_id, rig_config.rig_id, options.mode,
            static_cast<double>(reference.values.size()) / reference.sample_rate_hz, dir);

  if (options.mode == "in-process") {
    rig_sim::Msp25Rig rig(rig_config);
    PlantRigPort rig_port(rig, "msp25-sim");
    LocalIdentifier identifier;
    CampaignRunner runner(rig_port, identifier, settings);
    CampaignDirectory directory(dir, reference.sample_rate_hz, &std::cerr);
    std::optional<ResumePoint> resume;
    if (!options.resume_dir.empty()) resume = LoadResumePoint(dir);
    if (!options.resume_dir.empty() && !resume) {
      log->warn("nothing to resume in {}: starting from the identification run", dir);
    }
    const CampaignResult result = resume ? runner.Resume(reference.values, *resume, &directory)
                                         : runner.Run(reference.values, &directory);
    directory.WriteResult(result);
    return Report(result.status, result.final_rel_rms_error_percent, result.replays, dir,
                  result.message);
  }

  GraphCampaignOptions graph;
  graph.campaign_id = settings.campaign_id;
  graph.rig_id = rig_config.rig_id;
  graph.rig_file = fs::absolute(options.rig_file).string();
  graph.settings_yaml = settings_yaml;
  graph.reference_m = reference.values;
  graph.sample_rate_hz = reference.sample_rate_hz;
  graph.out_dir = dir;
  graph.attach = options.attach;
  graph.resume = !options.resume_dir.empty();
  graph.dds_profile = options.dds.profile_file;
  graph.dds_domain = options.dds.domain_id;
  const CampaignStatusRecord status = RunGraphCampaign(graph, std::cerr, log);
  return Report(ToString(status.state), status.rel_rms_error_percent,
                static_cast<int>(status.replays), dir, status.message);
}

}  // namespace

void RegisterCampaignCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<CampaignCliOptions>();
  const std::string config = dds::ConfigDir();
  options->config_file = config + "/campaigns/default.yaml";
  options->reference_file = config + "/references/road_profile_60s.csv";
  options->rig_file = config + "/rigs/msp25_bypass_closed.yaml";
  CLI::App* cmd = root.add_subcommand(
      "campaign",
      "Find the drive that makes the rig follow a reference: excite, identify, iterate.\n"
      "Exit code 0 when the campaign finished (converged, stalled or at the iteration limit; "
      "the status says which), 3 when it diverged (the best drive is kept), 1 when it failed, "
      "2 for bad input.");
  cmd->add_option("--mode", options->mode,
                  "processes: rig-sim, identifier and corrector as DDS processes; "
                  "in-process: everything in this process")
      ->capture_default_str();
  cmd->add_option("--config", options->config_file, "Campaign settings (YAML)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--reference", options->reference_file,
                  "Reference CSV: header, t in s, one value column in m")
      ->capture_default_str();
  cmd->add_option("--rig", options->rig_file, "Rig config (config/rigs/*.yaml)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--method", options->method, "parametric or frf (overrides the config)");
  cmd->add_option("--tolerance", options->tolerance_percent,
                  "Converged when e_rel <= this, percent (overrides the config)");
  cmd->add_option("--max-iterations", options->max_iterations,
                  "Correction iterations after the first replay (overrides the config)");
  cmd->add_option("--out", options->out_dir,
                  "Campaign directory (default: campaigns/YYYYmmdd-HHMMSS)");
  cmd->add_option("--rig-id", options->rig_id, "Rig id on the DDS domain (default: the config's)");
  cmd->add_flag("--attach", options->attach,
                "Use nodes that already run (other hosts, a controller bridge) instead of "
                "starting them");
  cmd->add_option("--resume", options->resume_dir,
                  "Continue the interrupted campaign in DIR from its last recorded iteration "
                  "(give the same --config, --reference and --rig as the first run)");
  AddDdsOptions(*cmd, options->dds);
  cmd->callback([options, &context] { context.exit_code = RunCampaign(*options); });
}

}  // namespace rigloop::services::cli
