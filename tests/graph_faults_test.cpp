// The process graph under faults and load, with real rigloop processes on the loopback profile:
// - the rig-sim process is SIGKILLed while an iteration is in flight; the supervisor restarts
//   it, the corrector re-sends the pending drive, and the campaign ends exactly as an
//   uninterrupted one (same seeds: same noise streams, so the same final error);
// - two rigs on one domain, each with its own rig-sim and corrector, run two campaigns at the
//   same time without crosstalk.
// Domain ids 51-52 belong to this file.
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "services/logging.hpp"
#include "tests/support/graph_fixture.hpp"
#include "tests/support/process.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::SourcePath;
using std::chrono::milliseconds;
using std::chrono::seconds;

using rigloop::testing::Slurp;

using rigloop::testing::FindProcess;
using rigloop::testing::WaitForText;

class GraphFaults : public rigloop::testing::GraphFixture {
 protected:
  GraphFaults() : GraphFixture("faults-") {}
};

TEST_F(GraphFaults, RigSimKilledMidIterationIsRestartedAndTheCampaignEndsAsUninterrupted) {
  const CampaignResult uninterrupted = InProcess("msp25_bypass_closed", "kill");
  ASSERT_GE(uninterrupted.iterations.size(), 3u) << uninterrupted.message;

  const GraphCampaignOptions options = Options("msp25_bypass_closed", 51, "kill");
  std::ostringstream progress;
  auto campaign = std::async(std::launch::async, [&] {
    return RunGraphCampaign(options, progress, Logger("test"));
  });
  // Kill it while it plays iteration 2's drive.
  const std::string rig_log = options.out_dir + "/logs/rig-sim.log";
  ASSERT_TRUE(WaitForText(rig_log, "playing drive 2 of campaign faults-kill", seconds(240)))
      << Slurp(rig_log);
  const pid_t rig_sim = FindProcess({"node", "rig-sim", "rig-kill"});
  ASSERT_GT(rig_sim, 0);
  ASSERT_EQ(::kill(rig_sim, SIGKILL), 0);

  ASSERT_EQ(campaign.wait_for(seconds(300)), std::future_status::ready);
  const CampaignStatusRecord status = campaign.get();
  ASSERT_NE(status.state, CampaignState::kFailed) << status.message;
  EXPECT_EQ(ToString(status.state), uninterrupted.status);
  EXPECT_EQ(status.iteration, static_cast<std::uint32_t>(uninterrupted.iterations.back().index));
  EXPECT_NEAR(status.rel_rms_error_percent, uninterrupted.final_rel_rms_error_percent, 1e-9);
  // The restarted rig-sim (a second "ready" line) really answered the rest.
  const std::string log = Slurp(rig_log);
  EXPECT_NE(log.find("ready", log.find("ready") + 1), std::string::npos) << log;
  EXPECT_NE(Slurp(options.out_dir + "/logs/corrector.log").find("re-sending drive"),
            std::string::npos);
}

TEST_F(GraphFaults, CampaignKilledAndResumedEndsAsUninterrupted) {
  const CampaignResult uninterrupted = InProcess("msp25_bypass_closed", "resume");
  ASSERT_GE(uninterrupted.iterations.size(), 3u) << uninterrupted.message;
  const std::string exe = rigloop::testing::RigloopExecutable();
  const std::string dir = rigloop::testing::TempDir("faults_resume") + "/faults-resume";
  const std::vector<std::string> args = {
      exe, "campaign", "--rig", SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--rig-id",
      "rig-resume", "--dds-profile", SourcePath("config/dds/loopback.xml"), "--dds-domain", "53"};
  std::vector<std::string> first = args;
  first.insert(first.end(), {"--out", dir});
  auto campaign = std::make_unique<rigloop::testing::ChildProcess>(first, "resume_first");
  // Kill the whole graph (front end with SIGKILL; its nodes follow) once iteration 1 is on disk.
  const auto deadline = std::chrono::steady_clock::now() + seconds(240);
  while (!std::filesystem::exists(dir + "/iterations/001_response.csv") &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(std::filesystem::exists(dir + "/iterations/001_response.csv")) << campaign->Stderr();
  campaign->Signal(SIGKILL);
  campaign->Wait(milliseconds(5000));
  EXPECT_FALSE(std::filesystem::exists(dir + "/summary.json"));
  // No node outlives its supervisor.
  const auto gone = std::chrono::steady_clock::now() + seconds(20);
  while (FindProcess({"node", "rig-resume"}) > 0 && std::chrono::steady_clock::now() < gone) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_LT(FindProcess({"node", "rig-resume"}), 0);
  // Every file in the directory is whole: no temporaries left, every CSV ends its last line.
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
    if (entry.path().extension() == ".csv") {
      const std::string text = Slurp(entry.path().string());
      EXPECT_TRUE(!text.empty() && text.back() == '\n') << entry.path();
    }
  }

  std::vector<std::string> again = args;
  again.insert(again.end(), {"--resume", dir});
  const auto resumed = rigloop::testing::RunProcess(again, seconds(400));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto at = resumed.out.find("final e_rel ");
  ASSERT_NE(at, std::string::npos) << resumed.out;
  EXPECT_NEAR(std::stod(resumed.out.substr(at + 12)), uninterrupted.final_rel_rms_error_percent,
              0.01)
      << resumed.out;
  EXPECT_NE(resumed.err.find("resuming"), std::string::npos) << resumed.err;
}

