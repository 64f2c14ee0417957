// Campaigns through `rigloop node bridge` and `rigloop node standin-controller` as processes,
// attached with `rigloop campaign --attach` (a 5 s reference, a 6 s identification run):
// - the same campaign through `rigloop node rig-sim` (same rig, same seeds) ends within 0.01
//   percentage points of it: the file exchange changes nothing but the files' quantisation;
// - the bridge SIGKILLed while it waits for a response and started again: the campaign ends
//   exactly as the same campaign over the bridge's rig in one process, and no drive file is
//   written or played twice;
// - a response file at the wrong rate is refused: the campaign fails naming the file, and uses
//   nothing of it.
// - bad options of `node bridge` and `node standin-controller` are one line and exit 2.
// Domain ids 86-89 belong to this file.
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/bridge/file_exchange_rig.hpp"
#include "services/bridge/standin_controller.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/logging.hpp"
#include "services/nodes/bridge_node.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ChildProcess;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::SourcePath;
using std::chrono::milliseconds;
using std::chrono::seconds;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// "final_rel_rms_error_percent": X of a summary.json; -1 if absent.
double FinalError(const std::string& summary) {
  const std::string key = "\"final_rel_rms_error_percent\": ";
  const auto at = summary.find(key);
  return at == std::string::npos ? -1.0 : std::stod(summary.substr(at + key.size()));
}

// Every match of group 1 of `pattern` in `text`, with its count.
std::map<std::string, int> Count(const std::string& text, const std::string& pattern) {
  std::map<std::string, int> counts;
  const std::regex re(pattern);
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator();
       ++it) {
    ++counts[(*it)[1].str()];
  }
  return counts;
}

template <typename Predicate>
bool Eventually(Predicate predicate, seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(milliseconds(20));
  }
  return true;
}

class BridgeGraph : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = rigloop::testing::TempDir("bridge_graph");
    rig_file_ = SourcePath("config/rigs/msp25_bypass_closed.yaml");
    reference_ = root_ + "/reference.csv";
    const auto made = rigloop::testing::RunProcess(
        {RigloopExecutable(), "reference", "--duration", "5", "--seed", "3", "--out", reference_});
    ASSERT_EQ(made.exit_code, 0) << made.err;
    // The default settings with a short identification run and few iterations.
    settings_yaml_ = Slurp(SourcePath("config/campaigns/default.yaml"));
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"duration_s: 30", "duration_s: 6"},
                                   {"max_iterations: 10", "max_iterations: 4"}}) {
      const auto at = settings_yaml_.find(from);
      ASSERT_NE(at, std::string::npos) << from;
      settings_yaml_.replace(at, from.size(), to);
    }
    settings_ = root_ + "/settings.yaml";
    std::ofstream(settings_) << settings_yaml_;
  }

  std::unique_ptr<ChildProcess> Node(int domain, std::vector<std::string> args,
                                     const std::string& name) {
    std::vector<std::string> argv = {RigloopExecutable(), "node"};
    argv.insert(argv.end(), args.begin(), args.end());
    if (args.front() != "standin-controller") {
      argv.insert(argv.end(), {"--dds-profile", SourcePath("config/dds/loopback.xml"),
                               "--dds-domain", std::to_string(domain)});
    }
    return std::make_unique<ChildProcess>(argv, name);
  }

  static void WaitReady(ChildProcess& child) {
    ASSERT_TRUE(Eventually([&] { return child.Stderr().find("ready") != std::string::npos; },
                           seconds(60)))
        << child.Stderr();
  }

  // The graph of a bridge campaign: bridge, stand-in controller, identifier and corrector.
  void StartBridgeGraph(int domain, const std::string& rig_id, const std::string& exchange,
                        const std::string& tag, std::vector<std::string> standin_extra = {},
                        bool standin = true) {
    bridge_ = Node(domain, {"bridge", "--rig", rig_file_, "--rig-id", rig_id, "--exchange", exchange},
                   tag + "_bridge");
    if (standin) {
      std::vector<std::string> args = {"standin-controller", "--rig", rig_file_, "--exchange",
                                       exchange};
      args.insert(args.end(), standin_extra.begin(), standin_extra.end());
      standin_ = Node(domain, args, tag + "_standin");
    }
    identifier_ = Node(domain, {"identifier"}, tag + "_identifier");
    corrector_ = Node(domain, {"corrector", "--rig-id", rig_id}, tag + "_corrector");
    for (ChildProcess* child : {bridge_.get(), standin_.get(), identifier_.get(), corrector_.get()}) {
      if (child != nullptr) WaitReady(*child);
    }
  }

  std::vector<std::string> Campaign(int domain, const std::string& rig_id, const std::string& out,
                                    bool attach) const {
    std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--config", settings_,
                                     "--reference", reference_, "--rig", rig_file_, "--rig-id",
                                     rig_id, "--out", out, "--dds-profile",
                                     SourcePath("config/dds/loopback.xml"), "--dds-domain",
                                     std::to_string(domain)};
    if (attach) argv.push_back("--attach");
    return argv;
  }

  void StopNodes() {
    for (ChildProcess* child : {bridge_.get(), standin_.get(), identifier_.get(), corrector_.get()}) {
      if (child == nullptr) continue;
      child->Signal(SIGTERM);
      EXPECT_EQ(child->Wait(milliseconds(20000)), 0) << child->Stderr();
    }
  }

  std::string root_, rig_file_, reference_, settings_, settings_yaml_;
  std::unique_ptr<ChildProcess> bridge_, standin_, identifier_, corrector_;
};

