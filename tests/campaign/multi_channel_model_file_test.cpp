// The multi-channel model.json (services/campaign/multi_channel_model_file): written and read
// back to the same text and the same G bit for bit; every malformed, NaN or wrong-version file
// refused with one line naming the problem; a model that does not fit the rig or the settings
// refused naming the first mismatch. The inputs are the fuzzer's seeds
// (fuzz/corpus/multi_channel_model_fuzz/: a state-space model with a low band, an H1 table).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/io/json_reader.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::ReadText;
using rigloop::testing::SourcePath;
using rigloop::testing::TempDir;

std::string Seed(const std::string& name) {
  return ReadText(SourcePath("fuzz/corpus/multi_channel_model_fuzz/" + name));
}

// `text` with its first `from` replaced by `to` (the test fails if there is none).
std::string Replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

bool SameBits(const std::vector<Eigen::MatrixXcd>& a, const std::vector<Eigen::MatrixXcd>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].rows() != b[i].rows() || a[i].cols() != b[i].cols() ||
        std::memcmp(a[i].data(), b[i].data(), sizeof(std::complex<double>) * a[i].size()) != 0) {
      return false;
    }
  }
  return true;
}

TEST(MultiChannelModelFile, WrittenAndReadBackIsTheSameTextAndTheSameG) {
  for (const char* name : {"model_ss", "model_frf"}) {
    const std::string text = Seed(name);
    ASSERT_FALSE(text.empty()) << name;
    const MultiChannelModel model = ParseMultiChannelModel(text, name);
    EXPECT_EQ(MultiChannelModelJson(model), text) << name;
    const MultiChannelModel again = ParseMultiChannelModel(MultiChannelModelJson(model), name);
    const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(301, 0.0, std::numbers::pi);
    EXPECT_TRUE(SameBits(model.Response()(omega), again.Response()(omega))) << name;
    EXPECT_EQ(model.controlled_units, (std::vector<std::string>{"m", "m/s^2"}));
  }
  const MultiChannelModel ss = ParseMultiChannelModel(Seed("model_ss"), "ss");
  EXPECT_EQ(ss.method, MultiChannelMethod::kSubspace);
  EXPECT_EQ(ss.low_band_decimation, 16);
  EXPECT_EQ(ss.state_space.order(), 2);
  EXPECT_FALSE(ss.Weight(0.8));  // a state-space inverse is built without a weight
  // The low band is in G: below low_band_hz / 2 it is the low model's, not the full-rate one's.
  MultiChannelModel full_only = ss;
  full_only.low_band_hz = 0.0;
  const Eigen::VectorXd low = Eigen::VectorXd::Constant(1, 2.0 * std::numbers::pi * 5.0 / 1024);
  EXPECT_GT((ss.Response()(low)[0] - full_only.Response()(low)[0]).norm(), 1e-3);
  const MultiChannelModel frf = ParseMultiChannelModel(Seed("model_frf"), "frf");
  EXPECT_EQ(frf.method, MultiChannelMethod::kFrf);
  EXPECT_EQ(frf.h1.response.size(), 4u);
  EXPECT_TRUE(frf.Weight(0.8));
}

TEST(MultiChannelModelFile, MalformedFilesAreRefusedNamingTheProblem) {
  const std::string ss = Seed("model_ss");
  const std::string frf = Seed("model_frf");
  ASSERT_FALSE(ss.empty());
  struct Case {
    const char* what;
    std::string text;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {"not JSON", "{\"schema\": ", "src: not a model.json: JSON"},
      {"an array", "[1, 2]", "src: not a model.json: expected a JSON object"},
      {"a single-channel model.json", "{\"sample_rate_hz\": 1024, \"spec\": \"arx:4,3,1\"}",
       "src: a single-channel campaign's model.json (arx:4,3,1), not a multi-channel one"},
      {"another version",
       Replaced(ss, "rigloop.multi_channel_model/1", "rigloop.multi_channel_model/2"),
       "schema 'rigloop.multi_channel_model/2': this rigloop reads rigloop.multi_channel_model/1"},
      {"no schema", Replaced(ss, "\"schema\"", "\"schemes\""), "src: no \"schema\""},
      {"unknown method", Replaced(ss, "\"method\": \"ss\"", "\"method\": \"arx\""),
       "\"method\": unknown multi-channel method 'arx'"},
      {"NaN in A (written as null)", Replaced(ss, "[0.90000000000000002", "[null"),
       "\"state_space.A\" holds a value that is not a finite number"},
      {"B of another shape", Replaced(ss, "[1,0.5],", ""),
       "do not make a model of order 2 from 2 drives to 2 controlled channels"},
      {"rows of different lengths", Replaced(ss, "[1,0.5],", "[1],"),
       "\"state_space.B\" has rows of different lengths"},
      {"no state-space model", Replaced(ss, "\"state_space\": {", "\"state_spaces\": {"),
       "no \"state_space\""},
      {"a rate of 0", Replaced(ss, "\"sample_rate_hz\": 1024", "\"sample_rate_hz\": 0"),
       "\"sample_rate_hz\" must be > 0"},
      {"a channel twice", Replaced(ss, "\"rear.drive\"]", "\"front.drive\"]"),
       "drive channel 'front.drive' named twice"},
      {"units missing", Replaced(ss, "\"controlled_units\": [\"m\",\"m/s^2\"]",
                                 "\"controlled_units\": [\"m\"]"),
       "\"controlled_units\" must give one unit per channel"},
      {"bins unevenly spaced", Replaced(frf, "[0,1,2,3]", "[0,1,2.5,3]"),
       "\"h1.frequency_hz\" is not evenly spaced from 0 Hz (bin 2)"},
      {"coherence above 1", Replaced(frf, "0.94999999999999996", "1.5"),
       "\"h1.multiple_coherence\" must lie in [0, 1]"},
      {"NaN in H1", Replaced(frf, "[0.5,0.59999999999999998", "[null,0.59999999999999998"),
       "\"h1.real\" holds a value that is not a finite number"},
      {"low band above the decimated Nyquist frequency",
       Replaced(ss, "\"low_band_hz\": 20", "\"low_band_hz\": 40"),
       "\"low_band.low_band_hz\" must lie in (0, 32 Hz)"},
      // A = [[1, 0], [-0.1, 0.8]]: a pole at z = 1, G infinite at 0 Hz.
      {"a pole on the unit circle",
       Replaced(ss, "[0.90000000000000002,0.10000000000000001]", "[1,0]"),
       "the model's G is not finite on the unit circle"},
  };
  for (const Case& c : cases) {
    try {
      (void)ParseMultiChannelModel(c.text, "src");
      ADD_FAILURE() << c.what << ": accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(c.expected), std::string::npos) << c.what << ": " << what;
      EXPECT_EQ(what.rfind("src: ", 0), 0u) << c.what << ": " << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << c.what << ": " << what;
    }
  }
}