TEST_F(GraphFaults, TwoRigsOnOneDomainRunTwoCampaignsWithoutCrosstalk) {
  constexpr int kDomain = 52;
  const std::string profile = SourcePath("config/dds/loopback.xml");
  const std::string exe = rigloop::testing::RigloopExecutable();
  auto node = [&](std::vector<std::string> args, const std::string& name) {
    std::vector<std::string> argv = {exe, "node"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), {"--dds-profile", profile, "--dds-domain", std::to_string(kDomain)});
    return std::make_unique<rigloop::testing::ChildProcess>(argv, name);
  };
  // The graph already runs (as on a lab network): campaigns attach to it.
  auto rig_a = node({"rig-sim", "--rig", SourcePath("config/rigs/msp25_bypass_closed.yaml"),
                     "--rig-id", "rig-twoA"},
                    "two_rig_a");
  auto rig_b = node({"rig-sim", "--rig", SourcePath("config/rigs/msp25_bypass_open.yaml"),
                     "--rig-id", "rig-twoB"},
                    "two_rig_b");
  auto identifier = node({"identifier"}, "two_identifier");
  auto corrector_a = node({"corrector", "--rig-id", "rig-twoA"}, "two_corrector_a");
  auto corrector_b = node({"corrector", "--rig-id", "rig-twoB"}, "two_corrector_b");

  for (auto* child : {rig_a.get(), rig_b.get(), identifier.get(), corrector_a.get(),
                      corrector_b.get()}) {
    const auto deadline = std::chrono::steady_clock::now() + seconds(30);
    while (child->Stderr().find("ready") == std::string::npos &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(20));
    }
    ASSERT_NE(child->Stderr().find("ready"), std::string::npos) << child->Stderr();
  }
  // Two engineers start their campaigns at the same time, each with `rigloop campaign --attach`.
  auto campaign = [&](const std::string& rig, const std::string& rig_id, const std::string& tag) {
    return std::make_unique<rigloop::testing::ChildProcess>(
        std::vector<std::string>{exe, "campaign", "--attach", "--rig",
                                 SourcePath("config/rigs/" + rig + ".yaml"), "--rig-id", rig_id,
                                 "--out", rigloop::testing::TempDir("faults_" + tag) + "/faults-" + tag,
                                 "--dds-profile", profile, "--dds-domain", std::to_string(kDomain)},
        "two_campaign_" + tag);
  };
  auto run_a = campaign("msp25_bypass_closed", "rig-twoA", "twoA");
  auto run_b = campaign("msp25_bypass_open", "rig-twoB", "twoB");
  ASSERT_EQ(run_a->Wait(milliseconds(400000)), 0) << run_a->Stderr();
  ASSERT_EQ(run_b->Wait(milliseconds(400000)), 0) << run_b->Stderr();
  // "campaign converged: final e_rel 0.1663 % after 6 replays"
  auto final_error = [](const std::string& out) {
    const auto at = out.find("final e_rel ");
    return at == std::string::npos ? 100.0 : std::stod(out.substr(at + 12));
  };
  EXPECT_LT(final_error(run_a->Stdout()), 1.0) << run_a->Stdout();
  EXPECT_LT(final_error(run_b->Stdout()), 1.0) << run_b->Stdout();
  // Each rig played only its own campaign's drives, and each corrector saw no foreign response.
  EXPECT_EQ(rig_a->Stderr().find("faults-twoB"), std::string::npos);
  EXPECT_EQ(rig_b->Stderr().find("faults-twoA"), std::string::npos);
  EXPECT_NE(rig_a->Stderr().find("faults-twoA"), std::string::npos) << rig_a->Stderr();
  EXPECT_NE(rig_b->Stderr().find("faults-twoB"), std::string::npos) << rig_b->Stderr();
  for (auto* child : {rig_a.get(), rig_b.get(), identifier.get(), corrector_a.get(),
                      corrector_b.get()}) {
    child->Signal(SIGTERM);
    EXPECT_EQ(child->Wait(milliseconds(10000)), 0) << child->Stderr();
  }
}

}  // namespace
}  // namespace rigloop::services
