// `--resume` for the multi-channel campaign (issue 16, step 2): a campaign on the two-post road
// simulator stopped between two replays after iteration 0 and after iteration 2 (the stop
// request asked by the observer, as SIGINT does), resumed from its directory as `rigloop
// campaign --resume` does (a fresh rig, the resume point read from session_state.txt and
// identification.csv at 17 digits, the model fitted again from it), ends with the summary.json
// of an uninterrupted campaign: every field bit for bit but wall_time_s; history.csv and
// drive_final.csv byte for byte; also with learning.noise residual and learning.prior measured;
// also killed between an iteration's files and the state saved after it (no drive played twice).
// Through the executable: SIGINT, then --resume, the same.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/config/road_rig_config.hpp"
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

// The two-post rig's front and rear displacements played with road-like drives (8 s, 1.5 s at
// rest at each end, seeds 5 and 22, 20 mm / 0.3 m/s) on noise stream 999.
Eigen::MatrixXd Reference(rig_sim::RoadSimulatorRig& rig) {
  return rigloop::testing::RecordRoads(rig).Columns({"front.displacement", "rear.displacement"});
}

class MultiChannelResume : public ::testing::Test {
 protected:
  void SetUp() override {
    rig_config_ = LoadRoadRigConfig(SourcePath(kRig));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    reference_ = Reference(rig);
    fs_ = rig.sample_rate_hz();
    settings_.controlled = {"front.displacement", "rear.displacement"};
    settings_.excitation.duration_s = 10.0;
    settings_.orders = {8, 12};
    // Tolerance and stall threshold 0: four corrections, five replays after identification.
    settings_.correction.tolerance_percent = 0.0;
    settings_.correction.stall_threshold = 0.0;
    settings_.correction.max_iterations = 4;
    context_.rig_id = rig_config_.rig_id;
    context_.sample_rate_hz = fs_;
    for (const auto& d : rig.drive_channels()) context_.drives.push_back(d.name);
    context_.tolerance_percent = 0.0;
  }

  // A whole campaign in `dir` (stopped after `stop_after` >= 0, then resumed with a fresh rig
  // and directory, as a new process would); returns summary.json.
  std::string Campaign(const std::string& dir, int stop_after) {
    {
      rig_sim::RoadSimulatorRig rig(rig_config_);
      const auto [result, outcome] =
          rigloop::testing::RunInDirectory(rig, reference_, settings_, dir, context_, stop_after);
      if (stop_after < 0) {
        EXPECT_EQ(outcome, CampaignOutcome::kMaxIterations) << result.message;
        return ReadText(dir + "/summary.json");
      }
      EXPECT_EQ(outcome, CampaignOutcome::kStopped) << result.message;
      EXPECT_EQ(result.iterations.size(), static_cast<std::size_t>(stop_after + 1));
    }
    const std::optional<MultiChannelResumePoint> point =
        LoadMultiChannelResumePoint(dir, context_.drives, settings_.controlled);
    EXPECT_TRUE(point.has_value());
    if (!point) return {};
    EXPECT_EQ(point->state.history.size(), static_cast<std::size_t>(stop_after + 1));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    MultiChannelCampaignDirectory directory(dir, context_, settings_.controlled, nullptr);
    directory.ContinueFrom(*point);
    const MultiChannelCampaignResult result =
        ResumeMultiChannelCampaign(rig, *point, settings_, &directory);
    EXPECT_EQ(directory.WriteResult(result), CampaignOutcome::kMaxIterations) << result.message;
    return ReadText(dir + "/summary.json");
  }

  rig_sim::RoadSimulatorConfig rig_config_;
  Eigen::MatrixXd reference_;
  double fs_ = 0.0;
  MultiChannelCampaignSettings settings_;
  MultiChannelSummaryContext context_;
};

TEST_F(MultiChannelResume, AResumedCampaignsSummaryEqualsTheUninterruptedOneBitForBit) {
  const std::string root = rigloop::testing::TempDir("mc_resume");
  const std::string whole = Campaign(root + "/whole", -1);
  ASSERT_FALSE(whole.empty());
  ASSERT_NE(whole.find("\"iterations\""), std::string::npos);
  for (const int stop_after : {0, 2}) {
    const std::string dir = root + "/after_" + std::to_string(stop_after);
    const std::string resumed = Campaign(dir, stop_after);
    EXPECT_EQ(rigloop::testing::SummaryDifference(whole, resumed), "")
        << "resumed after iteration " << stop_after << ":\n"
        << resumed;
    for (const char* file : {"history.csv", "drive_final.csv", "iterations/004_drive.csv"}) {
      EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(dir + "/" + file))
          << file << " after " << stop_after;
    }
  }
}

