// correction.model nonlinear (services/campaign/vehicle_model.hpp; docs/correction.md, "The
// nonlinear model of the rig as a campaign setting") on the CVODE two-post road simulator: the
// remote body accelerations of multi_axis_campaign_test's reference (seed 43) corrected on a
// vehicle model that starts ±20 % wrong (the nominal config times seeded factors) and is fitted
// to the campaign's identification run: <= 1 % per channel within 5 corrections, where the same
// model unfitted is not; a vehicle model that does not stand for the rig refused before anything
// is played; no played drive beyond the actuators' limits with grossly wrong models; a campaign
// stopped after iteration 0 and resumed from its directory ends with the uninterrupted one's
// summary.json bit for bit; and the command line's refusal of a bad model file (one line, exit 2,
// no directory).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/drive_check.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/vehicle_model.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/checked_road_rig.hpp"
#include "tests/support/multi_channel_observer.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/support/vehicle_perturbation.hpp"

namespace rigloop::services {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::SourcePath;

const std::string kRig = "config/rigs/two_post_halfcar.yaml";
const std::vector<std::string> kTwoPostBody = {"body.front.acceleration", "body.rear.acceleration"};

using rigloop::testing::CheckedRig;

class VehicleModelCampaign : public ::testing::Test {
 protected:
  void SetUp() override {
    rig_config_ = LoadRoadRigConfig(SourcePath(kRig));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    // multi_axis_campaign_test's reference: 20 s, a road per actuator (25 mm, 0.3 m/s).
    reference_ =
        rigloop::testing::RecordRoads(rig, rigloop::testing::RemoteRoads43()).Columns(kTwoPostBody);
    fs_ = rig.sample_rate_hz();
    settings_.controlled = kTwoPostBody;
    settings_.correction.tolerance_percent = 1.0;
    settings_.correction.max_iterations = 5;
    settings_.vehicle_model.model = CorrectionModel::kNonlinear;
    settings_.vehicle_model.file = "the nominal two-post, ±20 % (draw 1)";
    settings_.vehicle_model.start = Wrong(0.2, 1);
    // The test's cheaper fit (docs/correction.md, "The nonlinear model of the rig as a campaign
    // setting": measured against the whole run's 10 linearisations).
    settings_.vehicle_model.fit_duration_s = kFitWindow_s;
    settings_.vehicle_model.fit_linearisations = kFitLinearisations;
    settings_.vehicle_model.fit_threads = 2;
  }

  // The nominal two-post config, every vehicle and actuator parameter times a factor uniform in
  // [1 - p, 1 + p] (seed `draw`).
  rig_sim::RoadSimulatorConfig Wrong(double p, std::uint64_t draw) const {
    rig_sim::RoadSimulatorConfig c = rig_config_;
    rigloop::testing::PerturbRandomly(c, p, draw);
    return c;
  }

  MultiChannelCampaignResult Run(const MultiChannelCampaignSettings& s,
                                 CheckedRig* checked = nullptr) {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig own(rig);
    CheckedRig& plant = checked != nullptr ? *checked : own;
    return RunMultiChannelCampaign(plant, reference_, fs_, s);
  }

  static void Print(const std::string& name, const MultiChannelCampaignResult& r) {
    if (r.vehicle_fit) {
      const VehicleModelFit& f = *r.vehicle_fit;
      std::cout << "[" << name << "] fit: " << f.report << ", " << f.simulations
                << " simulations of " << f.window_s << " s; factors";
      for (Eigen::Index j = 0; j < f.log_factors.size(); ++j) {
        std::cout << " " << std::exp(f.log_factors[j]);
      }
      std::cout << "\n";
    }
    for (std::size_t i = 0; i < r.iterations.size(); ++i) {
      const auto& it = r.iterations[i];
      std::cout << "[" << name << "] iteration " << it.index
                << (it.rolled_back ? " (rolled back)" : "") << ":";
      for (double e : it.metrics.rel_rms_error_percent) std::cout << " " << e;
      std::cout << "\n";
    }
    for (const ModelCorrectionRecord& m : r.model_corrections) {
      std::cout << "[" << name << "] drive " << m.index << " from " << m.base << ", gain " << m.gain
                << ", inner " << m.inner_runs << " runs, " << m.inner_worst_percent
                << " %, mismatch";
      for (double e : m.mismatch_percent) std::cout << " " << e;
      std::cout << "\n";
    }
    std::cout << "[" << name << "] " << r.message << ", " << r.replays << " replays\n";
  }

