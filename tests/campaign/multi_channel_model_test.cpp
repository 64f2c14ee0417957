// A multi-channel campaign's model.json reused (issue 16: `rigloop campaign --model FILE` on a
// road simulator; services/campaign/multi_channel_model_file). On the two-post rig, front and
// rear displacements: an identified campaign writes model.json; read back, it rebuilds the same
// G bit for bit, and a campaign given it (no identification run) plays the identified
// campaign's drives bit for bit at every iteration, so it converges as that one does, one replay
// fewer (the noise streams follow the iteration index, not the replay count). The same for the
// H1 table (frf) and a state-space model with a low band. A campaign given the model, stopped
// after iteration 0 and after iteration 2 and resumed from its directory (no identification.csv:
// the model is DIR/model.json), ends with the uninterrupted one's summary.json bit for bit. A
// model of other channels is refused before anything is played. Through the executable: the
// campaign with --model, and the refusals (one line, exit 2, no directory); and the campaign
// with --model stopped by SIGINT, then `--resume DIR`, bit for bit.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <complex>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/json_reader.hpp"
#include "services/io/time_history.hpp"
#include "tests/support/forwarding_plant.hpp"
#include "tests/support/multi_channel_observer.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::SourcePath;

const std::string kRig = "config/rigs/two_post_halfcar.yaml";
const std::vector<std::string> kControlled = {"front.displacement", "rear.displacement"};

bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

// The two-post's kControlled recorded from road-like drives (RecordRoads), as a CSV at 17
// digits (the campaign reads back the very doubles): the CLI tests' reference.
std::string WriteReference(const std::string& path) {
  io::TimeHistoryWriteOptions csv;
  csv.csv_digits = 17;
  return rigloop::testing::WriteTwoPostReference(path, csv);
}

// A rig that counts what it plays.
class CountingRig final : public rigloop::testing::ForwardingPlant {
 public:
  using ForwardingPlant::ForwardingPlant;
  int plays = 0;

 private:
  void OnPlay(const Eigen::MatrixXd& /*drives*/, double /*sample_rate_hz*/) override { ++plays; }
};

struct Outcome {
  MultiChannelCampaignResult result;
  std::vector<Eigen::MatrixXd> drives;  // iteration 0, 1, ...
  int plays = 0;
  std::string summary;
};

class MultiChannelModelCampaign : public ::testing::Test {
 protected:
  void SetUp() override {
    rig_config_ = LoadRoadRigConfig(SourcePath(kRig));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    reference_ = rigloop::testing::RecordRoads(rig).Columns(kControlled);
    fs_ = rig.sample_rate_hz();
    settings_.controlled = kControlled;
    settings_.excitation.duration_s = 10.0;
    settings_.orders = {8, 12};
    // Tolerance and stall threshold 0: three corrections, four replays after identification.
    settings_.correction.tolerance_percent = 0.0;
    settings_.correction.stall_threshold = 0.0;
    settings_.correction.max_iterations = 3;
    context_.rig_id = rig_config_.rig_id;
    context_.sample_rate_hz = fs_;
    for (const auto& d : rig.drive_channels()) context_.drives.push_back(d.name);
    context_.method = settings_.method;
  }

  // A campaign in `dir`: identified (model null), or given `model`, or resumed from `dir`.
  enum class Start { kIdentify, kModel, kResume };
  Outcome Campaign(const std::string& dir, Start start, const MultiChannelModel* model = nullptr,
                   int stop_after = -1) {
    fs::create_directories(dir);
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CountingRig counting(rig);
    context_.method = settings_.method;
    MultiChannelCampaignDirectory directory(dir, context_, settings_.controlled, nullptr);
    rigloop::testing::DirectoryObserver recorder(directory, stop_after);
    Outcome out;
    if (start == Start::kResume) {
      const std::optional<MultiChannelResumePoint> point =
          LoadMultiChannelResumePoint(dir, context_.drives, settings_.controlled);
      EXPECT_TRUE(point.has_value());
      if (!point) return out;
      EXPECT_TRUE(point->model != nullptr) << "the resume point has no model";
      EXPECT_EQ(point->identification_drive_m.size(), 0);
      directory.ContinueFrom(*point);
      out.result = ResumeMultiChannelCampaign(counting, *point, settings_, &recorder);
    } else {
      directory.WriteReference(reference_);
      out.result = start == Start::kModel
                       ? RunMultiChannelCampaignWithModel(counting, reference_, fs_, *model,
                                                          settings_, &recorder)
                       : RunMultiChannelCampaign(counting, reference_, fs_, settings_, &recorder);
    }
    directory.WriteResult(out.result);
    out.drives = recorder.drives;
    out.plays = counting.plays;
    out.summary = ReadText(dir + "/summary.json");
    return out;
  }

