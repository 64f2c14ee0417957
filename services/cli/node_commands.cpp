// `rigloop node rig-sim|identifier|corrector|bridge`: one node of the process graph per process;
// `rigloop node standin-controller`: the simulator behind a bridge's file exchange (no DDS).
// Each main stays thin: parse, load config, construct the node, Run(); SIGINT/SIGTERM stop it.
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/logger.h>

#include "rig_sim/msp25_rig.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/bridge/standin_controller.hpp"
#include "services/campaign/dds_multi_channel_plant.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/dds_options.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/dds/participant.hpp"
#include "services/logging.hpp"
#include "services/nodes/bridge_node.hpp"
#include "services/nodes/corrector_node.hpp"
#include "services/nodes/identifier_node.hpp"
#include "services/nodes/rig_sim_node.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace {

// A secured node says so in its log, with its identity and when its certificate expires.
// The start line every node logs: where it is on DDS (and, secured, who it is).
void LogStart(const dds::Participant& participant, const std::string& node) {
  Logger(node)->info("DDS: {} ({})", participant.profile_file(), participant.Where());
  if (!participant.identity().empty()) Logger(node)->info("{}", participant.security_summary());
}

struct RigSimOptions {
  DdsCliOptions dds;
  std::string rig_file;
  std::string rig_id;
  long long seed = -1;
};

struct BridgeCliOptions {
  DdsCliOptions dds;
  std::string rig_file;
  std::string rig_id;
  std::string exchange_dir;
  std::string format = "rpc3";
  double response_timeout_s = 0.0;
  std::string response_channel = "displacement";
};

struct StandinCliOptions {
  std::string rig_file;
  std::string exchange_dir;
  long long seed = -1;
  double delay_s = 0.0;
};

struct IdentifierOptions {
  DdsCliOptions dds;
};

struct CorrectorOptions {
  DdsCliOptions dds;
  std::string rig_id;
  std::string campaign_id;
  double rig_timeout_s = 30.0;
};

// A road simulator's rig YAML (model: two_post_halfcar or four_poster): the multi-channel rig
// node, every drive channel with its own limits.
int RunRoadRigSim(const RigSimOptions& options) {
  rig_sim::RoadSimulatorConfig config = LoadRoadRigConfig(options.rig_file);
  if (!options.rig_id.empty()) config.rig_id = options.rig_id;
  if (options.seed >= 0) config.actuator.seed = static_cast<std::uint64_t>(options.seed);
  rig_sim::RoadSimulatorRig rig(config);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop rig-sim " + config.rig_id));
  LogStart(participant, "rig-sim");
  // The config it runs (--rig-id and --seed applied), for a corrector to compare its rig file.
  RigSimNodeOptions node_options;
  node_options.config_digest = RoadRigConfigDigest(config);
  node_options.config_values = RoadRigConfigDigestText(config);
  RigSimNode node(participant, rig, kRoadSimKind, Logger("rig-sim"), node_options);
  node.Run();
  return 0;
}

int RunRigSim(const RigSimOptions& options) {
  if (IsRoadRigConfig(options.rig_file)) return RunRoadRigSim(options);
  rig_sim::Msp25Config config = LoadRigConfig(options.rig_file);
  if (!options.rig_id.empty()) config.rig_id = options.rig_id;
  if (options.seed >= 0) config.seed = static_cast<std::uint64_t>(options.seed);
  rig_sim::Msp25Rig rig(config);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop rig-sim " + config.rig_id));
  LogStart(participant, "rig-sim");
  RigSimNode node(participant, rig, "msp25-sim", Logger("rig-sim"));
  node.Run();
  return 0;
}

int RunBridge(const BridgeCliOptions& options) {
  // Only the rig's identity, rate and limits are used: what RigInfo announces and every drive
  // is checked against. The YAML is validated as the simulator's (limits within the actuator).
  rig_sim::Msp25Config config = LoadRigConfig(options.rig_file);
  if (!options.rig_id.empty()) config.rig_id = options.rig_id;
  RigInfoRecord rig;
  rig.rig_id = config.rig_id;
  rig.sample_rate_hz = config.rates.output_hz;
  rig.limits = config.limits;
  bridge::FileExchangeRigOptions exchange;
  exchange.exchange_dir = options.exchange_dir;
  exchange.format = bridge::ExchangeFormatFromString(options.format);
  exchange.response_timeout_s = options.response_timeout_s;
  exchange.displacement_channel = options.response_channel;
  std::string error;
  if (!exchange.Validate(&error)) throw std::invalid_argument(error);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop bridge " + rig.rig_id));
  LogStart(participant, "bridge");
  BridgeNode node(participant, rig, exchange, Logger("bridge"));
  node.Run();
  return 0;
}

int RunStandin(const StandinCliOptions& options) {
  rig_sim::Msp25Config config = LoadRigConfig(options.rig_file);
  if (options.seed >= 0) config.seed = static_cast<std::uint64_t>(options.seed);
  rig_sim::Msp25Rig rig(config);
  bridge::StandinControllerOptions controller_options;
  controller_options.exchange_dir = options.exchange_dir;
  if (!(options.delay_s >= 0) || options.delay_s > 3600) {
    throw std::invalid_argument("--delay must be between 0 and 3600 s");
  }
  controller_options.delay = std::chrono::milliseconds(static_cast<long>(options.delay_s * 1000));
  bridge::StandinController controller(rig, controller_options, Logger("standin-controller"));
  controller.Run();
  return 0;
}