// learning.noise residual and learning.prior measured (not the defaults): the residual's sums
// (session state /4: the summed response power) travel in session_state.txt and the measured
// prior is the refitted model's distance from the identification H1 again, so a campaign stopped
// after iteration 1 and resumed ends with the uninterrupted one's summary bit for bit.
TEST_F(MultiChannelResume, ResidualNoiseAndMeasuredPriorResumeBitForBit) {
  settings_.correction.learning.noise = correction::MatrixLearningNoise::kResidual;
  settings_.correction.learning.prior = correction::MatrixLearningPrior::kMeasured;
  const std::string root = rigloop::testing::TempDir("mc_resume_learning");
  const std::string whole = Campaign(root + "/whole", -1);
  ASSERT_FALSE(whole.empty());
  const std::string resumed = Campaign(root + "/after_1", 1);
  EXPECT_EQ(rigloop::testing::SummaryDifference(whole, resumed), "") << resumed;
  for (const char* file : {"history.csv", "drive_final.csv", "iterations/004_drive.csv"}) {
    EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(root + "/after_1/" + file)) << file;
  }
  // The options were in force: the state names them.
  const std::string state = ReadText(root + "/after_1/session_state.txt");
  EXPECT_NE(state.find("\noptions.learning.noise residual\n"), std::string::npos) << state;
  EXPECT_NE(state.find("\noptions.learning.prior measured\n"), std::string::npos);
}

// The drives a campaign plays, kept.
class PlayedDrives final : public rigloop::testing::ForwardingPlant {
 public:
  using ForwardingPlant::ForwardingPlant;
  std::vector<Eigen::MatrixXd> drives;

 private:
  void OnPlay(const Eigen::MatrixXd& drives_m, double) override { drives.push_back(drives_m); }
};

// Issue 17 (review), finding 1, for several channels: killed between iteration k's files and the
// state saved after it (k = 0, whose state before it is the one saved with the model, and k =
// 2), the resumed campaign adopts the replay on disk, whose drive is the state's pending one:
// no drive is played twice, and it ends with the uninterrupted campaign's summary.json bit for
// bit, history.csv and the last drive byte for byte. Before, --resume played that drive again.
TEST_F(MultiChannelResume, AKillBeforeTheStateIsSavedPlaysNoDriveTwice) {
  const std::string root = rigloop::testing::TempDir("mc_resume_killed");
  const std::string whole = Campaign(root + "/whole", -1);
  ASSERT_FALSE(whole.empty());
  for (const int kill_at : {0, 2}) {
    const std::string dir = root + "/killed_" + std::to_string(kill_at);
    std::vector<Eigen::MatrixXd> first;
    {
      rig_sim::RoadSimulatorRig rig(rig_config_);
      PlayedDrives plant(rig);
      rigloop::testing::KillInDirectory(plant, reference_, settings_, dir, context_, kill_at);
      first = plant.drives;
    }
    const std::optional<MultiChannelResumePoint> point =
        LoadMultiChannelResumePoint(dir, context_.drives, settings_.controlled);
    ASSERT_TRUE(point.has_value());
    EXPECT_EQ(point->state.history.size(), static_cast<std::size_t>(kill_at));
    EXPECT_GT(point->unsaved_response.size(), 0) << "kill at " << kill_at;
    rig_sim::RoadSimulatorRig rig(rig_config_);
    PlayedDrives plant(rig);
    MultiChannelCampaignDirectory directory(dir, context_, settings_.controlled, nullptr);
    directory.ContinueFrom(*point);
    const MultiChannelCampaignResult result =
        ResumeMultiChannelCampaign(plant, *point, settings_, &directory);
    EXPECT_EQ(directory.WriteResult(result), CampaignOutcome::kMaxIterations) << result.message;
    int twice = 0;
    for (const Eigen::MatrixXd& u : plant.drives) {
      for (const Eigen::MatrixXd& v : first) twice += u.rows() == v.rows() && u == v ? 1 : 0;
    }
    EXPECT_EQ(twice, 0) << "kill at " << kill_at;
    // The identification run and iterations 0-4, each once.
    EXPECT_EQ(first.size() + plant.drives.size(), 6u) << "kill at " << kill_at;
    EXPECT_EQ(rigloop::testing::SummaryDifference(whole, ReadText(dir + "/summary.json")), "")
        << "kill at " << kill_at;
    for (const char* file : {"history.csv", "drive_final.csv", "iterations/004_drive.csv"}) {
      EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(dir + "/" + file))
          << file << ", kill at " << kill_at;
    }
  }
}