TEST_F(BridgeGraph, ConvergesAsTheSameCampaignThroughRigSim) {
  constexpr int kDomain = 86;
  // Through rig-sim: a processes-mode campaign with its own nodes.
  const auto simulated =
      rigloop::testing::RunProcess(Campaign(kDomain, "rig-brsim", root_ + "/sim", false), seconds(300));
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  const std::string sim_summary = Slurp(root_ + "/sim/summary.json");

  // Through the bridge and the stand-in controller, attached.
  const std::string exchange = root_ + "/exchange";
  StartBridgeGraph(kDomain, "rig-br", exchange, "converge");
  const auto bridged =
      rigloop::testing::RunProcess(Campaign(kDomain, "rig-br", root_ + "/bridge", true), seconds(300));
  ASSERT_EQ(bridged.exit_code, 0) << bridged.err << bridge_->Stderr();
  const std::string bridge_summary = Slurp(root_ + "/bridge/summary.json");
  StopNodes();

  const double sim_error = FinalError(sim_summary);
  const double bridge_error = FinalError(bridge_summary);
  std::printf("final e_rel: rig-sim %.6f %%, bridge %.6f %% (difference %.2g pp)\n", sim_error,
              bridge_error, bridge_error - sim_error);
  ASSERT_GT(sim_error, 0.0) << sim_summary;
  EXPECT_NEAR(bridge_error, sim_error, 0.01);
  const auto status = [](const std::string& summary) {
    return summary.substr(summary.find("\"status\""), summary.find('\n', summary.find("\"status\"")) -
                                                          summary.find("\"status\""));
  };
  EXPECT_EQ(status(bridge_summary), status(sim_summary));
  const auto replays = [](const std::string& summary) {
    return std::stoi(summary.substr(summary.find("\"replays\": ") + 11));
  };
  EXPECT_EQ(replays(bridge_summary), replays(sim_summary));
  // The noise floor: rig-sim announces its transducer's noise (from the rig YAML); the bridge
  // cannot know the real one, and the default settings give none (issue 15, part 3).
  EXPECT_NE(sim_summary.find("\"noise_floor_source\": \"rig\""), std::string::npos) << sim_summary;
  EXPECT_NE(bridge_summary.find("\"noise_floor_source\": \"not known\""), std::string::npos)
      << bridge_summary;
  EXPECT_NE(bridge_summary.find("\"noise_floor_ratio\": null"), std::string::npos) << bridge_summary;
  // Every replay went through the files: drive, ticket and response of each in done/, nothing
  // left pending, refused or withdrawn.
  const bridge::ExchangeLayout layout(exchange);
  int drives = 0;
  for (const auto& entry : fs::directory_iterator(layout.done)) drives += entry.path().extension() == ".drv";
  EXPECT_EQ(drives, replays(bridge_summary));
  for (const std::string& dir : {layout.outbox, layout.inbox, layout.refused, layout.withdrawn}) {
    EXPECT_TRUE(fs::is_empty(dir)) << dir;
  }
}

