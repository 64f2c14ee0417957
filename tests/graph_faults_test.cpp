// The process graph under faults and load, with real rigloop processes on the loopback profile:
// - the rig-sim process is SIGKILLed while an iteration is in flight; the supervisor restarts
//   it, the corrector re-sends the pending drive, and the campaign ends exactly as an
//   uninterrupted one (same seeds: same noise streams, so the same final error);
// - two rigs on one domain, each with its own rig-sim and corrector, run two campaigns at the
//   same time without crosstalk;
// - the campaign process is SIGKILLed: its nodes stop, its directory keeps no result and resumes;
// - a second campaign for a rig id that is busy is refused at once, naming the running one,
//   and nothing of it reaches the first campaign's rig or directory.
// Domain ids 51-53 and 60 belong to this file.
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "services/campaign/campaign_directory.hpp"
#include "services/logging.hpp"
#include "tests/support/graph_fixture.hpp"
#include "tests/support/process.hpp"
#include "tests/support/summary_compare.hpp"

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
  ASSERT_NE(status.outcome, CampaignOutcome::kFailed) << status.message;
  EXPECT_EQ(status.outcome, uninterrupted.outcome);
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
  // No node outlives its supervisor.
  const auto killed = std::chrono::steady_clock::now();
  const auto gone = killed + seconds(20);
  // This build's nodes only: another suite on the host may run the same test at the same time.
  const std::vector<std::string> nodes = {exe + " node", "rig-resume"};
  while (FindProcess(nodes) > 0 && std::chrono::steady_clock::now() < gone) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_LT(FindProcess(nodes), 0) << Slurp("/proc/" + std::to_string(FindProcess(nodes)) + "/cmdline");
  std::printf("nodes gone %.1f s after the campaign process was killed\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count());
  // Issue 11, finding 7: the corrector, stopped with its supervisor, wrote a "failed" summary
  // without iterations over the directory. Interrupted is not failed: no summary, or (stopped
  // between two replays) the "stopped" one with the iterations so far.
  const std::string summary = Slurp(dir + "/summary.json");
  EXPECT_TRUE(summary.empty() || (summary.find("\"stopped\"") != std::string::npos &&
                                  summary.find("\"index\"") != std::string::npos))
      << summary << Slurp(dir + "/logs/corrector.log");
  EXPECT_EQ(CampaignDirectoryLock::Holder(dir), "");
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
  // Not only near: the resumed graph campaign's summary.json is the uninterrupted in-process
  // one's bit for bit but for wall times (issue 15, part 5).
  EXPECT_EQ(rigloop::testing::SummaryDifference(CampaignSummaryJson(uninterrupted),
                                                Slurp(dir + "/summary.json")),
            "");
  std::filesystem::remove_all(std::filesystem::path(dir).parent_path());
}

TEST_F(GraphFaults, ASecondCampaignForABusyRigIsRefusedAtOnceAndNeverTouchesTheFirst) {
  const std::string exe = rigloop::testing::RigloopExecutable();
  const std::string root = rigloop::testing::TempDir("faults_single");
  auto campaign = [&](const std::string& rig, const std::string& name) {
    return std::make_unique<rigloop::testing::ChildProcess>(
        std::vector<std::string>{exe, "campaign", "--rig",
                                 SourcePath("config/rigs/" + rig + ".yaml"), "--rig-id",
                                 "rig-single", "--out", root + "/" + name, "--dds-profile",
                                 SourcePath("config/dds/loopback.xml"), "--dds-domain", "60"},
        "single_" + name);
  };
  auto first = campaign("msp25_bypass_closed", "first");
  // The first campaign holds the rig once its rig node plays a drive for it.
  const std::string first_rig_log = root + "/first/logs/rig-sim.log";
  ASSERT_TRUE(WaitForText(first_rig_log, "playing drive 0 of campaign ", seconds(240)))
      << first->Stderr() << Slurp(first_rig_log);
  const std::string playing = Slurp(first_rig_log);
  const auto at = playing.find("playing drive 0 of campaign ") + 28;
  const std::string first_id = playing.substr(at, playing.find('\n', at) - at);

  // Same rig id, another rig config, another directory: refused promptly, the first named.
  const auto started = std::chrono::steady_clock::now();
  auto second = campaign("msp25_bypass_open", "second");
  const int code = second->Wait(milliseconds(180000));
  const double refused_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("second campaign exited with %d after %.1f s\n", code, refused_s);
  EXPECT_EQ(code, 1) << second->Stderr();
  // Refused by the claim (naming the first campaign), or, when the second rig-sim's start-up
  // check sees the first node before its claim is announced (seen 1 in 4 runs on a loaded
  // machine), by the one-node-per-rig-id rule naming the first node: safe either way.
  const std::string err = second->Stderr();
  EXPECT_TRUE(err.find("serving campaign " + first_id) != std::string::npos ||
              err.find("is already served on this DDS domain by node") != std::string::npos)
      << err;
  EXPECT_LT(refused_s, 60.0);
  // None of it was played or written: no drive of the second campaign on the first rig, no
  // identification run in the second directory, the first directory only the first's.
  const std::string second_dir = root + "/second";
  EXPECT_FALSE(std::filesystem::exists(second_dir + "/identification.csv"));

  ASSERT_EQ(first->Wait(milliseconds(400000)), 0) << first->Stderr();
  const auto final_at = first->Stdout().find("final e_rel ");
  ASSERT_NE(final_at, std::string::npos) << first->Stdout();
  EXPECT_LT(std::stod(first->Stdout().substr(final_at + 12)), 1.0) << first->Stdout();
  // The first rig may have refused a drive of the second campaign; it never played one.
  std::istringstream rig_log(Slurp(first_rig_log));
  for (std::string line; std::getline(rig_log, line);) {
    EXPECT_FALSE(line.find("playing drive") != std::string::npos &&
                 line.find("campaign second-") != std::string::npos)
        << line;
  }
  const std::string corrector_log = Slurp(root + "/first/logs/corrector.log");
  EXPECT_EQ(corrector_log.find("campaign second-"), std::string::npos) << corrector_log;
  const auto gone = std::chrono::steady_clock::now() + seconds(20);
  const std::vector<std::string> nodes = {exe + " node", "rig-single"};
  while (FindProcess(nodes) > 0 && std::chrono::steady_clock::now() < gone) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_LT(FindProcess(nodes), 0);
  std::filesystem::remove_all(root);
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
