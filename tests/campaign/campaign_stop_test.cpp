// An in-process campaign stops cleanly on SIGINT and SIGTERM (issue "Reliability", finding 5: it
// ignored both and ran to its end): within seconds, exit 130, every finished iteration on disk,
// and `--resume` finishes the campaign from there; also while a long candidate is being fitted.
// Every command, signalled at a seeded random moment, exits 130 and leaves nothing half-written.
// Settings beyond the bounds (an identification run of 100000 s, 2.8 GB and growing when it was
// tried; a candidate with more parameters than a tenth of the estimation samples) are refused up
// front with the figure.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "services/config/rig_config.hpp"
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

// A campaign directory from before solver.max_order and solver.spool_substeps were keys (its
// rig.yaml, written by RigConfigYaml, without them) ran on BDF order 5 and two spool substeps:
// --resume continues on that rig, not on today's defaults 4 and 1. A --rig of today's bundled
// file differs from it and is refused (one line naming both keys, exit 2, rig.yaml untouched);
// resumed on its own rig.yaml, the campaign runs and rig.yaml then states the two values it ran
// on (processes mode's rig node reads that file). Short: an 8 s identification run, iteration 0.
TEST(CampaignStop, ADirectoryFromBeforeTheIntegratorKeysResumesOnTheRigItRanOn) {
  const std::string root = TempDir("campaign_resume_older_rig");
  const std::string dir = root + "/c";
  std::filesystem::create_directories(dir);
  const std::string reference = root + "/road.csv";
  const ProcessResult made =
      RunProcess({RigloopExecutable(), "reference", "--kind", "road", "--duration", "10", "--rate",
                  "1024", "--seed", "3", "--out", reference});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  std::ofstream(dir + "/campaign.yaml")
      << "candidates: [\"arx:4,3,1\"]\nidentification:\n  duration_s: 8\ncorrection:\n"
         "  max_iterations: 0\n";
  const std::string bundled = SourcePath("config/rigs/msp25_bypass_closed.yaml");
  std::istringstream lines(services::RigConfigYaml(services::LoadRigConfig(bundled)));
  std::string older;
  for (std::string line; std::getline(lines, line);) {
    if (line.find("max_order:") == std::string::npos &&
        line.find("spool_substeps:") == std::string::npos) {
      older += line + "\n";
    }
  }
  std::ofstream(dir + "/rig.yaml") << older;

  const ProcessResult refused =
      RunProcess({RigloopExecutable(), "campaign", "--mode", "in-process", "--resume", dir,
                  "--rig", bundled, "--reference", reference});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("solver.max_order is 5 in one and 4 in the other; "
                             "solver.spool_substeps is 2 in one and 1 in the other"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(std::count(refused.err.begin(), refused.err.end(), '\n'), 1) << refused.err;
  EXPECT_EQ(Slurp(dir + "/rig.yaml"), older);

  const ProcessResult resumed =
      RunProcess({RigloopExecutable(), "campaign", "--mode", "in-process", "--resume", dir,
                  "--reference", reference},
                 std::chrono::seconds(600));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(std::filesystem::exists(dir + "/iterations/000_response.csv")) << resumed.err;
  const rig_sim::Msp25Config stated = services::LoadRigConfig(dir + "/rig.yaml");
  EXPECT_EQ(stated.solver.max_order, 5);
  EXPECT_EQ(stated.solver.spool_substeps, 2);
  EXPECT_EQ(services::RigConfigDifference(stated, services::LoadRecordedRigConfig(dir + "/rig.yaml")),
            "");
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
  // No drive was corrected: the result lines name summary.json only, the files there are.
  EXPECT_FALSE(std::filesystem::exists(out + "/drive_final.csv"));
  EXPECT_EQ(campaign.Stdout().find("drive_final"), std::string::npos) << campaign.Stdout();
  EXPECT_NE(campaign.Stdout().find("summary:    " + out + "/summary.json"), std::string::npos)
      << campaign.Stdout();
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

// Every command stopped by SIGINT at a seeded random moment of its work exits 130 and leaves no
// output and no temporary file; one that ended before the signal exits 0 with its output whole.
// reference, convert and report ignored the signal (their handler set a flag nobody read) and
// wrote their output, exit 0, up to seconds after it. Each command is signalled once, at a
// moment drawn from [300 ms, its usual duration here] (std::mt19937, seed 11): earlier, the signal
// can come before the handlers are installed and end the process by SIGINT itself (what a shell
// also reports as 130). A campaign may also have ended just before the signal (its summary then
// says how): it is only required to exit 130 without a temporary file.
TEST(CampaignStop, EveryCommandSigintAtASeededRandomMomentExits130AndLeavesNothingHalfWritten) {
  const std::string dir = TempDir("cli_sigint");
  const std::string rig = SourcePath("config/rigs/msp25_bypass_closed.yaml");
  {
    // 60 s at 1024 Hz: a drive within the MSP25's limits, and identification data from it.
    std::ofstream drive(dir + "/drive.csv"), data(dir + "/data.csv"), big(dir + "/big.csv");
    drive.precision(17);
    data.precision(17);
    big.precision(17);
    big << "t,drive\n";
    for (int k = 0; k < 614400; ++k) big << k / 1024.0 << "," << 1e-4 * std::sin(0.01 * k) << "\n";
    drive << "t,drive\n";
    data << "t,u,y\n";
    double y = 0.0;
    for (int k = 0; k < 61440; ++k) {
      const double t = k / 1024.0;
      const double u = 0.001 * std::sin(2 * M_PI * 1.5 * t) * std::sin(M_PI * k / 61439.0);
      y = 0.9 * y + 0.1 * u + 1e-6 * std::sin(1.7 * k);
      drive << t << "," << u << "\n";
      data << t << "," << u << "," << y << "\n";
    }
  }
  const std::string exe = RigloopExecutable();
  struct Case {
    std::string name;
    std::vector<std::string> argv;
    std::string output;
    int max_delay_ms;
  };
  const std::string camp = dir + "/campaign";
  const std::vector<Case> cases = {
      {"reference", {exe, "reference", "--duration", "600", "--out", dir + "/r.csv"}, dir + "/r.csv", 2000},
      {"convert", {exe, "convert", dir + "/big.csv", dir + "/d.rsp"}, dir + "/d.rsp", 1500},
      {"simulate", {exe, "simulate", "--rig", rig, "--drive", dir + "/drive.csv", "--out", dir + "/s.csv"},
       dir + "/s.csv", 3000},
      {"identify", {exe, "identify", "--data", dir + "/data.csv", "--model", "arx:300,300,1",
                    "--json", dir + "/id.json"}, dir + "/id.json", 5000},
      {"campaign", {exe, "campaign", "--mode", "in-process", "--out", camp}, camp + "/summary.json",
       20000},
  };
  std::mt19937 rng(11);
  for (const Case& c : cases) {
    const int delay_ms = std::uniform_int_distribution<int>(300, c.max_delay_ms)(rng);
    ChildProcess child(c.argv, "cli_sigint_" + c.name);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    const bool running = child.Running();
    if (running) child.Signal(SIGINT);
    const auto signalled = std::chrono::steady_clock::now();
    const int code = child.Wait(std::chrono::milliseconds(120000));
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
    std::printf("%s: SIGINT at %d ms%s, exit %d %.2f s later\n", c.name.c_str(), delay_ms,
                running ? "" : " (already ended)", code, took);
    if (!running) {
      EXPECT_EQ(code, 0) << c.name << ": " << child.Stderr();
      EXPECT_TRUE(std::filesystem::exists(c.output)) << c.name;
    } else {
      EXPECT_EQ(code, 130) << c.name << ": " << child.Stderr();
      EXPECT_LT(took, 10.0) << c.name;
      if (c.name != "campaign") {
        EXPECT_FALSE(std::filesystem::exists(c.output)) << c.name << " left its output";
      }
    }
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
      EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
          << c.name << " left " << entry.path();
    }
  }
}

}  // namespace
}  // namespace rigloop::testing
