// Tests of the reference CSV reader/writer (services/campaign/reference_csv) and of the CLI's
// bad-input contract for references and `rigloop reference`: one line on stderr naming what is
// wrong, exit code 2, and nothing played (no iteration files).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "services/campaign/reference_csv.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

std::string WriteText(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

std::string ErrorOf(const std::string& path, double rate = 0.0) {
  try {
    ReadReferenceCsv(path, rate);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ReferenceCsv, RoundTripsThroughTheWriter) {
  const std::string dir = rigloop::testing::TempDir("reference_csv_roundtrip");
  Eigen::VectorXd x(5);
  x << 0.0, 1e-3, -2.5e-3, 0.0125, 0.0;
  WriteSignalCsv(dir + "/r.csv", 1024.0, {"reference"}, {&x});
  const SignalCsv csv = ReadReferenceCsv(dir + "/r.csv", 1024.0);
  EXPECT_NEAR(csv.sample_rate_hz, 1024.0, 1e-6);
  EXPECT_EQ(csv.column, "reference");
  EXPECT_TRUE(rigloop::testing::AllNearAbs(csv.values, x, 1e-14));
}

TEST(ReferenceCsv, BadFilesGiveOneLineErrorsNamingTheProblem) {
  const std::string dir = rigloop::testing::TempDir("reference_csv_bad");
  const std::string nan = WriteText(dir, "nan.csv", "t,reference\n0,0\n0.0009765625,nan\n0.001953125,0\n");
  EXPECT_NE(ErrorOf(nan).find("line 3: reference is not a finite number"), std::string::npos)
      << ErrorOf(nan);
  const std::string empty = WriteText(dir, "empty.csv", "t,reference\n");
  EXPECT_NE(ErrorOf(empty).find("no data rows"), std::string::npos) << ErrorOf(empty);
  const std::string rate = WriteText(dir, "rate.csv", "t,reference\n0,0\n0.002,0.001\n0.004,0\n");
  EXPECT_NE(ErrorOf(rate, 1024.0).find("sample rate 500 Hz differs from the rig's 1024 Hz"),
            std::string::npos)
      << ErrorOf(rate, 1024.0);
  const std::string header = WriteText(dir, "header.csv", "time,reference\n0,0\n1,0\n");
  EXPECT_NE(ErrorOf(header).find("first column must be 't'"), std::string::npos);
  const std::string uneven = WriteText(dir, "uneven.csv", "t,reference\n0,0\n1,0\n3,0\n4,0\n");
  EXPECT_NE(ErrorOf(uneven).find("not uniformly sampled"), std::string::npos);
  const std::string columns = WriteText(dir, "columns.csv", "t,a,b\n0,0,0\n1,0,0\n");
  EXPECT_NE(ErrorOf(columns).find("expected 2 columns"), std::string::npos);
  EXPECT_NE(ErrorOf(dir + "/missing.csv").find("cannot open"), std::string::npos);
  for (const std::string& path : {nan, empty, header, uneven, columns}) {
    const std::string message = ErrorOf(path);
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find(path), std::string::npos) << "must name the file: " << message;
  }
}

// The CLI: a bad reference is refused before anything is played.
TEST(CampaignCli, ABadReferenceIsOneLineExitTwoAndNothingPlayed) {
  const std::string dir = rigloop::testing::TempDir("campaign_cli_bad_reference");
  const std::string bad[] = {
      WriteText(dir, "nan.csv", "t,reference\n0,0\n0.0009765625,nan\n0.001953125,0\n"),
      WriteText(dir, "rate.csv", "t,reference\n0,0\n0.002,0.001\n0.004,0\n"),
      WriteText(dir, "empty.csv", "t,reference\n"),
  };
  int n = 0;
  for (const std::string& reference : bad) {
    const std::string out = dir + "/out" + std::to_string(n++);
    const auto result = rigloop::testing::RunProcess(
        {rigloop::testing::RigloopExecutable(), "campaign", "--mode", "in-process", "--reference",
         reference, "--out", out});
    EXPECT_EQ(result.exit_code, 2) << result.err;
    EXPECT_NE(result.err.find(reference), std::string::npos) << result.err;
    EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
    EXPECT_FALSE(std::filesystem::exists(out + "/iterations")) << "something was played";
    EXPECT_FALSE(std::filesystem::exists(out + "/identification.csv"));
  }
}

// A resume given another reference than the one its session state records is refused before
// anything is written: DIR/reference.csv (what the report shows) was written over with the
// wrong reference first, and campaign.yaml and rig.yaml written again, before the refusal.
TEST(CampaignCli, ResumeWithAnotherReferenceIsRefusedBeforeDirIsTouched) {
  const std::string dir = rigloop::testing::TempDir("campaign_cli_resume_reference");
  const std::string campaign = dir + "/c";
  std::filesystem::create_directories(campaign);
  const auto reference = [&](const std::string& seed) {
    const std::string path = dir + "/road_" + seed + ".csv";
    const auto made = rigloop::testing::RunProcess(
        {rigloop::testing::RigloopExecutable(), "reference", "--kind", "road", "--duration", "10",
         "--rate", "1024", "--seed", seed, "--out", path});
    EXPECT_EQ(made.exit_code, 0) << made.err;
    return path;
  };
  const std::string recorded = reference("3");
  const std::string other = reference("4");
  std::ifstream closed(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  std::stringstream rig;
  rig << closed.rdbuf();
  WriteText(campaign, "campaign.yaml",
            "candidates: [\"arx:4,3,1\"]\nidentification:\n  duration_s: 8\ncorrection:\n"
            "  max_iterations: 1\n");
  WriteText(campaign, "rig.yaml", rig.str());
  WriteText(campaign, "reference.csv", "the campaign's reference\n");
  correction::SessionState state;
  state.reference_m = ReadReferenceCsv(recorded).values;
  WriteText(campaign, "session_state.txt", correction::SerializeSessionState(state));
  const auto files = [&] {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& entry : std::filesystem::directory_iterator(campaign)) {
      // The locks' files (.lock, .front_end.lock) are not the campaign's.
      if (entry.path().filename().string().front() == '.') continue;
      std::ifstream in(entry.path());
      std::stringstream text;
      text << in.rdbuf();
      out.emplace_back(entry.path().filename().string(), text.str());
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  const auto before = files();
  const auto r = rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "campaign",
                                               "--mode", "in-process", "--resume", campaign,
                                               "--reference", other});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("the reference differs from the interrupted campaign's"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(files() == before) << "the campaign directory was written";
  EXPECT_FALSE(std::filesystem::exists(campaign + "/identification.csv")) << "something ran";
}

// Issue "Reliability", finding 6: a reference of 5 samples, an all-zero reference and a bad
// candidate spec were refused only after the 30 s identification replay (and a bad spec ended
// "failed", exit 1, in processes mode). Now exit 2 in both modes before a node starts.
TEST(CampaignCli, ReferencesAndSpecsThatCannotWorkAreRefusedBeforeTheReplay) {
  const std::string dir = rigloop::testing::TempDir("campaign_cli_refused_up_front");
  std::ostringstream five_text, zero_text;
  five_text << "t,reference\n";
  zero_text << "t,reference\n";
  five_text.precision(12);
  zero_text.precision(12);
  for (int k = 0; k < 5; ++k) five_text << k / 1024.0 << ",0.001\n";
  for (int k = 0; k < 4096; ++k) zero_text << k / 1024.0 << ",0\n";
  const std::string five = five_text.str(), zero = zero_text.str();
  const std::string bom = "\xEF\xBB\xBF" + zero;
  const std::string settings = WriteText(dir, "bad_spec.yaml", "candidates: [\"arx:4,3\"]\n");
  struct Case {
    std::string name;
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {"five", {"--reference", WriteText(dir, "five.csv", five)}, "do not hold the two 1 s tapers"},
      {"zero", {"--reference", WriteText(dir, "zero.csv", zero)}, "it is zero over the evaluation"},
      {"bom", {"--reference", WriteText(dir, "bom.csv", bom)}, "byte-order mark"},
      {"spec", {"--config", settings}, "candidates: model spec 'arx:4,3' needs 3 orders"},
      // The registry's own checks, as `rigloop identify` makes them (issue "One way in"): an
      // option of a family the campaign's old parser did not know, and orders the
      // identification run (30 s at 1024 Hz, half for estimation) cannot support.
      {"option",
       {"--config", WriteText(dir, "option.yaml", "candidates: [\"ss:4,horizon=x\"]\n")},
       "model spec 'ss:4,horizon=x': horizon=x is not a non-negative integer"},
      {"too_large",
       {"--config", WriteText(dir, "too_large.yaml", "candidates: [\"oe:8000,8000,1\"]\n")},
       "candidates: model 'oe:8000,8000,1': model orders"},
  };
  for (const std::string mode : {"in-process", "processes"}) {
    for (const Case& c : cases) {
      const std::string out = dir + "/" + mode + "_" + c.name;
      std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(), "campaign",
                                       "--mode", mode, "--out", out, "--dds-domain", "73"};
      argv.insert(argv.end(), c.args.begin(), c.args.end());
      const auto result = rigloop::testing::RunProcess(argv);
      EXPECT_EQ(result.exit_code, 2) << mode << " " << c.name << ": " << result.err;
      EXPECT_NE(result.err.find(c.expect), std::string::npos) << mode << " " << c.name << ": "
                                                              << result.err;
      EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
      EXPECT_FALSE(std::filesystem::exists(out + "/identification.csv")) << "something was played";
      EXPECT_FALSE(std::filesystem::exists(out + "/logs")) << "a node was started";
    }
  }
}

// Issue "Safety first", finding 6: --resume DIR --rig OTHER.yaml played the campaign's drives on
// another rig, and --resume DIR --tolerance 5 ran with the old settings but rewrote campaign.yaml.
// A resumed campaign takes both from DIR and refuses a difference, naming it, before anything.
TEST(CampaignCli, ResumeRefusesAnotherRigOrChangedSettingsAndKeepsCampaignYaml) {
  const std::string dir = rigloop::testing::TempDir("campaign_cli_resume_refusals");
  const std::string campaign = dir + "/c";
  std::filesystem::create_directories(campaign);
  std::ifstream defaults(rigloop::testing::SourcePath("config/campaigns/default.yaml"));
  std::stringstream settings;
  settings << defaults.rdbuf();
  WriteText(campaign, "campaign.yaml", settings.str());
  std::ifstream closed(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  std::stringstream rig;
  rig << closed.rdbuf();
  WriteText(campaign, "rig.yaml", rig.str());
  const auto resume = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(), "campaign", "--mode",
                                     "in-process", "--resume", campaign};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return rigloop::testing::RunProcess(argv);
  };
  const auto other_rig =
      resume({"--rig", rigloop::testing::SourcePath("config/rigs/msp25_bypass_open.yaml")});
  EXPECT_EQ(other_rig.exit_code, 2) << other_rig.err;
  EXPECT_NE(other_rig.err.find("the rig differs"), std::string::npos) << other_rig.err;
  EXPECT_NE(other_rig.err.find("bypass.open is false in one and true in the other"),
            std::string::npos)
      << other_rig.err;
  const auto other_id = resume({"--rig-id", "bench-9"});
  EXPECT_EQ(other_id.exit_code, 2) << other_id.err;
  EXPECT_NE(other_id.err.find("rig_id"), std::string::npos) << other_id.err;
  const auto tolerance = resume({"--tolerance", "5", "--max-iterations", "1"});
  EXPECT_EQ(tolerance.exit_code, 2) << tolerance.err;
  EXPECT_NE(tolerance.err.find("correction."), std::string::npos) << tolerance.err;
  EXPECT_NE(tolerance.err.find("here but"), std::string::npos) << tolerance.err;
  for (const auto* r : {&other_rig, &other_id, &tolerance}) {
    EXPECT_EQ(std::count(r->err.begin(), r->err.end(), '\n'), 1) << r->err;
  }
  std::ifstream kept(campaign + "/campaign.yaml");
  std::stringstream now;
  now << kept.rdbuf();
  EXPECT_EQ(now.str(), settings.str()) << "campaign.yaml was rewritten";
  EXPECT_FALSE(std::filesystem::exists(campaign + "/identification.csv")) << "something ran";
}

