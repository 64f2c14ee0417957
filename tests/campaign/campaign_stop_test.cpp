// An in-process campaign stops cleanly on SIGINT and SIGTERM (issue "Reliability", finding 5: it
// ignored both and ran to its end): within seconds, exit 130, every finished iteration on disk,
// and `--resume` finishes the campaign from there. Settings beyond the bounds (an identification
// run of 100000 s, 2.8 GB and growing when it was tried) are refused up front with the figure.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {
namespace {

using Clock = std::chrono::steady_clock;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(CampaignStop, InProcessCampaignStopsOnSignalAndResumes) {
  for (const int signal : {SIGINT, SIGTERM}) {
    const std::string dir = TempDir("campaign_stop_" + std::to_string(signal)) + "/c";
    // Tolerance 0 keeps it iterating until stopped (10 iterations at most).
    ChildProcess campaign({RigloopExecutable(), "campaign", "--mode", "in-process", "--out", dir,
                           "--tolerance", "0"},
                          "campaign_stop");
    // Wait (generously: a loaded machine) until the first correction is on disk.
    const auto deadline = Clock::now() + std::chrono::seconds(300);
    while (Clock::now() < deadline && campaign.Running() &&
           !std::filesystem::exists(dir + "/iterations/001_response.csv")) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_TRUE(campaign.Running()) << campaign.Stderr();
    const auto signalled = Clock::now();
    campaign.Signal(signal);
    EXPECT_EQ(campaign.Wait(std::chrono::milliseconds(60000)), 130) << campaign.Stderr();
    const double took = std::chrono::duration<double>(Clock::now() - signalled).count();
    // One replay of the 60 s reference is about 1 s of CPU; a stop waits for at most one.
    EXPECT_LT(took, 30.0) << "the campaign did not stop between replays";
    std::printf("signal %d: stopped %.2f s after it\n", signal, took);
    EXPECT_NE(Slurp(dir + "/summary.json").find("\"status\": \"stopped\""), std::string::npos)
        << Slurp(dir + "/summary.json");
    EXPECT_TRUE(std::filesystem::exists(dir + "/session_state.txt"));

    if (signal == SIGINT) {
      const ProcessResult resumed = RunProcess(
          {RigloopExecutable(), "campaign", "--mode", "in-process", "--resume", dir,
           "--tolerance", "0"},
          std::chrono::seconds(600));
      EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
      EXPECT_NE(resumed.out.find("campaign "), std::string::npos) << resumed.out;
      EXPECT_EQ(Slurp(dir + "/summary.json").find("\"status\": \"stopped\""), std::string::npos);
    }
  }
}

TEST(CampaignStop, AnIdentificationRunBeyondTheBoundIsRefusedWithTheFigure) {
  const std::string dir = TempDir("campaign_bound");
  std::ifstream defaults(SourcePath("config/campaigns/default.yaml"));
  std::stringstream text;
  text << defaults.rdbuf();
  std::string settings = text.str();
  const std::string key = "  duration_s: 30";
  settings.replace(settings.find(key), key.size(), "  duration_s: 100000");
  std::ofstream(dir + "/long.yaml") << settings;
  for (const char* mode : {"in-process", "processes"}) {
    const ProcessResult r =
        RunProcess({RigloopExecutable(), "campaign", "--mode", mode, "--config",
                    dir + "/long.yaml", "--out", dir + "/" + mode, "--dds-domain", "74"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("identification.duration_s = 100000 s is beyond the 600 s bound: "
                         "102400000 samples at 1024 Hz would take about 77.8 GB"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/" + mode + "/identification.csv"));
  }
}

}  // namespace
}  // namespace rigloop::testing