TEST_F(BridgeGraph, BridgeKilledWhileWaitingIsRestartedAndTheCampaignEndsAsUninterrupted) {
  constexpr int kDomain = 87;
  const rig_sim::Msp25Config config = LoadRigConfig(rig_file_);
  // Uninterrupted: the same campaign over the bridge's rig and the stand-in in this process.
  double uninterrupted = -1.0;
  {
    RigInfoRecord info;
    info.rig_id = "rig-brkill";
    info.kind = kFileExchangeBridgeKind;
    info.sample_rate_hz = config.rates.output_hz;
    info.limits = config.limits;
    bridge::FileExchangeRigOptions options;
    options.exchange_dir = root_ + "/in_process";
    bridge::FileExchangeRig rig(info, options, Logger("bridge-in-process"));
    rig_sim::Msp25Rig plant(config);
    bridge::StandinControllerOptions controller_options;
    controller_options.exchange_dir = options.exchange_dir;
    bridge::StandinController controller(plant, controller_options, Logger("standin-in-process"));
    std::thread controlling([&controller] { controller.Run(); });
    LocalIdentifier identifier;
    CampaignSettings settings = ParseCampaignSettings(settings_yaml_, "settings.yaml");
    settings.campaign_id = "bridge-kill-in-process";
    CampaignRunner runner(rig, identifier, settings);
    const CampaignResult result = runner.Run(ReadReferenceCsv(reference_).values);
    controller.Stop();
    controlling.join();
    ASSERT_GE(result.iterations.size(), 2u) << result.message;
    uninterrupted = result.final_rel_rms_error_percent;
  }

  // The graph, with a controller that takes 1.5 s to start each drive: time to kill the bridge.
  const std::string exchange = root_ + "/exchange";
  StartBridgeGraph(kDomain, "rig-brkill", exchange, "kill", {"--delay", "1.5"});
  ChildProcess campaign(Campaign(kDomain, "rig-brkill", root_ + "/kill", true), "kill_campaign");
  const bridge::ExchangeLayout layout(exchange);
  const auto pending_iteration_1 = [&] {
    std::error_code error;
    for (const auto& entry : fs::directory_iterator(layout.outbox, error)) {
      const std::string name = entry.path().filename().string();
      if (name.find("_i0001_") != std::string::npos && entry.path().extension() == ".drv") {
        return true;
      }
    }
    return false;
  };
  ASSERT_TRUE(Eventually(pending_iteration_1, seconds(180))) << bridge_->Stderr() << campaign.Stderr();
  const std::string first_log = bridge_->Stderr();
  bridge_->Signal(SIGKILL);
  EXPECT_EQ(bridge_->Wait(milliseconds(10000)), -1);
  auto restarted =
      Node(kDomain, {"bridge", "--rig", rig_file_, "--rig-id", "rig-brkill", "--exchange", exchange},
           "kill_bridge_again");
  ASSERT_EQ(campaign.Wait(milliseconds(300000)), 0) << campaign.Stderr() << restarted->Stderr();
  const std::string second_log = restarted->Stderr();
  bridge_ = std::move(restarted);
  const std::string standin_log = standin_->Stderr();
  StopNodes();

  const double killed = FinalError(Slurp(root_ + "/kill/summary.json"));
  std::printf("final e_rel: uninterrupted %.9f %%, bridge killed and restarted %.9f %%\n",
              uninterrupted, killed);
  EXPECT_NEAR(killed, uninterrupted, 1e-9);
  // The restarted bridge found the pending drive and did not write it again; no drive file was
  // written twice over both runs, and the controller played each once.
  EXPECT_NE(second_log.find("from an earlier run"), std::string::npos) << second_log;
  const auto written = Count(first_log + second_log, "wrote drive file ([^:]+\\.drv):");
  const auto played = Count(standin_log, "playing ([^ ]+\\.drv) \\(");
  // The identification run, iteration 0 and iteration 1 at least (a road plays no replay around
  // the trajectory by default: correction.nonlinear.use steady).
  EXPECT_GE(written.size(), 3u);
  for (const auto& [file, times] : written) EXPECT_EQ(times, 1) << file;
  for (const auto& [file, times] : played) EXPECT_EQ(times, 1) << file;
  EXPECT_EQ(played.size(), written.size());
}

