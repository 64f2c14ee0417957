// `--resume` gives the result of an uninterrupted run exactly (issue 15, part 5: a run resumed
// after iteration 0 ended at 0.0738 % instead of 0.0746 %). The cause was the rounding of the
// saved identification run: identification.csv held 12 significant digits, so the model fitted
// again on resume was not the model of the run, and every later drive differed a little; and
// the summary's fatigue comparison was null after a resume (the best response was not read
// back). Here an in-process campaign on the simulated MSP25 is stopped between two replays
// (RequestStop, as SIGINT does) after iteration 0 and after iteration 2, resumed from its
// directory as `rigloop campaign --resume` does, and its summary.json is compared with an
// uninterrupted campaign's: every field bit for bit but the wall times. Also killed between an
// iteration's files and its session state (a SIGKILL there): the resume plays no drive twice.
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/model_file.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/stop_signal.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::ReadText;
using rigloop::testing::SourcePath;

// Where StopAfter asks the campaign to stop.
enum class StopAt {
  kIteration,      // once iteration `stop_after` is recorded
  kTrajectoryFit,  // when the replay around the trajectory is recorded: in the model's fit
  // Killed (SIGKILL) between iteration `stop_after`'s files and its session_state.txt: the
  // directory writes everything, then the state file is rolled back to its content before and
  // the campaign ends at once (an exception: nothing more of the process would run).
  kKilledBeforeTheState,
};

// The exception of StopAt::kKilledBeforeTheState.
struct Killed : std::runtime_error {
  Killed() : std::runtime_error("killed (the test's SIGKILL)") {}
};

// Writes the directory and asks the campaign to stop (RequestStop, as SIGINT does) at `at`, or
// kills it there.
class StopAfter final : public CampaignObserver {
 public:
  StopAfter(CampaignDirectory& directory, int stop_after, StopAt at = StopAt::kIteration)
      : directory_(directory), stop_after_(stop_after), at_(at) {}
  void OnIdentificationRun(const Eigen::VectorXd& u, const Eigen::VectorXd& y) override {
    directory_.OnIdentificationRun(u, y);
  }
  void OnTrajectoryRun(const Eigen::VectorXd& e, const Eigen::VectorXd& dy) override {
    directory_.OnTrajectoryRun(e, dy);
    if (at_ == StopAt::kTrajectoryFit) RequestStop();
  }
  void OnModel(const CampaignResult& partial) override { directory_.OnModel(partial); }
  void OnBandChoice(const std::string& band_choice) override {
    directory_.OnBandChoice(band_choice);
  }
  void OnIteration(const correction::PendingDrive& drive, const Eigen::VectorXd& response_m,
                   const correction::IterationRecord& record,
                   const correction::SessionState& state) override {
    const std::string file = directory_.dir() + "/session_state.txt";
    const bool killed = at_ == StopAt::kKilledBeforeTheState && record.index == stop_after_;
    const std::string before = killed ? ReadText(file) : std::string();
    directory_.OnIteration(drive, response_m, record, state);
    if (at_ == StopAt::kIteration && record.index == stop_after_) RequestStop();
    if (!killed) return;
    rigloop::testing::WriteText(file, before);
    throw Killed();
  }

 private:
  CampaignDirectory& directory_;
  int stop_after_;
  StopAt at_;
};

// A rig port that keeps every drive it forwards (the drives a campaign played).
class PlayedDrives final : public RigPort {
 public:
  explicit PlayedDrives(RigPort& rig) : rig_(rig) {}
  const RigInfoRecord& info() const override { return rig_.info(); }
  ResponseRecord Play(const DriveRecord& drive) override {
    drives.push_back(drive.drive_m);
    return rig_.Play(drive);
  }
  std::vector<Eigen::VectorXd> drives;

 private:
  RigPort& rig_;
};

