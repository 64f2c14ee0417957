// `rigloop campaign --model FILE` (issue 15, part 2): a campaign inverts an earlier campaign's
// model.json instead of identifying one, with no identification replay, in both modes with the
// same summary; a bad file is one line, exit 2, before anything is played; a model from another
// rig config runs. And the noise floor (part 3): every summary.json has it from the rig's own
// transducer (rig YAML), or from the setting, with its ratio. Real rigloop processes, the
// simulated MSP25; DDS domains 110 and 111 belong to this file.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/campaign/reference_csv.hpp"
#include "services/io/json_reader.hpp"
#include "tests/support/process.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {
namespace {

namespace fs = std::filesystem;
using services::io::JsonValue;
using services::io::ParseJson;

class CampaignModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new std::string(TempDir("campaign_model"));
    // 20 s of the bundled road keep the replays short.
    const services::SignalCsv road =
        services::ReadReferenceCsv(SourcePath("config/references/road_profile_60s.csv"));
    const Eigen::VectorXd head = road.values.head(20 * 1024);
    services::WriteSignalCsv(*root_ + "/road20.csv", road.sample_rate_hz, {"reference"}, {&head});
    // The earlier campaign whose model is reused: identification and u_0 only.
    first_ = new ProcessResult(RunProcess(
        Campaign({"--mode", "in-process", "--out", *root_ + "/first", "--max-iterations", "0"}),
        std::chrono::seconds(600)));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete first_;
  }

  static std::vector<std::string> Campaign(std::vector<std::string> args) {
    std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--reference",
                                     *root_ + "/road20.csv"};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  }
  static std::string Model() { return *root_ + "/first/model.json"; }

  static std::string* root_;
  static ProcessResult* first_;
};
std::string* CampaignModel::root_ = nullptr;
ProcessResult* CampaignModel::first_ = nullptr;

TEST_F(CampaignModel, ReusesAnEarlierModelWithoutAnIdentificationReplayInBothModes) {
  ASSERT_EQ(first_->exit_code, 0) << first_->err;
  const JsonValue first = ParseJson(ReadText(*root_ + "/first/summary.json"));
  const JsonValue model = ParseJson(ReadText(Model()));
  EXPECT_EQ(model.NumberAt("sample_rate_hz"), 1024.0);
  EXPECT_EQ(model.TextAt("spec"), first.Find("model")->TextAt("spec"));

  const std::string in_process = *root_ + "/in_process";
  const ProcessResult a = RunProcess(
      Campaign({"--mode", "in-process", "--model", Model(), "--out", in_process, "--max-iterations", "2"}),
      std::chrono::seconds(600));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const std::string processes = *root_ + "/processes";
  const ProcessResult b = RunProcess(
      Campaign({"--mode", "processes", "--model", Model(), "--out", processes, "--max-iterations",
                "2", "--dds-domain", "110"}),
      std::chrono::seconds(600));
  ASSERT_EQ(b.exit_code, 0) << b.err;

  const std::string summary = ReadText(in_process + "/summary.json");
  const JsonValue s = ParseJson(summary);
  // No identification replay: every replay is an iteration but the one around the trajectory
  // (after iteration 0), and no identification run is kept.
  EXPECT_EQ(s.NumberAt("replays"), static_cast<double>(s.Find("iterations")->items().size()) + 1);
  EXPECT_FALSE(fs::exists(in_process + "/identification.csv"));
  EXPECT_EQ(s.Find("model")->TextAt("spec"), model.TextAt("spec"));
  EXPECT_TRUE(s.Find("candidates")->items().empty());
  // The same model as the first campaign's, so its u_0 is the first campaign's u_0 (other noise
  // streams: replay 0 is iteration 0 here, so not bit for bit), and the drive improves from it.
  const double first_u0 = first.Find("iterations")->items()[0].NumberAt("rel_rms_error_percent");
  const double u0 = s.Find("iterations")->items()[0].NumberAt("rel_rms_error_percent");
  EXPECT_NEAR(u0, first_u0, 0.02 * first_u0);
  EXPECT_LT(s.NumberAt("final_rel_rms_error_percent"), 0.2 * u0);
  EXPECT_NE(a.out.find("noise floor: "), std::string::npos) << a.out;
  // Both modes give the same summary (but wall times).
  EXPECT_EQ(SummaryDifference(summary, ReadText(processes + "/summary.json")), "");
  EXPECT_FALSE(fs::exists(processes + "/identification.csv"));
}