TEST_F(BridgeGraph, AResponseFileAtTheWrongRateIsRefusedAndTheCampaignToldWhy) {
  constexpr int kDomain = 88;
  const std::string exchange = root_ + "/exchange";
  // No controller: the test is one that records at 512 Hz.
  StartBridgeGraph(kDomain, "rig-brbad", exchange, "bad", {}, false);
  ChildProcess campaign(Campaign(kDomain, "rig-brbad", root_ + "/bad", true), "bad_campaign");
  const bridge::ExchangeLayout layout(exchange);
  std::string stem;
  ASSERT_TRUE(Eventually(
      [&] {
        std::error_code error;
        for (const auto& entry : fs::directory_iterator(layout.outbox, error)) {
          bridge::ExchangeFormat format;
          if (bridge::ParseDriveFileName(entry.path().filename().string(), &stem, &format)) {
            return true;
          }
        }
        return false;
      },
      seconds(180)))
      << bridge_->Stderr() << campaign.Stderr();
  const bridge::ExchangeDrive drive =
      bridge::ReadExchangeDrive(layout.outbox + "/" + stem + ".drv");
  bridge::WriteExchangeResponse(layout, stem, bridge::ExchangeFormat::kRpc3, 512.0, drive.drive_m,
                                {});
  EXPECT_EQ(campaign.Wait(milliseconds(120000)), 1) << campaign.Stderr();
  const std::string file = layout.inbox + "/" + stem + ".rsp";
  EXPECT_NE(campaign.Stderr().find("response file " + file + " refused: sample rate 512 Hz"),
            std::string::npos)
      << campaign.Stderr();
  // Nothing of it was used: no identification record, the file kept in refused/.
  EXPECT_FALSE(fs::exists(root_ + "/bad/identification.csv"));
  EXPECT_TRUE(fs::exists(layout.refused + "/" + stem + ".rsp"));
  EXPECT_TRUE(fs::is_empty(layout.outbox));
  StopNodes();
}

TEST_F(BridgeGraph, BadOptionsAreOneLineAndExitTwo) {
  const std::string file = root_ + "/not_a_directory";
  std::ofstream(file) << "x";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"bridge", "--format", "xml"}, "--format"},
      {{"bridge", "--response-timeout", "-1"}, "--response-timeout must be"},
      {{"bridge", "--exchange", file + "/sub"}, "cannot create " + file + "/sub"},
      {{"bridge", "--rig", reference_}, reference_},
      {{"standin-controller", "--delay", "-2"}, "--delay must be"},
  };
  for (const auto& [args, what] : cases) {
    std::vector<std::string> argv = {RigloopExecutable(), "node", args.front()};
    argv.insert(argv.end(), args.begin() + 1, args.end());
    if (args.size() < 2 || args[1] != "--rig") argv.insert(argv.end(), {"--rig", rig_file_});
    if (args.size() < 2 || args[1] != "--exchange") {
      argv.insert(argv.end(), {"--exchange", root_ + "/exchange"});
    }
    if (args.front() == "bridge") {
      argv.insert(argv.end(), {"--dds-profile", SourcePath("config/dds/loopback.xml"),
                               "--dds-domain", "89"});
    }
    const auto run = rigloop::testing::RunProcess(argv, seconds(60));
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find(what), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("rigloop: error: "), std::string::npos) << run.err;
  }
}

}  // namespace
}  // namespace rigloop::services