// Issue "Reliability", finding 6: --tolerance -1 / nan and --max-iterations -5 ran with the
// defaults and exited 0. Refused up front, exit 2, before anything is played.
TEST(CampaignCli, NegativeOrNanToleranceAndNegativeIterationsAreRefused) {
  const std::string dir = rigloop::testing::TempDir("campaign_cli_bad_numbers");
  int n = 0;
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--tolerance", "-1"}, {"--tolerance", "nan"},
        {"--max-iterations", "-5"}}) {
    const std::string out = dir + "/out" + std::to_string(n++);
    std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(), "campaign", "--mode",
                                     "in-process", "--out", out};
    argv.insert(argv.end(), bad.begin(), bad.end());
    const auto result = rigloop::testing::RunProcess(argv);
    EXPECT_EQ(result.exit_code, 2) << bad[0] << " " << bad[1] << ": " << result.err;
    EXPECT_NE(result.err.find(bad[0]), std::string::npos) << result.err;
    EXPECT_FALSE(std::filesystem::exists(out + "/identification.csv")) << "something was played";
  }
}

TEST(ReferenceCli, WritesAProfileWithinTheLimitsAndRefusesBadOptions) {
  const std::string dir = rigloop::testing::TempDir("reference_cli");
  const std::string out = dir + "/road.csv";
  auto ok = rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "reference",
                                          "--kind", "road", "--duration", "10", "--rate", "1024",
                                          "--seed", "3", "--out", out});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const SignalCsv csv = ReadReferenceCsv(out, 1024.0);
  EXPECT_EQ(csv.values.size(), 10240);
  EXPECT_LE(csv.values.cwiseAbs().maxCoeff(), 0.05 + 1e-9);
  auto bad_kind = rigloop::testing::RunProcess(
      {rigloop::testing::RigloopExecutable(), "reference", "--kind", "bump", "--out", out});
  EXPECT_EQ(bad_kind.exit_code, 2);
  EXPECT_NE(bad_kind.err.find("unknown reference kind 'bump'"), std::string::npos) << bad_kind.err;
  auto too_fast = rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "reference",
                                                "--peak-velocity", "3", "--out", out});
  EXPECT_EQ(too_fast.exit_code, 2);
  EXPECT_NE(too_fast.err.find("velocity"), std::string::npos) << too_fast.err;
}

// The bundled reference is the command's output for its documented arguments.
TEST(ReferenceCli, TheBundledProfileIsReproducedByItsCommand) {
  const std::string out = rigloop::testing::TempDir("reference_cli_bundled") + "/road.csv";
  auto run = rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "reference",
                                           "--kind", "road", "--duration", "60", "--rate", "1024",
                                           "--seed", "1", "--out", out});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const SignalCsv made = ReadReferenceCsv(out, 1024.0);
  const SignalCsv bundled = ReadReferenceCsv(
      rigloop::testing::SourcePath("config/references/road_profile_60s.csv"), 1024.0);
  // The bundled file was written with 12 significant digits (every campaign result in the docs
  // is on it, so it stays as it is); the command now writes 17: equal to half a unit of the 12th.
  EXPECT_TRUE(rigloop::testing::AllNearRel(made.values, bundled.values, 5e-12, 1e-15));
}

}  // namespace
}  // namespace rigloop::services