  // 8 s of road drives (seed 43, 25 mm) played on `rig`, whose first 4 s M's drive check refuses
  // as they are (the return to rest from a moving drive; asserted).
  rigloop::testing::RoadRecording RoadCutMidMotion(rig_sim::RoadSimulatorRig& rig) const {
    rigloop::testing::RoadRecordingOptions recording;
    recording.duration_s = 8.0;
    recording.first_seed = 43;
    recording.peak_displacement_m = 0.025;
    rigloop::testing::RoadRecording road = rigloop::testing::RecordRoads(rig, recording);
    const Eigen::Index n = 4 * static_cast<Eigen::Index>(fs_);
    EXPECT_FALSE(
        core::CheckDrive(road.drives.col(0).head(n), fs_, fs_, rig.drive_channels()[0].limits)
            .accepted);
    return road;
  }

  static constexpr double kFitWindow_s = 10.0;
  static constexpr int kFitLinearisations = 6;

  rig_sim::RoadSimulatorConfig rig_config_;
  Eigen::MatrixXd reference_;
  double fs_ = 0.0;
  MultiChannelCampaignSettings settings_;
};

// The acceptance on the two-post body with the vehicle model fitted, and the same model
// not fitted.
TEST_F(VehicleModelCampaign, TwoPostBodyWithinOnePercentOnTheFittedModel) {
  rig_sim::RoadSimulatorRig rig(rig_config_);
  CheckedRig checked(rig);
  const MultiChannelCampaignResult fitted = Run(settings_, &checked);
  Print("fitted", fitted);
  ASSERT_TRUE(fitted.vehicle_fit.has_value());
  EXPECT_LE(fitted.vehicle_fit->final_cost, 0.05 * fitted.vehicle_fit->initial_cost)
      << fitted.vehicle_fit->report;
  EXPECT_EQ(fitted.status, correction::SessionStatus::kConverged) << fitted.message;
  ASSERT_FALSE(fitted.iterations.empty());
  EXPECT_LE(fitted.iterations.back().index, 5);
  for (double e : fitted.final_percent) EXPECT_LE(e, 1.0) << fitted.message;
  // One solve per drive played, each inner solve its iterations on M.
  EXPECT_EQ(fitted.model_corrections.size(), fitted.iterations.size());
  EXPECT_TRUE(checked.beyond_limits.empty()) << checked.beyond_limits.front();
  EXPECT_EQ(checked.plays, fitted.replays);

  MultiChannelCampaignSettings unfitted = settings_;
  unfitted.vehicle_model.fit_linearisations = 0;
  const MultiChannelCampaignResult as_given = Run(unfitted);
  Print("not fitted", as_given);
  EXPECT_NE(as_given.status, correction::SessionStatus::kConverged) << as_given.message;
  EXPECT_GT(as_given.final_worst_percent, 2.0) << as_given.message;
}

// A vehicle model that cannot stand for the rig, or settings that cannot use it, are refused
// with one line before anything is played.
TEST_F(VehicleModelCampaign, AModelThatDoesNotFitTheRigIsRefusedBeforeAnythingIsPlayed) {
  const auto refused = [&](const MultiChannelCampaignSettings& s, const std::string& expected) {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig checked(rig);
    try {
      RunMultiChannelCampaign(checked, reference_, fs_, s);
      ADD_FAILURE() << "not refused: " << expected;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
    EXPECT_EQ(checked.plays, 0) << expected;
  };
  MultiChannelCampaignSettings four_poster = settings_;
  four_poster.vehicle_model.start = rig_sim::FourPosterConfig();
  refused(four_poster,
          "the vehicle model's drive channel 1 is 'front_left.drive', the rig's "
          "'front.drive'");
  // The rig's channels with a shorter stroke: M's own drive check and motion guard would refuse
  // in the fit and the inner solve what the rig takes (found only after the identification run).
  MultiChannelCampaignSettings shorter = settings_;
  shorter.vehicle_model.start->actuator.limits.stroke_m = 0.1;
  refused(shorter,
          "the vehicle model's drive channel 'front.drive' has other limits than the rig's "
          "(stroke 0.1 m, velocity 2 m/s");
  MultiChannelCampaignSettings none = settings_;
  none.vehicle_model.start.reset();
  refused(none, "correction.model nonlinear needs the vehicle model");
  MultiChannelCampaignSettings invalid = settings_;
  invalid.vehicle_model.start->front.spring_n_m = -1.0;
  refused(invalid, "front.spring_n_m");
  MultiChannelCampaignSettings superposed = settings_;
  superposed.trajectory = MultiChannelTrajectory::kSuperposed;
  refused(superposed, "does not fit around the trajectory");
  MultiChannelCampaignSettings threads = settings_;
  threads.vehicle_model.fit_threads = 0;
  refused(threads, "fit_threads");
}

// Drive safety with grossly wrong vehicle models (±50 %, three valid draws, not fitted: their
// inverses ask for what the rig does not need): every drive played is within its actuator's
// limits, and a campaign ends by its own decisions or a refusal, never by a drive beyond them.
TEST_F(VehicleModelCampaign, NoPlayedDriveBeyondTheLimitsWithGrosslyWrongModels) {
  // The first three draws that are a valid rig (draw 3 is not: its valve's rated flow leaves the
  // open valve's no-load velocity below limits.velocity_m_s, refused as a bad model file is).
  std::vector<std::uint64_t> draws;
  for (std::uint64_t draw = 1; draws.size() < 3 && draw < 20; ++draw) {
    if (Wrong(0.5, draw).Validate(nullptr)) draws.push_back(draw);
  }
  ASSERT_EQ(draws.size(), 3u);
  for (const std::uint64_t draw : draws) {
    MultiChannelCampaignSettings s = settings_;
    s.orders = {12};
    s.vehicle_model.start = Wrong(0.5, draw);
    s.vehicle_model.fit_linearisations = 0;
    s.vehicle_model.inner_iterations = 4;
    s.correction.max_iterations = 2;
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig checked(rig);
    const MultiChannelCampaignResult r = Run(s, &checked);
    Print("±50 %, draw " + std::to_string(draw), r);
    std::cout << "[±50 %, draw " << draw << "] peak drive velocity " << checked.peak_velocity
              << " m/s\n";
    EXPECT_TRUE(checked.beyond_limits.empty()) << checked.beyond_limits.front();
    EXPECT_GE(checked.plays, 1);
    EXPECT_NE(r.status, correction::SessionStatus::kRunning) << r.message;
  }
}

// A vehicle model CVODE cannot simulate (its solver's max_step_s 1e-9: more than the 20000
// steps of one controller period) ends the campaign refused, with its reason, after the
// identification run alone: the pending drive is not offered, nothing of M reaches the rig. It
// was an uncaught std::runtime_error (exit 1, no summary.json, the same on every resume).
TEST_F(VehicleModelCampaign, AModelThatCannotBeSimulatedEndsItRefused) {
  MultiChannelCampaignSettings s = settings_;
  s.orders = {12};
  s.excitation.duration_s = 10.0;
  s.vehicle_model.fit_linearisations = 0;
  s.vehicle_model.start->actuator.solver.max_step_s = 1e-9;
  rig_sim::RoadSimulatorRig rig(rig_config_);
  CheckedRig checked(rig);
  const MultiChannelCampaignResult r = Run(s, &checked);
  EXPECT_EQ(r.status, correction::SessionStatus::kRefused) << r.message;
  EXPECT_NE(r.message.find("the solve on the vehicle model failed: "), std::string::npos)
      << r.message;
  EXPECT_EQ(checked.plays, 1);  // the identification run
  EXPECT_TRUE(r.iterations.empty());
  ASSERT_EQ(r.model_corrections.size(), 1u);
  EXPECT_EQ(r.model_corrections[0].index, 0);
}

// Issue 17 (review), finding 3: a vehicle model whose start CVODE cannot simulate (max_step_s
// 1e-9, as above) and that is to be fitted went on unfitted after the identification run (the
// fit's every evaluation failed) and the campaign ended refused at its first solve. It is refused
// before anything is played, in one line naming the model and what failed.
TEST_F(VehicleModelCampaign, AFitWhoseStartCannotBeSimulatedIsRefusedBeforeAnythingIsPlayed) {
  MultiChannelCampaignSettings s = settings_;
  s.orders = {12};
  s.excitation.duration_s = 10.0;
  s.vehicle_model.start->actuator.solver.max_step_s = 1e-9;
  rig_sim::RoadSimulatorRig rig(rig_config_);
  CheckedRig checked(rig);
  try {
    RunMultiChannelCampaign(checked, reference_, fs_, s);
    ADD_FAILURE() << "not refused";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("vehicle model the nominal two-post, ±20 % (draw 1): its start cannot be "
                         "simulated on the identification run's first 10 s",
                         0),
              0u)
        << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  EXPECT_EQ(checked.plays, 0);
}

// Stopped after iteration 0 (as SIGINT does, between two replays) and resumed from the
// directory (the resume point read back: the fit's log factors at 17 digits, the model's
// corrections, the session state with the model's pending drive), the campaign ends with the
// uninterrupted one's summary.json, every field bit for bit but wall_time_s; history.csv and
// drive_final.csv byte for byte.
// With refit replays (the model fitted again after every replay) the same holds stopped after
// iteration 0 (the first refit read back from DIR, the second made in the resumed part from its
// factors, on the identification run and the replays as DIR recorded them) and after iteration
// 1 (both read back); every refit's factors in iterations/ byte for byte. `in_refit`: the stop is
// the fits' stop flag, set once iteration `stop`'s record is written, so it comes in the refit on
// it (the campaign asks StopRequested no more: only the refit reads the flag).
// The resume tests' campaign: `s` with a 10 s run, a 4 s fit of 2 linearisations, 3 inner
// corrections, `refit` (1-linearisation refits), 2 corrections without a tolerance or stall stop.
MultiChannelCampaignSettings ResumeSettings(MultiChannelCampaignSettings s, VehicleRefit refit) {
  s.orders = {12};
  s.excitation.duration_s = 10.0;
  s.vehicle_model.fit_duration_s = 4.0;
  s.vehicle_model.fit_linearisations = 2;
  s.vehicle_model.inner_iterations = 3;
  s.vehicle_model.refit = refit;
  s.vehicle_model.refit_linearisations = 1;
  s.correction.tolerance_percent = 0.0;
  s.correction.stall_threshold = 0.0;
  s.correction.max_iterations = 2;
  return s;
}

// summary.json's context of a campaign on the two-post `rig_config` (every response channel).
MultiChannelSummaryContext TwoPostContext(const rig_sim::RoadSimulatorConfig& rig_config) {
  rig_sim::RoadSimulatorRig channels(rig_config);
  MultiChannelSummaryContext context;
  context.rig_id = rig_config.rig_id;
  context.sample_rate_hz = channels.sample_rate_hz();
  context.drives = {"front.drive", "rear.drive"};
  for (const auto& r : channels.response_channels()) context.response_channels.push_back(r.name);
  return context;
}

void ResumedEqualsUninterrupted(const rig_sim::RoadSimulatorConfig& rig_config,
                                const Eigen::MatrixXd& reference, MultiChannelCampaignSettings s,
                                VehicleRefit refit, const std::vector<int>& stops,
                                bool in_refit = false) {
  s = ResumeSettings(std::move(s), refit);
  const MultiChannelSummaryContext context = TwoPostContext(rig_config);
  const std::string root = rigloop::testing::TempDir("vehicle_model_resume_" + ToString(refit) +
                                                     (in_refit ? "_in_refit" : ""));
  std::string stopped_corrections;
  bool stopped_pending_solved = true;
  const auto campaign = [&](const std::string& dir, int stop_after) {
    {
      rig_sim::RoadSimulatorRig rig(rig_config);
      const auto [result, outcome] = rigloop::testing::RunInDirectory(
          rig, reference, s, dir, context, in_refit ? -1 : stop_after, in_refit ? stop_after : -1);
      if (stop_after < 0) return ReadText(dir + "/summary.json");
      EXPECT_EQ(outcome, CampaignOutcome::kStopped) << result.message;
      // Neither the stopped refit nor a solve on it recorded.
      std::ostringstream next;
      next << dir << "/iterations/" << std::setw(3) << std::setfill('0') << stop_after + 1
           << "_vehicle_model_fit.txt";
      EXPECT_FALSE(fs::exists(next.str())) << next.str();
    }
    const std::optional<MultiChannelResumePoint> point =
        LoadMultiChannelResumePoint(dir, context.drives, s.controlled);
    EXPECT_TRUE(point.has_value() && point->vehicle_fit.has_value());
    if (!point || !point->vehicle_fit) return std::string();
    {
      // model_corrections.csv as the stop left it, its lines after the first (drive 0's) solve.
      std::istringstream lines(ReadText(dir + "/model_corrections.csv"));
      std::string line, header;
      std::getline(lines, header);
      std::getline(lines, line);  // drive 0, solved before iteration 0
      stopped_corrections.clear();
      while (std::getline(lines, line)) stopped_corrections += line + "\n";
    }
    stopped_pending_solved = point->pending_solved;
    EXPECT_EQ(point->vehicle_records.size(),
              refit == VehicleRefit::kReplays ? point->state.history.size() + 1 : 0u);
    rig_sim::RoadSimulatorRig rig(rig_config);
    MultiChannelCampaignDirectory directory(dir, context, s.controlled, nullptr);
    directory.ContinueFrom(*point);
    const MultiChannelCampaignResult result =
        ResumeMultiChannelCampaign(rig, *point, s, &directory);
    directory.WriteResult(result);
    return ReadText(dir + "/summary.json");
  };
  const std::string whole = campaign(root + "/whole", -1);
  ASSERT_NE(whole.find("\"vehicle_model\""), std::string::npos) << whole;
  ASSERT_NE(whole.find("\"mismatch_percent\""), std::string::npos) << whole;
  EXPECT_EQ(whole.find("\"refit\"") != std::string::npos, refit == VehicleRefit::kReplays) << whole;
  std::vector<std::string> files = {"history.csv", "drive_final.csv", "model_corrections.csv",
                                    "vehicle_model_fit.txt"};
  if (refit == VehicleRefit::kReplays) {
    files.push_back("iterations/001_vehicle_model_fit.txt");
    files.push_back("iterations/002_vehicle_model_fit.txt");
  }
  for (const int stop : stops) {
    const std::string dir = root + "/after_" + std::to_string(stop);
    const std::string resumed = campaign(dir, stop);
    EXPECT_EQ(rigloop::testing::SummaryDifference(whole, resumed), "") << stop << ": " << resumed;
    // The stop request came once iteration `stop` was recorded, in the solve of the next drive on
    // M (the inner solve asks it before each simulation), so the stopped campaign recorded no
    // solve after it and the resume solved that drive again (with refit replays after refitting
    // M on the same records).
    EXPECT_EQ(stopped_corrections.empty(), stop == 0) << stop << ": " << stopped_corrections;
    EXPECT_FALSE(stopped_pending_solved) << stop;
    for (const std::string& file : files) {
      EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(dir + "/" + file))
          << file << ", stopped after " << stop;
    }
  }
}

// A replay's record cut to fit_duration_s where its drive moves: M's drive check refuses a
// drive that does not return to rest after its last sample, so every evaluation of a refit on
// it failed and M was never refitted (report invalid_start, cost nan; with the two-post's 25 mm
// roads at nearly any cut). The window is played on to rest: the refit starts and lowers F.
TEST_F(VehicleModelCampaign, ARefitOnAWindowCutWhereTheDriveMovesStarts) {
  rig_sim::RoadSimulatorRig rig(rig_config_);
  const rigloop::testing::RoadRecording road = RoadCutMidMotion(rig);
  std::vector<std::string> every;
  for (const auto& r : rig.response_channels()) every.push_back(r.name);
  VehicleModelOptions o = settings_.vehicle_model;
  o.fit_duration_s = 4.0;
  const rig_sim::RoadSimulatorConfig start = NoiseFreeModel(*o.start);
  const VehicleModelFit fit = FitVehicleModelToRecords(
      start, {{road.drives, road.Columns(every), 1.0}}, fs_, o,
      Eigen::VectorXd::Zero(static_cast<Eigen::Index>(FittedVehicleParameters(start).size())), 1);
  EXPECT_TRUE(std::isfinite(fit.initial_cost)) << fit.report;
  EXPECT_LT(fit.final_cost, fit.initial_cost) << fit.report;
}

// The start check plays what the fit plays first: a fitted window cut where the drive moves
// (an identification run at a level whose cut is not at rest, say) played on to rest. Before, it
// played the bare cut, which M's drive check refuses, and refused a model the fit simulates
// ("its start cannot be simulated ...: velocity ... the return to rest"). A start CVODE cannot
// simulate on that window is still refused.
TEST_F(VehicleModelCampaign, TheStartCheckPlaysTheWindowAsTheFitPlaysIt) {
  rig_sim::RoadSimulatorRig rig(rig_config_);
  const rigloop::testing::RoadRecording road = RoadCutMidMotion(rig);
  VehicleModelOptions o = settings_.vehicle_model;
  o.fit_duration_s = 4.0;
  rig_sim::RoadSimulatorConfig start = NoiseFreeModel(*o.start);
  std::string why;
  try {
    RequireVehicleModelSimulates(start, road.drives, fs_, o, "the model");
  } catch (const std::invalid_argument& e) {
    why = e.what();
  }
  EXPECT_EQ(why, "");
  start.actuator.solver.max_step_s = 1e-9;
  why.clear();
  try {
    RequireVehicleModelSimulates(start, road.drives, fs_, o, "the model");
  } catch (const std::invalid_argument& e) {
    why = e.what();
  }
  EXPECT_EQ(why.rfind("the model: its start cannot be simulated on the identification run's first "
                      "4 s",
                      0),
            0u)
      << why;
}

TEST_F(VehicleModelCampaign, AResumedCampaignEqualsTheUninterruptedOneBitForBit) {
  ResumedEqualsUninterrupted(rig_config_, reference_, settings_, VehicleRefit::kNone, {0});
}

TEST_F(VehicleModelCampaign, AResumedRefittingCampaignEqualsTheUninterruptedOneBitForBit) {
  ResumedEqualsUninterrupted(rig_config_, reference_, settings_, VehicleRefit::kReplays, {0, 1});
}

// A stop during a refit (the fits' stop flag, as SIGINT sets it) ends the refit within one
// simulation and the campaign as a stop in the solve does: nothing of the refit recorded, the
// state saved with the pending drive unsolved; the resume refits on the same records and ends bit
// for bit as the uninterrupted campaign. Before, the refit read no stop flag: it ran to its end
// and the campaign went on.
TEST_F(VehicleModelCampaign, AStopInARefitEndsItAndTheResumeEqualsTheUninterruptedOne) {
  ResumedEqualsUninterrupted(rig_config_, reference_, settings_, VehicleRefit::kReplays, {0, 1},
                             true);
}

// Review17's finding: a refitting campaign killed (SIGKILL) between iteration k's files and the
// state saved after them, k = 0 and 1, played that replay again on --resume (the unsaved replay
// holds the controlled channels only; the refit needs every channel). With the replay's record
// of every channel in vehicle_model_records/ (written before the refit on it) it is adopted: no
// drive is played twice, and the campaign ends with the uninterrupted one's summary.json bit for
// bit, its files and every refit byte for byte. A replay whose record is not there (a kill
// before it was written) is played again, with the same end on the simulator. The last replay
// (k = 2, max_iterations) has no record, as no refit follows it: it is adopted without (before,
// branch review18, it was played again).
TEST_F(VehicleModelCampaign, AKilledRefittingCampaignPlaysNoDriveTwice) {
  const MultiChannelCampaignSettings s = ResumeSettings(settings_, VehicleRefit::kReplays);
  const MultiChannelSummaryContext context = TwoPostContext(rig_config_);
  const std::string root = rigloop::testing::TempDir("vehicle_model_killed");
  int whole_plays = 0;
  {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig plant(rig);
    rigloop::testing::RunInDirectory(plant, reference_, s, root + "/whole", context, -1);
    whole_plays = plant.plays;
  }
  const std::vector<std::string> files = {"history.csv", "drive_final.csv", "model_corrections.csv",
                                          "iterations/001_vehicle_model_fit.txt",
                                          "iterations/002_vehicle_model_fit.txt"};
  // Resumed from `dir` as a new process would; the plays of the resumed part, or -1.
  const auto resume = [&](const std::string& dir, bool with_record) {
    const std::optional<MultiChannelResumePoint> point =
        LoadMultiChannelResumePoint(dir, context.drives, s.controlled);
    EXPECT_TRUE(point.has_value());
    if (!point) return -1;
    EXPECT_GT(point->unsaved_response.size(), 0) << dir;
    EXPECT_EQ(point->unsaved_vehicle_record.has_value(), with_record) << dir;
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig plant(rig);
    MultiChannelCampaignDirectory directory(dir, context, s.controlled, nullptr);
    directory.ContinueFrom(*point);
    directory.WriteResult(ResumeMultiChannelCampaign(plant, *point, s, &directory));
    EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(root + "/whole/summary.json"),
                                                  ReadText(dir + "/summary.json")),
              "")
        << dir;
    for (const std::string& file : files) {
      EXPECT_EQ(ReadText(root + "/whole/" + file), ReadText(dir + "/" + file))
          << dir << ": " << file;
    }
    return plant.plays;
  };
  for (const int kill_at : {0, 1, 2}) {
    const std::string dir = root + "/killed_" + std::to_string(kill_at);
    int first_plays = 0;
    {
      rig_sim::RoadSimulatorRig rig(rig_config_);
      CheckedRig plant(rig);
      rigloop::testing::KillInDirectory(plant, reference_, s, dir, context, kill_at);
      first_plays = plant.plays;
    }
    if (kill_at == 1) {
      // The same kill before the replay's record was written: a copy without it.
      fs::copy(dir, dir + "_before_record", fs::copy_options::recursive);
      fs::remove(dir + "_before_record/vehicle_model_records/001.csv");
    }
    // Iteration 2 ends the campaign (max_iterations): no refit follows it, so no record.
    EXPECT_EQ(first_plays + resume(dir, kill_at < 2), whole_plays) << "kill after " << kill_at;
    if (kill_at == 1) {
      EXPECT_EQ(first_plays + resume(dir + "_before_record", false), whole_plays + 1);
    }
  }
}

