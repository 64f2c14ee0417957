// `rigloop node rig-sim|identifier|corrector`: one node of the process graph per process.
// Each main stays thin: parse, load config, construct the node, Run(); SIGINT/SIGTERM stop it.
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/dds_options.hpp"
#include "services/config/rig_config.hpp"
#include "services/dds/participant.hpp"
#include "services/logging.hpp"
#include "services/nodes/corrector_node.hpp"
#include "services/nodes/identifier_node.hpp"
#include "services/nodes/rig_sim_node.hpp"

namespace rigloop::services::cli {
namespace {

struct RigSimOptions {
  DdsCliOptions dds;
  std::string rig_file;
  std::string rig_id;
  long long seed = -1;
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

int RunRigSim(const RigSimOptions& options) {
  rig_sim::Msp25Config config = LoadRigConfig(options.rig_file);
  if (!options.rig_id.empty()) config.rig_id = options.rig_id;
  if (options.seed >= 0) config.seed = static_cast<std::uint64_t>(options.seed);
  rig_sim::Msp25Rig rig(config);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop rig-sim " + config.rig_id));
  RigSimNode node(participant, rig, "msp25-sim", Logger("rig-sim"));
  node.Run();
  return 0;
}

int RunIdentifier(const IdentifierOptions& options) {
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop identifier"));
  IdentifierNode node(participant, std::make_unique<LocalIdentifier>(), Logger("identifier"));
  node.Run();
  return 0;
}

int RunCorrector(const CorrectorOptions& options) {
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop corrector"));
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
  rig_cmd->add_option("--rig", rig->rig_file, "Rig config (config/rigs/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  rig_cmd->add_option("--rig-id", rig->rig_id, "Rig id on the DDS domain (default: the config's)");
  rig_cmd->add_option("--seed", rig->seed, "Noise seed (default: the config's)");
  AddDdsOptions(*rig_cmd, rig->dds);
  rig_cmd->callback([rig, &context] { context.exit_code = RunRigSim(*rig); });

  auto identifier = std::make_shared<IdentifierOptions>();
  CLI::App* id_cmd = group->add_subcommand(
      "identifier", "Fits the requested model structures and publishes the ranked models");
  AddDdsOptions(*id_cmd, identifier->dds);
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
  AddDdsOptions(*corr_cmd, corrector->dds);
  corr_cmd->callback([corrector, &context] { context.exit_code = RunCorrector(*corrector); });
}

}  // namespace rigloop::services::cli
