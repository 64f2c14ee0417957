// `rigloop identify` with the state-space and Hammerstein-Wiener specs (ss:, ssest:, hw:): the
// JSON fields of issue 7 and the one-line errors for bad specs.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace {

// Generous: the sanitized build on a loaded machine ran the 2x2 ssest:8 fit past 60 s (a fresh
// machine with four other builds, load average 8-10); the release run takes 1.5 s on this machine under load.
constexpr std::chrono::seconds kChildDeadline{300};

using rigloop::testing::DataPath;
using rigloop::testing::ProcessResult;
using rigloop::testing::RunProcess;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The "loss" of the model object whose "spec" is `spec` (the first "loss" after it).
double LossOf(const std::string& json, const std::string& spec) {
  const std::size_t at = json.find("\"spec\": \"" + spec + "\"");
  if (at == std::string::npos) return -1.0;
  std::smatch m;
  const std::string rest = json.substr(at);
  if (!std::regex_search(rest, m, std::regex("\"loss\": ([-+0-9.eE]+)"))) return -1.0;
  return std::stod(m[1]);
}

class IdentifyStateSpace : public ::testing::Test {
 protected:
  ProcessResult Run(const std::vector<std::string>& models, const std::string& json) {
    std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(), "identify", "--data",
                                     DataPath("daisy_dryer.csv"), "--estimation", "0:500",
                                     "--validation", "500:1000", "--detrend", "mean"};
    for (const std::string& m : models) {
      argv.push_back("--model");
      argv.push_back(m);
    }
    argv.push_back("--json");
    argv.push_back(json);
    return RunProcess(argv, kChildDeadline);
  }
  std::string dir_ = rigloop::testing::TempDir("identify_ss");
};

TEST_F(IdentifyStateSpace, WritesStateSpaceAndNonlinearityFields) {
  const std::string json_path = dir_ + "/out.json";
  const ProcessResult r =
      Run({"ss:4", "ssest:4", "ss:4,weighting=cva,horizon=20", "hw:2,2,3,in=sat"}, json_path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string json = ReadFile(json_path);
  for (const char* key : {"\"A\"", "\"B\"", "\"C\"", "\"D\"", "\"K\"", "\"x0\"",
                          "\"singular_values\"", "\"input_nonlinearity\"", "\"lower\"",
                          "\"upper\"", "\"aic\"", "\"wall_s\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
  const double ss_loss = LossOf(json, "ss:4");
  const double pem_loss = LossOf(json, "ssest:4");
  ASSERT_GT(ss_loss, 0.0);
  ASSERT_GT(pem_loss, 0.0);
  EXPECT_LE(pem_loss, ss_loss);
  // A is 4 x 4 as nested row arrays: four rows of four numbers.
  EXPECT_TRUE(std::regex_search(json, std::regex("\"A\": \\[\\s*\\[[^\\]]*\\],\\s*\\[")));
}

// Several inputs and outputs (CD-player arm, 2x2): fit values are arrays with one entry per
// output, ssest does not lose to N4SID, and a single-output family is refused.
TEST_F(IdentifyStateSpace, MimoFitsHaveOneEntryPerOutput) {
  const std::string json_path = dir_ + "/mimo.json";
  const std::vector<std::string> base = {
      rigloop::testing::RigloopExecutable(), "identify", "--data",
      DataPath("daisy_cd_player_arm.csv"), "--input", "u1,u2", "--output", "y1,y2",
      "--estimation", "0:1400", "--validation", "1400:2048"};
  std::vector<std::string> argv = base;
  for (const char* m : {"ss:8,horizon=15,feedthrough=1", "ssest:8,horizon=15,feedthrough=1"}) {
    argv.push_back("--model");
    argv.push_back(m);
  }
  argv.push_back("--json");
  argv.push_back(json_path);
  const ProcessResult r = RunProcess(argv, kChildDeadline);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string json = ReadFile(json_path);
  EXPECT_TRUE(std::regex_search(json, std::regex("\"simulation\": \\[\\s*[-0-9.eE]+,\\s*[-0-9.eE]+\\s*\\]")))
      << json.substr(0, 400);
  EXPECT_LE(LossOf(json, "ssest:8,horizon=15,feedthrough=1"),
            LossOf(json, "ss:8,horizon=15,feedthrough=1"));
  std::vector<std::string> bad = base;
  bad.insert(bad.end(), {"--model", "arx:2,2,1", "--json", dir_ + "/bad_mimo.json"});
  const ProcessResult rb = RunProcess(bad, kChildDeadline);
  EXPECT_EQ(rb.exit_code, 2);
  EXPECT_NE(rb.err.find("is single-output"), std::string::npos) << rb.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/bad_mimo.json"));
}

TEST_F(IdentifyStateSpace, BadSpecsGiveOneLineErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"hw:2,2,1,in=tanh", "unknown nonlinearity 'tanh'"},
      {"ss:400", "too few for order 400"},
      {"ss:3,horizon=2", "order 3 is too large for horizon 2"},
      {"ss:4,weighting=pca", "unknown subspace weighting 'pca'"},
      {"arx:2,2,1,x=1", "takes no key=value options"},
  };
  for (const auto& [spec, needle] : cases) {
    const std::string json_path = dir_ + "/bad.json";
    const ProcessResult r = Run({spec}, json_path);
    EXPECT_EQ(r.exit_code, 2) << spec;
    EXPECT_NE(r.err.find(needle), std::string::npos) << spec << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(json_path)) << spec;
  }
}

}  // namespace