// A kill between the solve of drive 1 (its row in model_corrections.csv, its refit file) and the
// state saved after iteration 0, resumed and stopped in the refit on iteration 0's adopted
// replay: that stop saves drive 1 unsolved. The killed run's row and refit for drive 1 are
// dropped when the campaign resumes; before, they stayed, so the next resume took drive 1 for
// solved (pending_solved) and played the session's own candidate in place of M's solve.
TEST_F(VehicleModelCampaign, AKilledSolveLeftBehindIsNotTakenForTheResumedOne) {
  const MultiChannelCampaignSettings s = ResumeSettings(settings_, VehicleRefit::kReplays);
  const MultiChannelSummaryContext context = TwoPostContext(rig_config_);
  const std::string root = rigloop::testing::TempDir("vehicle_model_killed_solve");
  {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    rigloop::testing::RunInDirectory(rig, reference_, s, root + "/whole", context, -1);
  }
  const std::string dir = root + "/killed";
  const std::string refit_1 = dir + "/iterations/001_vehicle_model_fit.txt";
  {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    rigloop::testing::KillInDirectory(rig, reference_, s, dir, context, 0);
  }
  ASSERT_TRUE(fs::exists(refit_1));  // the premise: drive 1 solved, its state not saved
  // Resumed as a new process would, `refit_stop_after` 0: stopped in the refit on replay 0.
  const auto resume = [&](int refit_stop_after) {
    const std::optional<MultiChannelResumePoint> point =
        LoadMultiChannelResumePoint(dir, context.drives, s.controlled);
    EXPECT_TRUE(point.has_value());
    if (!point) return CampaignOutcome::kFailed;
    if (refit_stop_after < 0) {
      EXPECT_FALSE(point->pending_solved);
    }
    rig_sim::RoadSimulatorRig rig(rig_config_);
    MultiChannelCampaignDirectory directory(dir, context, s.controlled, nullptr);
    directory.ContinueFrom(*point);
    rigloop::testing::DirectoryObserver observer(directory, -1, refit_stop_after);
    return directory.WriteResult(ResumeMultiChannelCampaign(rig, *point, s, &observer));
  };
  EXPECT_EQ(resume(0), CampaignOutcome::kStopped);
  EXPECT_FALSE(fs::exists(refit_1));
  resume(-1);
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(root + "/whole/summary.json"),
                                                ReadText(dir + "/summary.json")),
            "");
  for (const char* file : {"history.csv", "drive_final.csv", "model_corrections.csv",
                           "iterations/001_vehicle_model_fit.txt",
                           "iterations/002_vehicle_model_fit.txt"}) {
    EXPECT_TRUE(ReadText(root + "/whole/" + file) == ReadText(dir + "/" + file)) << file;
  }
}