class CampaignResume : public ::testing::Test {
 protected:
  void SetUp() override {
    ResetStop();
    // 20 s of the bundled road (its first 20 s) keep each replay short; tolerance 0 and four
    // corrections make five replays after the identification run, whatever the errors.
    const SignalCsv road = ReadReferenceCsv(SourcePath("config/references/road_profile_60s.csv"));
    reference_ = road.values.head(20 * 1024);
    fs_ = road.sample_rate_hz;
    settings_ = ParseCampaignSettings(ReadText(SourcePath("config/campaigns/default.yaml")),
                                      "default.yaml");
    settings_.correction.tolerance_percent = 0.0;
    settings_.correction.max_iterations = 4;
    settings_.campaign_id = "resume-test";
    rig_ = LoadRigConfig(SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  }
  void TearDown() override { ResetStop(); }

  // A whole campaign in `dir` (stopped after `stop_after` >= 0, or in the fit around the
  // trajectory, or killed before iteration `stop_after`'s state, then resumed with a fresh rig,
  // identifier and runner, as a new process would); returns summary.json. The identifier reads
  // the stop flag inside its fits, as a command's. The drives each run played are kept in
  // first_drives_ and resumed_drives_; half_written_ removes the killed iteration's response.
  std::string Campaign(const std::string& dir, int stop_after, const SavedModel* model = nullptr,
                       StopAt at = StopAt::kIteration) {
    const bool killed = at == StopAt::kKilledBeforeTheState;
    int stopped_replays = 0;
    {
      rig_sim::Msp25Rig rig(rig_);
      PlantRigPort plant(rig, "msp25-sim");
      PlayedDrives port(plant);
      LocalIdentifier identifier(StopRequestFlag());
      CampaignRunner runner(port, identifier, settings_);
      if (model != nullptr) runner.UseModel(*model);
      CampaignDirectory directory(dir, fs_, nullptr);
      StopAfter observer(directory, stop_after, at);
      const CampaignResult result = runner.Run(reference_, &observer);
      first_drives_ = port.drives;
      if (killed) {
        // Nothing more of a killed process runs: no summary.json.
        EXPECT_EQ(result.outcome, CampaignOutcome::kFailed) << result.message;
      } else {
        directory.WriteResult(result);
        if (stop_after < 0) {
          EXPECT_EQ(result.outcome, CampaignOutcome::kMaxIterations) << result.message;
          return ReadText(dir + "/summary.json");
        }
        EXPECT_EQ(result.outcome, CampaignOutcome::kStopped) << result.message;
        EXPECT_EQ(result.iterations.size(), static_cast<std::size_t>(stop_after + 1));
        stopped_replays = result.replays;
      }
    }
    ResetStop();
    char response[48];
    std::snprintf(response, sizeof response, "/iterations/%03d_response.csv", stop_after);
    if (killed && half_written_) {
      EXPECT_TRUE(std::filesystem::remove(dir + response));
    }
    const std::optional<ResumePoint> point = LoadResumePoint(dir);
    EXPECT_TRUE(point.has_value());
    if (!point) return {};
    EXPECT_EQ(point->model.has_value(), model != nullptr);
    if (killed) {
      EXPECT_EQ(point->state.history.size(), static_cast<std::size_t>(stop_after));
      EXPECT_EQ(point->unsaved_response_m.size() > 0, !half_written_);
    } else {
      // What the directory records as played is what was played (the count the corrector
      // node's progress starts from on resume: it once left out the replay after iteration 0).
      EXPECT_EQ(RecordedReplays(*point), stopped_replays);
    }
    rig_sim::Msp25Rig rig(rig_);
    PlantRigPort plant(rig, "msp25-sim");
    PlayedDrives port(plant);
    LocalIdentifier identifier;
    CampaignRunner runner(port, identifier, settings_);
    CampaignDirectory directory(dir, fs_, nullptr);
    const CampaignResult result = runner.Resume(reference_, *point, &directory);
    EXPECT_EQ(result.outcome, CampaignOutcome::kMaxIterations) << result.message;
    directory.WriteResult(result);
    resumed_drives_ = port.drives;
    return ReadText(dir + "/summary.json");
  }

  // How many drives the resumed campaign played that the first run had played (bit for bit).
  int PlayedTwice() const {
    int twice = 0;
    for (const Eigen::VectorXd& u : resumed_drives_) {
      for (const Eigen::VectorXd& v : first_drives_) twice += u.size() == v.size() && u == v;
    }
    return twice;
  }

  // The model.json of an earlier campaign in `dir` (its identification and u_0 only), as
  // --model takes it.
  SavedModel EarlierModel(const std::string& dir) {
    const int iterations = settings_.correction.max_iterations;
    settings_.correction.max_iterations = 0;
    EXPECT_FALSE(Campaign(dir, -1).empty());
    settings_.correction.max_iterations = iterations;
    return LoadSavedModel(dir + "/model.json", fs_);
  }

  // Stopped after iteration 0 and after iteration 2 (in root/after_0 and root/after_2) and
  // resumed, the campaign's summary equals `uninterrupted` field by field.
  void ExpectResumesEqual(const std::string& root, const std::string& uninterrupted) {
    for (const int stop_after : {0, 2}) {
      const std::string resumed = Campaign(root + "/after_" + std::to_string(stop_after), stop_after);
      EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, resumed), "")
          << "resumed after iteration " << stop_after << ":\n"
          << resumed;
    }
  }

  Eigen::VectorXd reference_;
  double fs_ = 0.0;
  CampaignSettings settings_;
  rig_sim::Msp25Config rig_;
  std::vector<Eigen::VectorXd> first_drives_, resumed_drives_;
  bool half_written_ = false;
};

