// An in-process campaign stops cleanly on SIGINT and SIGTERM (issue "Reliability", finding 5: it
// ignored both and ran to its end): within seconds, exit 130, every finished iteration on disk,
// and `--resume` finishes the campaign from there; also while a long candidate is being fitted.
// Settings beyond the bounds (an identification run of 100000 s, 2.8 GB and growing when it was
// tried; a candidate with more parameters than a tenth of the estimation samples) are refused up
// front with the figure.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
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

// The default settings with `candidates` replaced by `specs` (a YAML flow list), in dir/name.
std::string WithCandidates(const std::string& dir, const std::string& name,
                           const std::string& specs) {
  std::string settings = Slurp(SourcePath("config/campaigns/default.yaml"));
  const std::size_t begin = settings.find("\ncandidates: ") + 1;
  const std::size_t end = settings.find('\n', begin);
  settings.replace(begin, end - begin, "candidates: " + specs);
  const std::string path = dir + "/" + name;
  std::ofstream(path) << settings;
  return path;
}

// A signal while a long candidate is fitted in process (finding of the audit: the fit ignored
// SIGINT/SIGTERM until it ended, minutes for a legal arx:4000,4000,1): arx:600,600,1 on the
// default run's 21504 estimation samples is 21 blocks of a QR least squares with 1200
// parameters (about 5e9 flops each). The estimator reads the stop flag between blocks, so the
// campaign ends `stopped` within about one block, saying which candidate it was fitting, exit
// 130, and --resume starts it again from the identification run (no iteration was recorded).
TEST(CampaignStop, ASignalDuringALongFitStopsTheCampaign) {
  const std::string dir = TempDir("campaign_fit_stop");
  const std::string config = WithCandidates(dir, "long_fit.yaml", "[\"arx:600,600,1\"]");
  const std::string out = dir + "/c";
  ChildProcess campaign({RigloopExecutable(), "campaign", "--mode", "in-process", "--config",
                         config, "--out", out},
                        "campaign_fit_stop");
  const auto deadline = Clock::now() + std::chrono::seconds(300);
  while (Clock::now() < deadline && campaign.Running() &&
         campaign.Stderr().find("fitting 1 candidates on") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(campaign.Running()) << campaign.Stderr();
  const auto signalled = Clock::now();
  campaign.Signal(SIGINT);
  EXPECT_EQ(campaign.Wait(std::chrono::milliseconds(120000)), 130) << campaign.Stderr();
  const double took = std::chrono::duration<double>(Clock::now() - signalled).count();
  std::printf("SIGINT during the fit: exit %.2f s after it\n", took);
  // One block is about 1 s of CPU here; the whole fit about 20 (the bound: a loaded machine).
  EXPECT_LT(took, 15.0) << "the fit did not stop at the next block";
  const std::string summary = Slurp(out + "/summary.json");
  EXPECT_NE(summary.find("\"status\": \"stopped\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("while arx:600,600,1 was fitted"), std::string::npos) << summary;
  EXPECT_TRUE(std::filesystem::exists(out + "/identification.csv"));
  EXPECT_FALSE(std::filesystem::exists(out + "/session_state.txt"));
}

// A candidate far too large for the run is refused before any replay: the estimators' own bound
// (about 2 samples per parameter) let arx:4000,4000,1 through on the default 30 s run.
TEST(CampaignStop, ACandidateWithTooManyParametersForTheRunIsRefused) {
  const std::string dir = TempDir("campaign_absurd");
  const std::string config =
      WithCandidates(dir, "absurd.yaml", "[\"arx:4,3,1\", \"arx:4000,4000,1\"]");
  const ProcessResult r = RunProcess({RigloopExecutable(), "campaign", "--mode", "in-process",
                                      "--config", config, "--out", dir + "/c"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("candidates: model 'arx:4000,4000,1' has 8000 parameters, more than 1/10 "
                       "of the 21504 estimation samples of the identification run (at most "
                       "2150)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/c")) << "written before the refusal";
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