  // An identified campaign and one given its model.json, both whole; every drive the same bit
  // for bit.
  void ExpectTheSameDrives(const std::string& root) {
    const Outcome identified = Campaign(root + "/identified", Start::kIdentify);
    const std::string file = root + "/identified/model.json";
    ASSERT_TRUE(fs::exists(file));
    const MultiChannelModel model = LoadMultiChannelModel(file, "--model");
    EXPECT_EQ(MultiChannelModelJson(model), ReadText(file));
    EXPECT_EQ(model.name, identified.result.model);
    const Outcome given = Campaign(root + "/given", Start::kModel, &model);
    EXPECT_FALSE(fs::exists(root + "/given/identification.csv"));
    EXPECT_TRUE(fs::exists(root + "/given/model_given.txt"));
    EXPECT_FALSE(fs::exists(root + "/identified/model_given.txt"));
    EXPECT_EQ(ReadText(root + "/given/model.json"), ReadText(file));
    EXPECT_TRUE(given.result.model_given);
    EXPECT_TRUE(given.result.candidates.empty());
    EXPECT_EQ(given.plays, identified.plays - 1);  // no identification run
    EXPECT_EQ(given.result.replays, identified.result.replays - 1);
    ASSERT_EQ(given.drives.size(), identified.drives.size());
    ASSERT_EQ(given.drives.size(), 4u);
    for (std::size_t i = 0; i < given.drives.size(); ++i) {
      EXPECT_TRUE(SameBits(given.drives[i], identified.drives[i])) << "iteration " << i;
    }
    // So every iteration's errors, the check and the result, bit for bit.
    const io::JsonValue a = io::ParseJson(identified.summary);
    const io::JsonValue b = io::ParseJson(given.summary);
    for (const char* key : {"iterations", "final_percent", "convergence_check", "status", "model",
                            "final_worst_percent"}) {
      ASSERT_NE(a.Find(key), nullptr) << key;
      EXPECT_EQ(rigloop::testing::SummaryDifference(*a.Find(key), *b.Find(key), key), "");
    }
    EXPECT_EQ(b.Find("model_given")->Bool(), true);
    EXPECT_EQ(a.Find("model_given")->Bool(), false);
  }

  rig_sim::RoadSimulatorConfig rig_config_;
  Eigen::MatrixXd reference_;
  double fs_ = 0.0;
  MultiChannelCampaignSettings settings_;
  MultiChannelSummaryContext context_;
};

TEST_F(MultiChannelModelCampaign, AGivenModelPlaysTheIdentifiedCampaignsDrivesBitForBit) {
  const std::string root = rigloop::testing::TempDir("mc_model_ss");
  ExpectTheSameDrives(root);
  // The rebuilt G is the G inverted, bit for bit, on a fine grid.
  const MultiChannelModel model = LoadMultiChannelModel(root + "/identified/model.json", "m");
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(2049, 0.0, std::numbers::pi);
  const auto g = model.Response()(omega);
  const auto again = ParseMultiChannelModel(MultiChannelModelJson(model), "again").Response()(omega);
  ASSERT_EQ(g.size(), again.size());
  for (std::size_t i = 0; i < g.size(); ++i) {
    ASSERT_EQ(std::memcmp(g[i].data(), again[i].data(), sizeof(std::complex<double>) * 4), 0);
  }
  // It converges as the identified campaign does (the same numbers): measured front / rear
  // 98.4 / 51.9 % at iteration 0, 6.56 / 2.81, 2.52 / 1.13, 1.15 / 0.562 % after 3 corrections
  // (drive seeds 5 and 22, ss(12) of a 10 s identification, check 0.868 at 26 Hz); held with 2x
  // margin: the worst channel 40x better than at iteration 0.
  const io::JsonValue summary = io::ParseJson(ReadText(root + "/given/summary.json"));
  const double first = summary.Find("iterations")->items().front().NumberAt("worst_percent");
  EXPECT_LT(summary.NumberAt("final_worst_percent"), first / 40.0);
  EXPECT_EQ(summary.NumberAt("replays"), 4);
}