// A recorded identification run that is not this campaign's excitation (another seed) is
// refused, naming why, before anything is played.
TEST_F(MultiChannelResume, ADifferentIdentificationRunIsRefused) {
  const std::string dir = rigloop::testing::TempDir("mc_resume_refused") + "/c";
  ASSERT_FALSE(Campaign(dir, 0).empty());
  std::optional<MultiChannelResumePoint> point =
      LoadMultiChannelResumePoint(dir, context_.drives, settings_.controlled);
  ASSERT_TRUE(point.has_value());
  MultiChannelCampaignSettings other = settings_;
  other.excitation.seed = 2;
  rig_sim::RoadSimulatorRig rig(rig_config_);
  try {
    ResumeMultiChannelCampaign(rig, *point, other, nullptr);
    FAIL() << "resumed with another excitation";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not the excitation of these settings"),
              std::string::npos)
        << e.what();
  }
}

// Through the executable: SIGINT once iteration 0 is on disk (where it stops depends on the
// machine: after iteration 0 or a later one), then `--resume DIR`; summary.json as the
// uninterrupted command's.
TEST(MultiChannelResumeCli, SigintThenResumeEqualsTheUninterruptedCampaign) {
  const std::string tmp = rigloop::testing::TempDir("mc_resume_cli");
  rig_sim::RoadSimulatorRig rig(LoadRoadRigConfig(SourcePath(kRig)));
  io::TimeHistory h;
  h.sample_rate_hz = rig.sample_rate_hz();
  h.names = {"front.displacement", "rear.displacement"};
  h.units = {"", ""};
  h.values = Reference(rig);
  io::TimeHistoryWriteOptions csv;
  csv.csv_digits = 17;
  const std::string reference = tmp + "/reference.csv";
  io::WriteTimeHistory(reference, h, csv);
  const std::string settings = rigloop::testing::WriteText(
      tmp + "/settings.yaml",
      "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 4\n"
      "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const auto campaign = [&](const std::string& dir) {
    return std::vector<std::string>{rigloop::testing::RigloopExecutable(),
                                    "campaign",
                                    "--rig",
                                    SourcePath(kRig),
                                    "--reference",
                                    reference,
                                    "--config",
                                    settings,
                                    "--out",
                                    dir};
  };
  const auto whole = rigloop::testing::RunProcess(campaign(tmp + "/whole"), std::chrono::seconds(600));
  ASSERT_EQ(whole.exit_code, 0) << whole.err;

  const std::string dir = tmp + "/stopped";
  {
    rigloop::testing::ChildProcess child(campaign(dir), "mc_resume_cli");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(400);
    while (child.Stderr().find("campaign: iteration 0:") == std::string::npos &&
           std::chrono::steady_clock::now() < deadline && child.Running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_NE(child.Stderr().find("campaign: iteration 0:"), std::string::npos) << child.Stderr();
    child.Signal(SIGINT);
    ASSERT_EQ(child.Wait(std::chrono::seconds(400)), 130) << child.Stderr();
  }
  EXPECT_NE(ReadText(dir + "/summary.json").find("--resume"), std::string::npos);
  const auto resumed = rigloop::testing::RunProcess(
      {rigloop::testing::RigloopExecutable(), "campaign", "--resume", dir},
      std::chrono::seconds(600));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming"), std::string::npos) << resumed.err;
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(tmp + "/whole/summary.json"),
                                                ReadText(dir + "/summary.json")),
            "");
  EXPECT_EQ(ReadText(tmp + "/whole/history.csv"), ReadText(dir + "/history.csv"));
  EXPECT_EQ(ReadText(tmp + "/whole/drive_final.csv"), ReadText(dir + "/drive_final.csv"));
}

}  // namespace
}  // namespace rigloop::services