// The command line: a model file that is not a road simulator's or not this rig's layout, or a
// fit asked with --model, is one line naming it, exit 2, before a directory is written.
TEST_F(VehicleModelCampaign, TheCommandRefusesABadModelFileWithOneLine) {
  const std::string tmp = rigloop::testing::TempDir("vehicle_model_cli");
  rig_sim::RoadSimulatorRig rig(rig_config_);
  rigloop::testing::RoadRecordingOptions recording;
  recording.duration_s = 8.0;
  const std::string reference = tmp + "/reference.csv";
  rigloop::testing::WriteRecordedReference(rigloop::testing::RecordRoads(rig, recording), reference,
                                           kTwoPostBody);
  const auto command = [&](const std::string& model, const std::string& out) {
    const std::string settings = rigloop::testing::WriteText(
        tmp + "/settings.yaml",
        "controlled: [body.front.acceleration, body.rear.acceleration]\n"
        "correction:\n  model: nonlinear\n  vehicle_model:\n    file: " +
            model + "\n");
    return rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "campaign", "--rig",
                                         SourcePath(kRig), "--reference", reference, "--config",
                                         settings, "--out", out});
  };
  // The two-post with a CVODE step CVODE cannot take (finding 3): refused before the run.
  std::string two_post = ReadText(SourcePath(kRig));
  const std::size_t step = two_post.find("max_step_s: 0 ");
  ASSERT_NE(step, std::string::npos);
  two_post.replace(step, 14, "max_step_s: 1e-9 ");
  const std::string unsimulable = rigloop::testing::WriteText(tmp + "/unsimulable.yaml", two_post);
  const struct {
    std::string model, expected;
  } cases[] = {
      {unsimulable, "correction.vehicle_model.file " + unsimulable + ": its start cannot be simulated"},
      {SourcePath("config/rigs/four_poster.yaml"), "the vehicle model's drive channel 1"},
      {SourcePath("config/rigs/msp25_lab.yaml"), "correction.vehicle_model.file"},
      {tmp + "/missing.yaml", "correction.vehicle_model.file"},
  };
  for (const auto& c : cases) {
    const std::string out = tmp + "/out";
    const auto r = command(c.model, out);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.model;
  }
  // --model with a fit asked: the fit needs the identification run --model skips.
  const std::string out = tmp + "/out";
  const std::string settings =
      rigloop::testing::WriteText(tmp + "/fitted.yaml",
                                  "controlled: [body.front.acceleration, body.rear.acceleration]\n"
                                  "correction:\n  model: nonlinear\n  vehicle_model:\n    file: " +
                                      SourcePath(kRig) + "\n");
  const auto r = rigloop::testing::RunProcess(
      {rigloop::testing::RigloopExecutable(), "campaign", "--rig", SourcePath(kRig), "--reference",
       reference, "--config", settings, "--out", out, "--model",
       rigloop::testing::WriteText(tmp + "/model.json", "{}\n")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("which --model skips"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace rigloop::services