TEST_F(MultiChannelModelCampaign, TheH1TableAndALowBandModelPlayTheSameDrivesToo) {
  settings_.method = MultiChannelMethod::kFrf;
  ExpectTheSameDrives(rigloop::testing::TempDir("mc_model_frf"));
  settings_.method = MultiChannelMethod::kSubspace;
  settings_.orders = {8};
  settings_.low_band_hz = 20.0;
  settings_.low_band_orders = {4};
  const std::string root = rigloop::testing::TempDir("mc_model_low");
  ExpectTheSameDrives(root);
  const MultiChannelModel model = LoadMultiChannelModel(root + "/identified/model.json", "m");
  EXPECT_EQ(model.low_band_decimation, 16);
  EXPECT_NE(model.name.find(" + low ss("), std::string::npos) << model.name;
}

TEST_F(MultiChannelModelCampaign, AResumedCampaignWithAGivenModelEqualsTheUninterruptedOne) {
  const std::string root = rigloop::testing::TempDir("mc_model_resume");
  const Outcome identified = Campaign(root + "/identified", Start::kIdentify);
  const MultiChannelModel model = LoadMultiChannelModel(root + "/identified/model.json", "m");
  const Outcome whole = Campaign(root + "/whole", Start::kModel, &model);
  for (const int stop_after : {0, 2}) {
    const std::string dir = root + "/after_" + std::to_string(stop_after);
    const Outcome stopped = Campaign(dir, Start::kModel, &model, stop_after);
    EXPECT_EQ(stopped.result.iterations.size(), static_cast<std::size_t>(stop_after + 1));
    const Outcome resumed = Campaign(dir, Start::kResume);
    EXPECT_EQ(resumed.plays, 3 - stop_after);  // nothing played twice, no identification
    EXPECT_EQ(rigloop::testing::SummaryDifference(whole.summary, resumed.summary), "")
        << "resumed after iteration " << stop_after << ":\n"
        << resumed.summary;
    for (const char* file : {"history.csv", "drive_final.csv", "iterations/003_drive.csv"}) {
      EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(dir + "/" + file))
          << file << " after " << stop_after;
    }
  }
}

// Every campaign writes model.json; only one started with a model resumes from it. An identified
// campaign stopped after iteration 0 whose identification.csv is gone is refused, naming it.
TEST_F(MultiChannelModelCampaign, AnIdentifiedCampaignWithoutItsIdentificationRunIsNotResumed) {
  const std::string dir = rigloop::testing::TempDir("mc_model_lost_identification") + "/c";
  const Outcome stopped = Campaign(dir, Start::kIdentify, nullptr, 0);
  ASSERT_EQ(stopped.result.iterations.size(), 1u);
  ASSERT_TRUE(fs::exists(dir + "/model.json"));
  EXPECT_FALSE(fs::exists(dir + "/model_given.txt"));
  ASSERT_TRUE(fs::remove(dir + "/identification.csv"));
  try {
    LoadMultiChannelResumePoint(dir, context_.drives, settings_.controlled);
    ADD_FAILURE() << "resumed without identification.csv";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("identification.csv"), std::string::npos) << e.what();
  }
}

TEST_F(MultiChannelModelCampaign, AModelOfOtherChannelsIsRefusedBeforeAnythingIsPlayed) {
  const std::string root = rigloop::testing::TempDir("mc_model_refused");
  settings_.correction.max_iterations = 0;
  (void)Campaign(root + "/identified", Start::kIdentify);
  const MultiChannelModel model = LoadMultiChannelModel(root + "/identified/model.json", "m");
  rig_sim::RoadSimulatorRig rig(rig_config_);
  CountingRig counting(rig);
  MultiChannelCampaignSettings other = settings_;
  other.controlled = {kControlled[1], kControlled[0]};
  const Eigen::MatrixXd swapped = reference_.rowwise().reverse();
  try {
    RunMultiChannelCampaignWithModel(counting, swapped, fs_, model, other);
    ADD_FAILURE() << "a model of other controlled channels was inverted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the given model: the model's controlled channels are "
                                         "[front.displacement, rear.displacement], the settings "
                                         "control [rear.displacement, front.displacement]"),
              std::string::npos)
        << e.what();
  }
  other = settings_;
  other.method = MultiChannelMethod::kPem;
  EXPECT_THROW(RunMultiChannelCampaignWithModel(counting, reference_, fs_, model, other),
               std::invalid_argument);
  EXPECT_EQ(counting.plays, 0);
}