TEST_F(CampaignResume, AResumedCampaignsSummaryEqualsTheUninterruptedOneBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume");
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  // The summary has something to compare: the fatigue ratios are there, not null.
  ASSERT_NE(uninterrupted.find("\"damage_ratio\""), std::string::npos) << uninterrupted;
  // What identification.trajectory chose and why, as band_choice: the resumed summaries must
  // state the same line (ExpectResumesEqual compares every member).
  EXPECT_NE(uninterrupted.find("\"trajectory_choice\": \"model around the trajectory: "),
            std::string::npos)
      << uninterrupted;
  ExpectResumesEqual(root, uninterrupted);
  std::filesystem::remove_all(root);
}

// The replay around the trajectory learned from as a pair (identification.trajectory: pair)
// and the secant per time frame (correction.learning.frames: always): the pair's and the
// frames' sums come back from the saved state, nothing is replayed or refitted on resume.
TEST_F(CampaignResume, APairAndTimeFramesResumeBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_pair");
  settings_.trajectory = TrajectoryIdentification::kPair;
  settings_.correction.learning.frames = correction::LearningOrigin::kAlways;
  settings_.correction.max_iterations = 3;
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  EXPECT_TRUE(std::filesystem::exists(root + "/whole/trajectory.csv"));
  ExpectResumesEqual(root, uninterrupted);
  std::filesystem::remove_all(root);
}

// The band that follows the error (inverse.harmonics.use: always, ratio 0.5 so that the road's
// iteration 0 widens it; trajectory rest, whose replay it would otherwise take): the widened band
// and the added band's pair come back from the saved state, the summary's band_choice from the
// directory; nothing is replayed on resume.
TEST_F(CampaignResume, TheBandThatFollowsTheErrorResumesBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_harmonics");
  settings_.trajectory = TrajectoryIdentification::kRest;
  settings_.harmonics = correction::LearningOrigin::kAlways;
  settings_.harmonic_band.ratio = 0.5;
  settings_.correction.max_iterations = 3;
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  EXPECT_TRUE(std::filesystem::exists(root + "/whole/trajectory.csv"));
  const std::string state = ReadText(root + "/whole/session_state.txt");
  EXPECT_EQ(state.find("band_high_hz 0\n"), std::string::npos) << "the band was not widened";
  // The summary says so, and so does a resumed campaign's (band_choice.txt, not recomputed).
  EXPECT_NE(uninterrupted.find("\"band_choice\": \"band: widened to "), std::string::npos)
      << uninterrupted;
  ExpectResumesEqual(root, uninterrupted);
  std::filesystem::remove_all(root);
}