TEST_F(CampaignModel, ABadModelFileIsOneLineExitTwoAndNothingIsPlayed) {
  ASSERT_EQ(first_->exit_code, 0) << first_->err;
  std::string text = ReadText(Model());
  const std::string rate = "\"sample_rate_hz\":1024";
  ASSERT_NE(text.find(rate), std::string::npos) << text;
  const std::string other_rate = WriteText(*root_ + "/rate.json", std::string(text).replace(text.find(rate), rate.size(), "\"sample_rate_hz\":2048"));
  const std::string malformed = WriteText(*root_ + "/malformed.json", text.substr(0, text.size() / 2));
  const std::string frf = WriteText(*root_ + "/frf.json", "{\"sample_rate_hz\":1024,\"spec\":\"frf\"}");
  const std::string no_rate = WriteText(
      *root_ + "/old.json", "{" + text.substr(text.find(rate) + rate.size() + 1));
  const struct {
    std::string file;
    std::string message;
  } cases[] = {
      {*root_ + "/missing.json", "cannot read the file"},
      {malformed, "not a model.json"},
      {other_rate, "was fitted at 2048 Hz, the rig runs at 1024 Hz"},
      {frf, "holds an H1 summary, no model to invert"},
      {no_rate, "no \"sample_rate_hz\""},
  };
  int n = 0;
  for (const auto& c : cases) {
    for (const char* mode : {"in-process", "processes"}) {
      const std::string out = *root_ + "/bad" + std::to_string(n++);
      const ProcessResult r = RunProcess(
          Campaign({"--mode", mode, "--model", c.file, "--out", out, "--dds-domain", "111"}));
      EXPECT_EQ(r.exit_code, 2) << mode << " " << c.file << ": " << r.err;
      EXPECT_NE(r.err.find("rigloop: error: --model " + c.file + ": "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
      EXPECT_FALSE(fs::exists(out)) << "something was written for " << c.file;
    }
  }
  // --model with --resume (the directory has its own model) is a usage error too.
  const ProcessResult r = RunProcess(Campaign({"--resume", *root_ + "/first", "--model", Model()}));
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

// The closed-bypass model on the open-bypass rig (the lead's convergence work makes it recover;
// here it must run: iterations recorded, an outcome that is not "failed").
TEST_F(CampaignModel, AModelFromAnotherRigConfigRuns) {
  ASSERT_EQ(first_->exit_code, 0) << first_->err;
  const std::string dir = *root_ + "/cross";
  const ProcessResult r = RunProcess(
      Campaign({"--mode", "in-process", "--model", Model(), "--rig",
                SourcePath("config/rigs/msp25_bypass_open.yaml"), "--out", dir, "--max-iterations", "3"}),
      std::chrono::seconds(600));
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.exit_code << " " << r.err;
  const JsonValue s = ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_NE(s.TextAt("status"), "failed") << s.TextAt("message");
  EXPECT_GE(s.Find("iterations")->items().size(), 2u);
  std::printf("closed-bypass model on the open rig: %s, e_rel by iteration:",
              s.TextAt("status").c_str());
  for (const JsonValue& it : s.Find("iterations")->items()) {
    std::printf(" %.4g%s", it.NumberAt("rel_rms_error_percent"),
                it.Find("rolled_back")->Bool() ? " (rolled back)" : "");
  }
  std::printf("\n");
}

// The noise floor from the rig YAML: sqrt(sigma^2 + q^2 / 12) of the displacement transducer
// over rms(r) on the evaluation window (docs/correction.md, "Noise floor"), computed here from
// the bundled rig's numbers; the setting, when given, wins.
TEST_F(CampaignModel, TheNoiseFloorComesFromTheRigsTransducerOrTheSetting) {
  ASSERT_EQ(first_->exit_code, 0) << first_->err;
  const JsonValue s = ParseJson(ReadText(*root_ + "/first/summary.json"));
  const services::SignalCsv r = services::ReadReferenceCsv(*root_ + "/road20.csv");
  const Eigen::Index taper = 1024;  // correction.safety.taper_s = 1 s at 1024 Hz
  const Eigen::VectorXd window = r.values.segment(taper, r.values.size() - 2 * taper);
  const double q = 2.0 * 0.125 / 65536.0;  // transducers.displacement: range 0.125 m, 16 bits
  const double noise = std::sqrt(2e-6 * 2e-6 + q * q / 12.0);  // noise_std 2 um
  const double floor = 100.0 * noise / (window.norm() / std::sqrt(static_cast<double>(window.size())));
  EXPECT_EQ(s.TextAt("noise_floor_source"), "rig");
  EXPECT_NEAR(s.NumberAt("noise_floor_percent"), floor, 1e-9 * floor);
  EXPECT_NEAR(s.NumberAt("noise_floor_ratio"),
              s.NumberAt("final_rel_rms_error_percent") / s.NumberAt("noise_floor_percent"), 1e-12);
  EXPECT_NE(first_->out.find("noise floor: "), std::string::npos) << first_->out;
  EXPECT_NE(first_->out.find("x the floor"), std::string::npos) << first_->out;

  const std::string config = WriteText(
      *root_ + "/noise.yaml", "measurement_noise_rms_m: 5.0e-6\ncorrection:\n  max_iterations: 0\n");
  const std::string dir = *root_ + "/setting";
  const ProcessResult given = RunProcess(
      Campaign({"--mode", "in-process", "--config", config, "--model", Model(), "--out", dir}),
      std::chrono::seconds(600));
  ASSERT_EQ(given.exit_code, 0) << given.err;
  const JsonValue g = ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(g.TextAt("noise_floor_source"), "setting");
  EXPECT_NEAR(g.NumberAt("noise_floor_percent"), floor * 5e-6 / noise, 1e-9 * floor);
}

}  // namespace
}  // namespace rigloop::testing
