// Every campaign outcome, provoked with short runs (6 s of road reference, an 8 s identification
// run, one candidate), in both modes through real `rigloop campaign` processes: the two give the
// same summary.json but for wall times, the same result line and the same exit code, and the
// exit code is ExitCode of the outcome summary.json states (issue 12, finding 2: a session
// refused under safety.policy: refuse exited 0 in process and 1 as the process graph).
// DDS domain ids 80-85 belong to this file, one per outcome, so ctest -j runs them side by side;
// the rig id carries the pid, so a second copy of the test on the domain does not meet this one.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/campaign/campaign_outcome.hpp"
#include "tests/support/process.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::RigloopExecutable;
using rigloop::testing::ReadText;
using rigloop::testing::RunProcess;
using rigloop::testing::WriteText;

// The text of a top-level string or number field of summary.json ("" if absent).
std::string Field(const std::string& summary, const std::string& key) {
  const std::regex pattern("\n  \"" + key + "\": \"?([^\",\n]*)\"?,?\n");
  std::smatch match;
  return std::regex_search(summary, match, pattern) ? match[1].str() : "";
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

struct OutcomeCase {
  std::string name;
  CampaignOutcome outcome;
  std::string settings;    // campaign YAML
  bool slow_rig = false;   // the MSP25 with a 0.9 m/s velocity limit instead of 2 m/s
};

// Short runs: an 8 s identification run, one candidate, at most 3 corrections.
const std::string kShort = "identification:\n  duration_s: 8\n";

std::vector<OutcomeCase> Cases() {
  return {
      // 4.5 % at iteration 1.
      {"converged", CampaignOutcome::kConverged,
       "candidates: [\"arx:4,3,1\"]\n" + kShort +
           "correction:\n  tolerance_percent: 5\n  max_iterations: 3\n"},
      // Iteration 1 improves by 79 %, below the 90 % asked.
      {"stalled", CampaignOutcome::kStalled,
       "candidates: [\"arx:4,3,1\"]\n" + kShort +
           "correction:\n  tolerance_percent: 0\n  max_iterations: 3\n  stall_threshold: 0.9\n"},
      {"max_iterations", CampaignOutcome::kMaxIterations,
       "candidates: [\"arx:4,3,1\"]\n" + kShort +
           "correction:\n  tolerance_percent: 0\n  max_iterations: 1\n  stall_threshold: 0\n"},
      // A model that does not match the rig (ARX(2,2,1), 43 % fit) and gamma 1.9: iteration 1
      // is worse than iteration 0 (246 % against 92 %), rolled back, and one is the limit. With
      // the model around the trajectory and learned steps the same campaign recovered (92 -> 83
      // -> 28 -> 9.0 %), so they are off here, and so is the defaults' nonlinear model's first
      // correction on a road: this case is the divergence path.
      {"diverged", CampaignOutcome::kDiverged,
       "candidates: [\"arx:2,2,1\"]\n" + kShort +
           "  trajectory: rest\n"
           "correction:\n  tolerance_percent: 0\n  max_iterations: 3\n  gain: 1.9\n"
           "  stall_threshold: 0\n  max_consecutive_rollbacks: 1\n"
           "  learning:\n    mode: none\n  nonlinear:\n    use: none\n"},
      // A tight limit: 0.9 m/s less a 35 % margin is 0.585 m/s; u_0 needs 0.546 m/s and is
      // played, u_1 would need 0.617 m/s and is refused. (The identification run at half the
      // usual level needs 0.32 m/s; the reference's 0.8 m/s is within the 0.9 m/s limit.)
      {"refused", CampaignOutcome::kRefused,
       "candidates: [\"arx:4,3,1\"]\nidentification:\n  duration_s: 8\n  level_m: 0.0005\n"
       "correction:\n  tolerance_percent: 0\n  max_iterations: 3\n  stall_threshold: 0\n"
       "  safety:\n    policy: refuse\n    margin: 0.35\n",
       true},
      // A delay of 8 samples where the rig has 1: the fitted ARX is unstable (its simulated
      // validation output is not finite), so no candidate can be used.
      {"failed", CampaignOutcome::kFailed,
       "candidates: [\"arx:2,2,8\"]\n" + kShort +
           "correction:\n  tolerance_percent: 5\n  max_iterations: 3\n"},
  };
}

class CampaignModes : public ::testing::TestWithParam<std::size_t> {};

TEST_P(CampaignModes, GiveTheSameSummaryAndExitCode) {
  const OutcomeCase c = Cases()[GetParam()];
  const int domain = 80 + static_cast<int>(GetParam());
  const std::string dir = rigloop::testing::TempDir("campaign_modes_" + c.name);
  const std::string reference = dir + "/reference.csv";
  const auto made = RunProcess({RigloopExecutable(), "reference", "--kind", "road", "--duration",
                                "6", "--rate", "1024", "--seed", "1", "--out", reference});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  const std::string settings = WriteText(dir + "/" + c.name + ".yaml", c.settings);
  std::vector<std::string> rig;
  if (c.slow_rig) {
    std::string text = ReadText(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
    const std::string key = "velocity_m_s: 2.0 ";
    ASSERT_NE(text.find(key), std::string::npos);
    text.replace(text.find(key), key.size(), "velocity_m_s: 0.9 ");
    rig = {"--rig", WriteText(dir + "/slow_rig.yaml", text)};
  }
  const std::string rig_id = "outcome-" + c.name + "-" + std::to_string(::getpid());

  struct Run {
    int exit_code = -1;
    std::string result_line, summary;
  };
  std::vector<Run> runs;
  for (const std::string mode : {"in-process", "processes"}) {
    std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--mode", mode,
                                     "--config", settings, "--reference", reference,
                                     "--rig-id", rig_id, "--out", dir + "/" + mode,
                                     "--dds-domain", std::to_string(domain)};
    argv.insert(argv.end(), rig.begin(), rig.end());
    const auto result = RunProcess(argv, std::chrono::seconds(300));
    ASSERT_FALSE(result.timed_out) << mode << ": " << result.err;
    Run run;
    run.exit_code = result.exit_code;
    run.result_line = result.out.substr(0, result.out.find('\n'));
    run.summary = ReadText(dir + "/" + mode + "/summary.json");
    ASSERT_FALSE(run.summary.empty()) << mode << ": no summary.json\n" << result.err;
    const std::string status = Field(run.summary, "status");
    EXPECT_EQ(status, ToString(c.outcome)) << mode << ": " << result.err;
    EXPECT_EQ(run.exit_code, ExitCode(CampaignOutcomeFromString(status))) << mode << ": "
                                                                          << result.err;
    // The rolled-back iterations are a field, and their count agrees with the flags.
    EXPECT_EQ(Field(run.summary, "rollbacks"),
              std::to_string(Count(run.summary, "\"rolled_back\": true")))
        << run.summary;
    std::printf("%s, %s: exit %d, %s\n", c.name.c_str(), mode.c_str(), run.exit_code,
                run.result_line.c_str());
    runs.push_back(std::move(run));
  }
  EXPECT_EQ(runs[0].exit_code, runs[1].exit_code);
  EXPECT_EQ(runs[0].result_line, runs[1].result_line);
  // Every field bit for bit but the wall times.
  EXPECT_EQ(rigloop::testing::SummaryDifference(runs[0].summary, runs[1].summary), "");
  if (c.outcome == CampaignOutcome::kDiverged) {
    EXPECT_GE(Count(runs[0].summary, "\"rolled_back\": true"), 1) << runs[0].summary;
  }
}

// Not an outcome but bad input: under safety.policy: refuse an identification run beyond the
// limits was refused only when played, exit 2 in process and 1 as the graph (after the nodes
// had started). It depends on the settings and the rig alone, so both modes refuse it up front.
TEST(CampaignModesBadInput, AnIdentificationRunThePolicyRefusesIsRefusedBeforeANodeStarts) {
  const std::string dir = rigloop::testing::TempDir("campaign_modes_identification_refused");
  const std::string settings =
      WriteText(dir + "/loud.yaml",
                "candidates: [\"arx:4,3,1\"]\nidentification:\n  duration_s: 8\n  level_m: 0.004\n"
                "correction:\n  safety:\n    policy: refuse\n");
  for (const std::string mode : {"in-process", "processes"}) {
    const std::string out = dir + "/" + mode;
    const auto result = RunProcess(
        {RigloopExecutable(), "campaign", "--mode", mode, "--config", settings, "--out", out,
         "--rig-id", "outcome-loud-" + std::to_string(::getpid()), "--dds-domain", "80"});
    EXPECT_EQ(result.exit_code, 2) << mode << ": " << result.err;
    EXPECT_NE(result.err.find("identification drive: drive refused: velocity"), std::string::npos)
        << mode << ": " << result.err;
    EXPECT_FALSE(std::filesystem::exists(out + "/logs")) << mode << ": a node was started";
    EXPECT_FALSE(std::filesystem::exists(out + "/identification.csv")) << mode;
  }
}

INSTANTIATE_TEST_SUITE_P(EveryOutcome, CampaignModes, ::testing::Range<std::size_t>(0, 6),
                         [](const ::testing::TestParamInfo<std::size_t>& info) {
                           return Cases()[info.param].name;
                         });

}  // namespace
}  // namespace rigloop::services