// The step gain measured per time window (correction.learning.measured_step: always, so that
// the road takes it; on a road its first learned step is the second correction): stopped after
// iteration 2, the saved state holds the gains measured from that step, and the resumed
// campaign's third and fourth corrections use them as the uninterrupted one's do.
TEST_F(CampaignResume, TheMeasuredStepGainsResumeBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_measured");
  settings_.correction.learning.measured_step = correction::LearningOrigin::kAlways;
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  const std::string state = ReadText(root + "/whole/session_state.txt");
  EXPECT_EQ(state.find("measured_gains 0\n"), std::string::npos) << "no gains were measured";
  ExpectResumesEqual(root, uninterrupted);
  std::filesystem::remove_all(root);
}

// The nonlinear model (correction.nonlinear: always, the first correction from it, then the
// learning) with the identification run's model (trajectory rest): its normal equations come
// back from the saved state, so the resumed campaign fits and iterates on the same model.
TEST_F(CampaignResume, TheNonlinearModelResumesBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_nonlinear");
  settings_.trajectory = TrajectoryIdentification::kRest;
  settings_.correction.nonlinear.use = correction::LearningOrigin::kAlways;
  settings_.correction.nonlinear.corrections = 1;
  settings_.correction.max_iterations = 3;
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  for (const int stop_after : {0, 1}) {
    const std::string dir = root + "/after_" + std::to_string(stop_after);
    const std::string resumed = Campaign(dir, stop_after);
    EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, resumed), "")
        << "resumed after iteration " << stop_after << ":\n"
        << resumed;
  }
  std::filesystem::remove_all(root);
}

// The change branch (correction.change: always, so that the road takes it, every correction
// after the first from it): stopped after iterations 0 and 2, the saved state holds the branch
// fitted on the last pair (none yet after iteration 0), and the resumed campaign's corrections
// are the uninterrupted one's.
TEST_F(CampaignResume, TheChangeBranchResumesBitForBit) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_change");
  settings_.correction.change.use = correction::LearningOrigin::kAlways;
  settings_.correction.change.corrections = 0;
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  const std::string state = ReadText(root + "/whole/session_state.txt");
  EXPECT_EQ(state.find("change.theta 0\n"), std::string::npos) << "no branch was fitted";
  ExpectResumesEqual(root, uninterrupted);
  std::filesystem::remove_all(root);
}

// A campaign started with a given model (--model) has no identification.csv: it resumes with
// its model.json, and its replays (iteration 0 is replay 0) go on with the same noise streams.
TEST_F(CampaignResume, ACampaignWithAGivenModelResumesBitForBitToo) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_model");
  const SavedModel model = EarlierModel(root + "/first");
  settings_.correction.max_iterations = 3;
  const std::string uninterrupted = Campaign(root + "/whole", -1, &model);
  ASSERT_FALSE(uninterrupted.empty());
  EXPECT_FALSE(std::filesystem::exists(root + "/whole/identification.csv"));
  const std::string resumed = Campaign(root + "/after_1", 1, &model);
  EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, resumed), "") << resumed;
  // A stop request during the fit of the model around the trajectory (the default auto fits the
  // given structure to that replay) stops with iteration 0 recorded (it lost the history, and
  // the directory could not be resumed); resumed, the model is fitted again and replaces the
  // inverse as in the uninterrupted campaign.
  const std::string in_fit = Campaign(root + "/in_fit", 0, &model, StopAt::kTrajectoryFit);
  EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, in_fit), "") << in_fit;
  std::filesystem::remove_all(root);
}

// A rig that refuses the replay around the trajectory (a campaign with a given model plays no
// other drive of the identification kind) as a rig refuses a drive beyond its limits.
class RefusingTheReplayAroundTheTrajectory final : public RigPort {
 public:
  explicit RefusingTheReplayAroundTheTrajectory(RigPort& rig) : rig_(rig) {}
  const RigInfoRecord& info() const override { return rig_.info(); }
  ResponseRecord Play(const DriveRecord& drive) override {
    if (drive.kind != DriveKind::kIdentification) return rig_.Play(drive);
    ++refused;
    ResponseRecord response;
    response.rig_id = drive.rig_id;
    response.campaign_id = drive.campaign_id;
    response.iteration = drive.iteration;
    response.kind = drive.kind;
    response.rejected = true;
    response.error = "drive refused: velocity limit exceeded (the test's rig)";
    return response;
  }
  int refused = 0;