TEST(MultiChannelModelFile, AModelThatDoesNotFitTheRigOrSettingsIsRefused) {
  const MultiChannelModel model = ParseMultiChannelModel(Seed("model_ss"), "ss");
  const std::vector<std::string> drives = {"front.drive", "rear.drive"};
  const std::vector<std::string> controlled = {"front.displacement", "body.front.acceleration"};
  const std::vector<std::string> units = {"m", "m/s^2"};
  EXPECT_NO_THROW(RequireModelFits(model, "--model F", 1024, drives, controlled, units,
                                   MultiChannelMethod::kSubspace));
  struct Case {
    const char* what;
    double rate;
    std::vector<std::string> drives, controlled, units;
    MultiChannelMethod method;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {"rate", 2048, drives, controlled, units, MultiChannelMethod::kSubspace,
       "--model F: the model ss(2, moesp) + low ss(2, /16) was identified at 1024 Hz, the rig "
       "runs at 2048 Hz"},
      {"drives", 1024, {"front.drive"}, controlled, units, MultiChannelMethod::kSubspace,
       "--model F: the model's drive channels are [front.drive, rear.drive], the campaign "
       "drives [front.drive]"},
      {"controlled order", 1024, drives, {controlled[1], controlled[0]}, units,
       MultiChannelMethod::kSubspace,
       "--model F: the model's controlled channels are [front.displacement, "
       "body.front.acceleration], the settings control [body.front.acceleration, "
       "front.displacement]"},
      {"unit", 1024, drives, controlled, {"m", "N"}, MultiChannelMethod::kSubspace,
       "controlled channel 'body.front.acceleration' is in m/s^2 in the model, the rig measures "
       "it in N"},
      {"method", 1024, drives, controlled, units, MultiChannelMethod::kFrf,
       "the model is a ss model, the settings' method is frf (give --method ss"},
  };
  for (const Case& c : cases) {
    try {
      RequireModelFits(model, "--model F", c.rate, c.drives, c.controlled, c.units, c.method);
      ADD_FAILURE() << c.what << ": accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
          << c.what << ": " << e.what();
    }
  }
}

TEST(MultiChannelModelFile, AMissingFileIsOneLineNamingIt) {
  try {
    (void)LoadMultiChannelModel("/nonexistent/model.json", "--model");
    FAIL() << "read a missing file";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--model /nonexistent/model.json: cannot read the file");
  }
}

// A --model campaign whose rig node fails before the model is taken (no OnModel: over DDS the
// plant is reached first) still states in summary.json that its model was given, and an
// identified one's that it was not.
TEST(MultiChannelModelFile, ACampaignThatFailsBeforeItsModelStatesWhetherItWasGiven) {
  const std::string root = TempDir("mc_model_given_failure");
  for (const bool given : {true, false}) {
    const std::string dir = root + (given ? "/given" : "/identified");
    std::filesystem::create_directories(dir);
    MultiChannelSummaryContext context;
    context.rig_id = "two-post";
    context.sample_rate_hz = 1024.0;
    context.drives = {"front", "rear"};
    context.model_given = given;
    MultiChannelCampaignDirectory directory(dir, context, {"body_front", "body_rear"}, nullptr);
    directory.WriteFailure("the rig node of 'two-post' was not found");
    const io::JsonValue summary = io::ParseJson(ReadText(dir + "/summary.json"));
    ASSERT_NE(summary.Find("model_given"), nullptr);
    EXPECT_EQ(summary.Find("model_given")->Bool(), given);
    EXPECT_EQ(summary.TextAt("status"), "failed");
  }
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace rigloop::services