// Through the executable: --model DIR/model.json of an in-process campaign on the same rig;
// summary.json says the model was given, the directory holds no identification run, and the
// errors are the identified campaign's; in processes mode (DDS domain 210) the same summary.
// Then the refusals.
TEST(MultiChannelModelCli, ACampaignWithModelAndItsRefusals) {
  const std::string tmp = rigloop::testing::TempDir("mc_model_cli");
  const std::string reference = WriteReference(tmp + "/reference.csv");
  const std::string settings = rigloop::testing::WriteText(
      tmp + "/settings.yaml",
      "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 1\n"
      "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const auto campaign = [&](const std::string& dir, std::vector<std::string> extra,
                            const std::string& config) {
    std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(),
                                     "campaign",
                                     "--rig",
                                     SourcePath(kRig),
                                     "--reference",
                                     reference,
                                     "--config",
                                     config,
                                     "--out",
                                     dir};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return rigloop::testing::RunProcess(argv, std::chrono::seconds(600));
  };
  const auto identified = campaign(tmp + "/identified", {}, settings);
  ASSERT_EQ(identified.exit_code, 0) << identified.err;
  const std::string model = tmp + "/identified/model.json";
  const auto given = campaign(tmp + "/given", {"--model", model}, settings);
  ASSERT_EQ(given.exit_code, 0) << given.err;
  EXPECT_NE(given.err.find("from --model " + model + ", no identification run"),
            std::string::npos)
      << given.err;
  EXPECT_FALSE(fs::exists(tmp + "/given/identification.csv"));
  const io::JsonValue a = io::ParseJson(ReadText(tmp + "/identified/summary.json"));
  const io::JsonValue b = io::ParseJson(ReadText(tmp + "/given/summary.json"));
  EXPECT_TRUE(b.Find("model_given")->Bool());
  EXPECT_EQ(b.NumberAt("replays"), a.NumberAt("replays") - 1);
  EXPECT_EQ(rigloop::testing::SummaryDifference(*a.Find("iterations"), *b.Find("iterations")), "");
  EXPECT_EQ(ReadText(tmp + "/identified/drive_final.csv"), ReadText(tmp + "/given/drive_final.csv"));
  // The same with the rig node as a process over DDS (loopback, domain 210): the same summary
  // but for wall_time_s, no identification run played through the node either.
  const auto processes =
      campaign(tmp + "/processes",
               {"--model", model, "--mode", "processes", "--dds-profile",
                SourcePath("config/dds/loopback.xml"), "--dds-domain", "210"},
               settings);
  ASSERT_EQ(processes.exit_code, 0) << processes.err;
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(tmp + "/given/summary.json"),
                                                ReadText(tmp + "/processes/summary.json")),
            "");
  EXPECT_FALSE(fs::exists(tmp + "/processes/identification.csv"));

  // Refused, one line and exit 2, before a directory is written.
  const std::string text = ReadText(model);
  const std::string wrong_version = rigloop::testing::WriteText(
      tmp + "/v2.json", std::string(text).replace(text.find("/1\""), 3, "/2\""));
  const std::string body = rigloop::testing::WriteText(
      tmp + "/body.yaml",
      "identification:\n  duration_s: 10\ncontrolled: [body.front.acceleration, "
      "body.rear.acceleration]\n");
  struct BadCase {
    const char* what;
    std::vector<std::string> extra;
    std::string expected;
    std::string config;
  };
  const std::vector<BadCase> cases = {
      {"missing file", {"--model", tmp + "/none.json"}, "cannot read the file", settings},
      {"wrong version", {"--model", wrong_version},
       "this rigloop reads rigloop.multi_channel_model/1", settings},
      {"other method", {"--model", model, "--method", "frf"},
       "the model is a ss model, the settings' method is frf", settings},
      {"other controlled channels", {"--model", model},
       "the model's controlled channels are [front.displacement, rear.displacement], the "
       "settings control [body.front.acceleration, body.rear.acceleration]",
       body},
      {"with --resume", {"--model", model, "--resume", tmp + "/identified"},
       "--resume DIR continues with the model DIR records: leave out --model", settings},
  };
  const auto expect_refused = [](const rigloop::testing::ProcessResult& r, const std::string& what,
                                 const std::string& expected, const std::string& dir) {
    EXPECT_EQ(r.exit_code, 2) << what << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": " << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << what << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir)) << what;
  };
  for (const BadCase& c : cases) {
    const std::string dir = tmp + "/bad_" + std::to_string(&c - cases.data());
    expect_refused(campaign(dir, c.extra, c.config), c.what, c.expected, dir);
  }
  // And a single-channel campaign (the MSP25) given a multi-channel model.json.
  const std::string msp25 = tmp + "/msp25";
  expect_refused(rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "campaign",
                                               "--mode", "in-process", "--rig",
                                               SourcePath("config/rigs/msp25_bypass_closed.yaml"),
                                               "--model", model, "--out", msp25}),
                 "single channel", "a multi-channel campaign's model.json (ss(", msp25);
}