 private:
  RigPort& rig_;
};

// Sees the session state recorded with each iteration.
class StateRecorder final : public CampaignObserver {
 public:
  void OnIteration(const correction::PendingDrive&, const Eigen::VectorXd&,
                   const correction::IterationRecord& record,
                   const correction::SessionState& state) override {
    if (record.index == 0) after_0 = state;
  }
  correction::SessionState after_0;
};

// With a given model the replay around the trajectory is refused by the rig: the campaign goes
// on with the given model (it failed), and the nonlinear model's sums of iteration 0, residuals
// against that model from another campaign, are cleared as a replaced inverse clears them (they
// were kept, and the nonlinear model fitted to them made the first correction).
TEST_F(CampaignResume, ARefusedReplayAroundTheTrajectoryClearsTheNonlinearSumsOfAGivenModel) {
  const std::string root = rigloop::testing::TempDir("campaign_refused_trajectory");
  const SavedModel model = EarlierModel(root + "/first");
  settings_.correction.max_iterations = 2;
  rig_sim::Msp25Rig rig(rig_);
  PlantRigPort plant(rig, "msp25-sim");
  RefusingTheReplayAroundTheTrajectory port(plant);
  LocalIdentifier identifier;
  CampaignRunner runner(port, identifier, settings_);
  runner.UseModel(model);
  StateRecorder recorder;
  const CampaignResult result = runner.Run(reference_, &recorder);
  EXPECT_EQ(result.outcome, CampaignOutcome::kMaxIterations) << result.message;
  EXPECT_EQ(port.refused, 1);
  EXPECT_EQ(result.replays, 3);  // iterations 0-2, nothing around the trajectory
  ASSERT_EQ(result.iterations.size(), 3u);
  ASSERT_EQ(recorder.after_0.history.size(), 1u);
  EXPECT_TRUE(recorder.after_0.nonlinear_sums.empty())
      << recorder.after_0.nonlinear_sums.replays << " replay(s) in the nonlinear model's sums";
  std::filesystem::remove_all(root);
}

// Issue 17 (review), finding 1: a SIGKILL between an iteration's files and session_state.txt
// made --resume play that iteration's drive again (rig time, specimen life). Resumed, the
// replay on disk is adopted when its drive is the one the saved state plays next: no drive is
// played twice, and the campaign ends with the uninterrupted one's summary.json bit for bit.
// With the iteration half-written (its response file missing) the drive is played again, as
// before, to the same end.
TEST_F(CampaignResume, AKillBeforeTheStateIsSavedPlaysNoDriveTwice) {
  const std::string root = rigloop::testing::TempDir("campaign_resume_killed");
  const std::string uninterrupted = Campaign(root + "/whole", -1);
  ASSERT_FALSE(uninterrupted.empty());
  const std::string adopted =
      Campaign(root + "/killed", 2, nullptr, StopAt::kKilledBeforeTheState);
  EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, adopted), "") << adopted;
  EXPECT_EQ(PlayedTwice(), 0);
  // Every replay of the uninterrupted campaign, once: the identification run, iterations 0-4
  // and the replay after iteration 0.
  const std::size_t replays = first_drives_.size() + resumed_drives_.size();
  EXPECT_NE(uninterrupted.find("\"replays\": " + std::to_string(replays) + ","),
            std::string::npos)
      << replays << " drives played\n" << uninterrupted;
  half_written_ = true;
  const std::string replayed = Campaign(root + "/half", 2, nullptr, StopAt::kKilledBeforeTheState);
  EXPECT_EQ(rigloop::testing::SummaryDifference(uninterrupted, replayed), "") << replayed;
  EXPECT_EQ(PlayedTwice(), 1);  // the half-written iteration's drive
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace rigloop::services
