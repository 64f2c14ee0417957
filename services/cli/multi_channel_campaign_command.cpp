// `rigloop campaign` on a road simulator (two_post_halfcar.yaml, four_poster.yaml): the
// multi-channel campaign (services/campaign/multi_channel_campaign) in process, with its settings
// from YAML (services/config/multi_channel_campaign_config), its reference from a CSV or RPC III
// file with one named channel per controlled channel, and the campaign directory of
// services/campaign/multi_channel_directory. Every input is checked before a directory is
// written or anything is played: one line, exit 2. Not yet: the DDS process graph, --resume,
// --model, report.html (docs/correction.md, "Several channels from the command line").
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "core/drive_check.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/multi_channel_session.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/drive_subset_plant.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/multi_channel_reference.hpp"
#include "services/cli/campaign_options.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/logging.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace fs = std::filesystem;
namespace {

// The identification run is bounded as the single-channel campaign's (README, "Campaigns").
constexpr double kMaxIdentificationS = 600.0;

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read rig config " + path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The options a multi-channel campaign does not take (yet), refused by name.
void RequireSupportedOptions(const CampaignCliOptions& o) {
  const auto refuse = [](const std::string& what) {
    throw std::invalid_argument(what +
                                " (a road simulator's campaign, docs/correction.md "
                                "\"Several channels from the command line\")");
  };
  if (o.attach || (o.mode_given && o.mode != "in-process")) {
    refuse(
        "--mode processes and --attach: multi-channel drives do not travel through the DDS "
        "process graph yet; use --mode in-process");
  }
  if (!o.model_file.empty())
    refuse("--model: a multi-channel campaign always identifies its model");
  if (!o.reference_channel.empty() || !o.reference_units.empty()) {
    refuse(
        "--reference-channel and --units: a multi-channel reference names every channel "
        "and its unit itself");
  }
  if (!o.reference_given) {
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

double Rms(const Eigen::Ref<const Eigen::VectorXd>& v) {
  return v.size() == 0 ? 0.0 : std::sqrt(v.squaredNorm() / static_cast<double>(v.size()));
}

}  // namespace

int RunMultiChannelCampaignCommand(const CampaignCliOptions& options,
                                   const std::string& settings_source,
                                   const std::string& settings_yaml) {
  auto log = Logger("campaign");
  RequireSupportedOptions(options);
  // The rig, and the rig.yaml the directory keeps: the file's own keys, with --rig-id applied.
  rig_sim::RoadSimulatorConfig rig_config = LoadRoadRigConfig(options.rig_file);
  YAML::Node rig_yaml = YAML::Load(ReadText(options.rig_file));
  if (!options.rig_id.empty()) {
    rig_config.rig_id = options.rig_id;
    rig_yaml["rig_id"] = options.rig_id;
  }
  rig_sim::RoadSimulatorRig rig(rig_config);
  const double fs_hz = rig.sample_rate_hz();

  MultiChannelCampaignConfig config =
      ParseMultiChannelCampaignConfig(settings_yaml, settings_source);
  try {
    ResolveMultiChannelChannels(rig, &config);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(settings_source + ": " + e.what());
  }
  MultiChannelCampaignSettings& settings = config.settings;
  DriveSubsetPlant plant(rig, config.drives);

  // The settings that need the rig's rate, and the identification drive itself (a refuse policy
  // refuses it here, not after the directory is made).
  correction::ExcitationOptions excitation = settings.excitation;
  excitation.sample_rate_hz = fs_hz;
  std::string why;
  if (!excitation.Validate(&why)) {
    throw std::invalid_argument(settings_source + ": identification: " + why);
  }
  if (excitation.duration_s > kMaxIdentificationS) {
    std::ostringstream msg;
    msg << settings_source << ": identification.duration_s is " << excitation.duration_s
        << " s; at most " << kMaxIdentificationS << " s";
    throw std::invalid_argument(msg.str());
  }
  if (!settings.inverse.Validate(fs_hz, &why)) {
    throw std::invalid_argument(settings_source + ": inverse: " + why);
  }
  std::vector<correction::DriveChannelLimits> limits;
  for (const auto& d : plant.drive_channels()) limits.push_back({d.name, d.limits});
  try {
    (void)correction::GenerateMultiChannelExcitation(excitation, limits,
                                                     settings.correction.safety);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(settings_source + ": " + e.what());
  }

  // The reference: every controlled channel by name, at the rig's rate, usable.
  const MultiChannelReference reference = ReadMultiChannelReference(
      options.reference_file, io::TimeHistoryFormatFromString(options.reference_format),
      settings.controlled, rig.response_channels());
  if (!core::SameSampleRate(reference.sample_rate_hz, fs_hz)) {
    std::ostringstream msg;
    msg << options.reference_file << ": the reference is at " << reference.sample_rate_hz
        << " Hz, the rig " << rig_config.rig_id << " runs at " << fs_hz << " Hz";
    throw std::invalid_argument(msg.str());
  }
  try {
    correction::RequireUsableMultiChannelReference(reference.values, fs_hz, limits,
                                                   settings.controlled, settings.correction);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(options.reference_file + ": " + e.what());
  }

  const std::string dir = fs::absolute(options.out_dir.empty() ? DefaultOutDir() : options.out_dir)
                              .lexically_normal()
                              .string();
  if (fs::exists(dir + "/identification.csv") || fs::exists(dir + "/session_state.txt") ||
      fs::exists(dir + "/summary.json")) {
    throw std::invalid_argument(dir + " holds an earlier campaign: choose another --out");
  }
  fs::create_directories(dir);
  io::WriteFileAtomically(dir + "/campaign.yaml", settings_yaml);
  {
    YAML::Emitter out;
    out << rig_yaml;
    io::WriteFileAtomically(dir + "/rig.yaml", std::string(out.c_str()) + "\n");
  }
  MultiChannelSummaryContext context;
  context.rig_id = rig_config.rig_id;
  context.sample_rate_hz = fs_hz;
  for (const auto& d : plant.drive_channels()) context.drives.push_back(d.name);
  for (std::size_t i = 0; i < settings.controlled.size(); ++i) {
    for (const auto& r : rig.response_channels()) {
      if (r.name != settings.controlled[i]) continue;
      const double rms = Rms(reference.values.col(static_cast<Eigen::Index>(i)));
      context.noise_floor_percent.push_back(rms > 0 ? 100.0 * r.noise_rms / rms : 0.0);
    }
  }
  context.method = settings.method;
  context.coupling = settings.coupling;
  context.tolerance_percent = settings.correction.tolerance_percent;
  MultiChannelCampaignDirectory directory(dir, context, settings.controlled, &std::cerr);
  directory.WriteReference(reference.values);

  std::string drives_text, controlled_text;
  for (const std::string& d : context.drives) drives_text += (drives_text.empty() ? "" : ", ") + d;
  for (const std::string& c : settings.controlled) {
    controlled_text += (controlled_text.empty() ? "" : ", ") + c;
  }
  log->info(
      "multi-channel campaign on rig {} (in process): drives {}; controlled {}; {} s of "
      "reference; method {}, coupling {}; results in {}",
      rig_config.rig_id, drives_text, controlled_text,
      static_cast<double>(reference.values.rows()) / fs_hz, ToString(settings.method),
      correction::ToString(settings.coupling), dir);
  std::cerr << "campaign: identification run: " << excitation.duration_s << " s at " << fs_hz
            << " Hz on " << context.drives.size() << " drive channels\n";

  if (StopRequested()) return kExitStoppedBySignal;
  const MultiChannelCampaignResult result =
      RunMultiChannelCampaign(plant, reference.values, fs_hz, settings, &directory);
  const CampaignOutcome outcome = directory.WriteResult(result);

  std::cout << "campaign " << ToString(outcome) << ": final worst e_rel "
            << result.final_worst_percent << " % after " << result.replays << " replays\n";
  for (std::size_t i = 0; i < result.controlled.size() && i < result.final_percent.size(); ++i) {
    std::cout << "  " << result.controlled[i] << ": " << result.final_percent[i] << " %";
    if (i < context.noise_floor_percent.size()) {
      std::cout << " (noise floor " << context.noise_floor_percent[i] << " %)";
    }
    std::cout << "\n";
  }
  std::cout << "drive file: " << dir << "/drive_final.csv (RPC III: drive_final.drv)\n"
            << "summary:    " << dir << "/summary.json\n";
  if (!result.message.empty()) std::cerr << "campaign: " << result.message << "\n";
  if (StopRequested()) return ExitCode(CampaignOutcome::kStopped);
  return ExitCode(outcome);
}

}  // namespace rigloop::services::cli