// The resume of a --model campaign through the executable: `rigloop campaign --model M`
// stopped by SIGINT once an iteration is on disk (its progress line polled; where it stops then
// depends on the machine), continued with `--resume DIR` alone (the model from DIR/model.json,
// no identification run), ends as the uninterrupted --model command: summary.json bit for bit
// but wall_time_s, history.csv and drive_final.csv byte for byte.
TEST(MultiChannelModelCli, ACampaignWithModelStoppedBySigintResumesBitForBit) {
  const std::string tmp = rigloop::testing::TempDir("mc_model_sigint");
  const std::string reference = WriteReference(tmp + "/reference.csv");
  // The model's campaign: its identification and model only. The --model campaign: four
  // corrections and nothing that ends it early, so a stop after iteration 0 leaves some to go.
  const std::string identify = rigloop::testing::WriteText(
      tmp + "/identify.yaml",
      "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 0\n");
  const std::string settings = rigloop::testing::WriteText(
      tmp + "/settings.yaml",
      "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 4\n"
      "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const auto campaign = [&](const std::string& dir, const std::string& config,
                            const std::string& model) {
    std::vector<std::string> argv = {rigloop::testing::RigloopExecutable(),
                                     "campaign",
                                     "--rig",
                                     SourcePath(kRig),
                                     "--reference",
                                     reference,
                                     "--config",
                                     config,
                                     "--out",
                                     dir};
    if (!model.empty()) argv.insert(argv.end(), {"--model", model});
    return argv;
  };
  const auto identified =
      rigloop::testing::RunProcess(campaign(tmp + "/identified", identify, ""),
                                   std::chrono::seconds(600));
  ASSERT_EQ(identified.exit_code, 0) << identified.err;
  const std::string model = tmp + "/identified/model.json";
  const auto whole = rigloop::testing::RunProcess(campaign(tmp + "/whole", settings, model),
                                                  std::chrono::seconds(600));
  ASSERT_EQ(whole.exit_code, 0) << whole.err;

  const std::string dir = tmp + "/stopped";
  {
    rigloop::testing::ChildProcess child(campaign(dir, settings, model), "mc_model_sigint");
    ASSERT_TRUE(rigloop::testing::WaitForStderr(child, "campaign: iteration 0:",
                                                std::chrono::seconds(400)))
        << child.Stderr();
    child.Signal(SIGINT);
    ASSERT_EQ(child.Wait(std::chrono::seconds(400)), 130) << child.Stderr();
    EXPECT_NE(child.Stderr().find("continue with rigloop campaign --resume " + dir),
              std::string::npos)
        << child.Stderr();
  }
  const io::JsonValue stopped = io::ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(stopped.TextAt("status"), "stopped");
  EXPECT_TRUE(stopped.Find("model_given")->Bool());
  EXPECT_LT(stopped.Find("iterations")->items().size(), 5u) << "it was not stopped";
  EXPECT_TRUE(fs::exists(dir + "/model_given.txt"));
  const auto resumed = rigloop::testing::RunProcess(
      {rigloop::testing::RigloopExecutable(), "campaign", "--resume", dir},
      std::chrono::seconds(600));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming"), std::string::npos) << resumed.err;
  EXPECT_FALSE(fs::exists(dir + "/identification.csv"));
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(tmp + "/whole/summary.json"),
                                                ReadText(dir + "/summary.json")),
            "");
  EXPECT_EQ(ReadText(tmp + "/whole/history.csv"), ReadText(dir + "/history.csv"));
  EXPECT_EQ(ReadText(tmp + "/whole/drive_final.csv"), ReadText(dir + "/drive_final.csv"));
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace rigloop::services