int RunIdentifier(const IdentifierOptions& options) {
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop identifier"));
  LogStart(participant, "identifier");
  IdentifierNode node(participant, Logger("identifier"));
  node.Run();
  return 0;
}

int RunCorrector(const CorrectorOptions& options) {
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop corrector"));
  LogStart(participant, "corrector");
  CorrectorNodeOptions node_options;
  node_options.rig_id = options.rig_id;
  node_options.campaign_id = options.campaign_id;
  node_options.rig.discovery_timeout =
      std::chrono::milliseconds(static_cast<long>(options.rig_timeout_s * 1000));
  CorrectorNode node(participant, node_options, Logger("corrector"));
  node.Run();
  return 0;
}

}  // namespace

void RegisterNodeCommands(CLI::App& root, CommandContext& context) {
  CLI::App* group = root.add_subcommand("node", "Run one node of the DDS process graph");
  group->require_subcommand(1);

  auto rig = std::make_shared<RigSimOptions>();
  CLI::App* rig_cmd = group->add_subcommand(
      "rig-sim", "The simulated rig: answers drive files with measured responses");
  rig_cmd->add_option("--rig", rig->rig_file,
                      "Rig config (config/rigs/*.yaml; a road simulator's serves every drive "
                      "and response channel)")
      ->required()
      ->check(CLI::ExistingFile);
  rig_cmd->add_option("--rig-id", rig->rig_id, "Rig id on the DDS domain (default: the config's)");
  rig_cmd->add_option("--seed", rig->seed, "Noise seed (default: the config's)")
      ->check(SeedValidator(std::numeric_limits<long long>::max()));
  AddDdsOptions(*rig_cmd, rig->dds, "rig-sim");
  rig_cmd->callback([rig, &context] { context.exit_code = RunRigSim(*rig); });

  auto bridge = std::make_shared<BridgeCliOptions>();
  CLI::App* bridge_cmd = group->add_subcommand(
      "bridge",
      "The rig node for a real controller: files each drive in DIR/outbox, answers with the "
      "response file from DIR/inbox (docs/bridge.md)");
  bridge_cmd->add_option("--rig", bridge->rig_file, "Rig config: id, rate and limits (YAML)")
      ->required()
      ->check(CLI::ExistingFile);
  bridge_cmd->add_option("--exchange", bridge->exchange_dir,
                         "Exchange directory shared with the controller")
      ->required();
  bridge_cmd->add_option("--rig-id", bridge->rig_id, "Rig id on the DDS domain (default: the config's)");
  bridge_cmd->add_option("--format", bridge->format, "Drive and response files: rpc3 or csv")
      ->check(CLI::IsMember({"rpc3", "csv"}))
      ->capture_default_str();
  bridge_cmd->add_option("--response-timeout", bridge->response_timeout_s,
                         "Seconds to wait for a response file (0: 20 + 2 x the drive's duration)")
      ->capture_default_str();
  bridge_cmd->add_option("--response-channel", bridge->response_channel,
                         "Displacement channel of the response files (name or number)")
      ->capture_default_str();
  AddDdsOptions(*bridge_cmd, bridge->dds, "bridge");
  bridge_cmd->callback([bridge, &context] { context.exit_code = RunBridge(*bridge); });

  auto standin = std::make_shared<StandinCliOptions>();
  CLI::App* standin_cmd = group->add_subcommand(
      "standin-controller",
      "A stand-in rig controller: plays each drive of DIR/outbox on the simulator and writes "
      "the response to DIR/inbox");
  standin_cmd->add_option("--rig", standin->rig_file, "Rig config (config/rigs/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  standin_cmd->add_option("--exchange", standin->exchange_dir, "Exchange directory")->required();
  standin_cmd->add_option("--seed", standin->seed, "Noise seed (default: the config's)")
      ->check(SeedValidator(std::numeric_limits<long long>::max()));
  standin_cmd->add_option("--delay", standin->delay_s,
                          "Seconds to wait before playing each drive")
      ->capture_default_str();
  standin_cmd->callback([standin, &context] { context.exit_code = RunStandin(*standin); });

  auto identifier = std::make_shared<IdentifierOptions>();
  CLI::App* id_cmd = group->add_subcommand(
      "identifier", "Fits the requested model structures and publishes the ranked models");
  AddDdsOptions(*id_cmd, identifier->dds, "identifier");
  id_cmd->callback([identifier, &context] { context.exit_code = RunIdentifier(*identifier); });

  auto corrector = std::make_shared<CorrectorOptions>();
  CLI::App* corr_cmd = group->add_subcommand(
      "corrector", "Runs campaigns: excitation, identification, drive iterations");
  corr_cmd->add_option("--rig-id", corrector->rig_id, "Serve only this rig's campaigns");
  corr_cmd->add_option("--campaign-id", corrector->campaign_id,
                       "Serve only this campaign (as started by `rigloop campaign`)");
  corr_cmd->add_option("--rig-timeout", corrector->rig_timeout_s,
                       "Seconds to wait for the rig node of a campaign")
      ->capture_default_str();
  AddDdsOptions(*corr_cmd, corrector->dds, "corrector");
  corr_cmd->callback([corrector, &context] { context.exit_code = RunCorrector(*corrector); });
}

}  // namespace rigloop::services::cli
