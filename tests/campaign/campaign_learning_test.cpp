// Acceptance of issue 15, "Convergence on nonlinear rigs" (docs/correction.md, "Learning from
// every replay", "Two corrections" and "One replay fewer on a road"), on the three bundled rig
// configs, read from config/rigs/ as `rigloop campaign --rig` reads them, with the settings of
// config/campaigns/default.yaml and references the defaults were not tuned on: road profiles of
// seeds 13, 17 and 19 (40 s, 25 mm peak; learning.step_gain was chosen on seed 3, the learning's
// other defaults on seeds 1 and 11, the nonlinear model's first correction on roads on seed 5
// and checked on 7 and 9) and a 1-100 Hz, 2 mm sweep, as scripts/correction-study makes them;
// the model from another rig on seed 5. In process, seeded,
// deterministic; each campaign runs 6 corrections with tolerance 0 so that the floor is seen.
// The numbers printed are the ones in docs/correction.md.
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "correction/reference_synthesis.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/model_file.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

struct Case {
  std::string rig;        // config/rigs/<rig>.yaml
  std::string reference;  // a road seed, or "sweep"
};

// gtest prints the parameter in test names and failures.
void PrintTo(const Case& c, std::ostream* os) { *os << c.rig << ", reference " << c.reference; }

Eigen::VectorXd Reference(const std::string& kind, double rate_hz) {
  if (kind == "sweep") {
    correction::SweepReferenceOptions o;
    o.duration_s = 40.0;
    o.sample_rate_hz = rate_hz;
    return correction::SynthesizeSweepReference(o);  // 1-100 Hz, 2 mm
  }
  correction::RoadReferenceOptions o;
  o.duration_s = 40.0;
  o.sample_rate_hz = rate_hz;
  o.seed = std::stoull(kind);
  o.peak_displacement_m = 0.025;
  return correction::SynthesizeRoadReference(o);
}

// The bundled defaults, run to the floor: tolerance 0, no stall rule, 6 corrections.
CampaignSettings DefaultSettings(const std::string& id) {
  CampaignSettings settings = ParseCampaignSettings(
      rigloop::testing::ReadText(rigloop::testing::SourcePath("config/campaigns/default.yaml")),
      "default.yaml");
  settings.campaign_id = id;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.stall_threshold = 0.0;
  settings.correction.max_iterations = 6;
  return settings;
}

CampaignResult RunCampaign(const std::string& rig_name, const std::string& reference,
                           const CampaignSettings& settings, const SavedModel* model = nullptr) {
  rig_sim::Msp25Rig rig(
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/" + rig_name + ".yaml")));
  PlantRigPort port(rig, "msp25");
  LocalIdentifier identifier;
  CampaignRunner runner(port, identifier, settings);
  if (model != nullptr) runner.UseModel(*model);
  const CampaignResult r = runner.Run(Reference(reference, rig.sample_rate_hz()));
  std::printf("[%s] %s, model %s, %d replays:", settings.campaign_id.c_str(),
              ToString(r.outcome).c_str(), r.model_spec.c_str(), r.replays);
  for (const auto& it : r.iterations) {
    std::printf(it.rolled_back ? " (%.3f)" : " %.3f", it.metrics.rel_rms_error_percent);
  }
  std::printf(" %%; best %.4f %% = %.2fx the noise floor %.4f %%; %s\n",
              r.final_rel_rms_error_percent, r.final_rel_rms_error_percent / r.noise_floor_percent,
              r.noise_floor_percent, r.trajectory_choice.c_str());
  std::fflush(stdout);
  return r;
}

// First correction iteration (index >= 1) at or below `threshold`, or -1.
int CorrectionsTo(const CampaignResult& r, double threshold) {
  for (const auto& it : r.iterations) {
    if (it.index >= 1 && !it.rolled_back && it.metrics.rel_rms_error_percent <= threshold) {
      return it.index;
    }
  }
  return -1;
}

// The replay (the identification run included) of the first correction at or below `threshold`:
// the rig time reaching it took; -1 when none is.
int ReplaysTo(const CampaignResult& r, double threshold) {
  for (std::size_t j = 0; j < r.iterations.size() && j < r.iteration_replays.size(); ++j) {
    const auto& it = r.iterations[j];
    if (it.index >= 1 && !it.rolled_back && it.metrics.rel_rms_error_percent <= threshold) {
      return r.iteration_replays[j];
    }
  }
  return -1;
}

std::string Name(const Case& c) { return c.rig.substr(6) + "_" + c.reference; }

class OnRoad : public ::testing::TestWithParam<Case> {};

// The goal on every rig and three unseen road references: 0.2 % within 2 corrections
// and the best of 6 corrections within 1.5x the noise floor, in 4 replays (docs/correction.md,
// "One replay fewer on a road"): correction.nonlinear.use steady with corrections 1 makes the
// first correction from the nonlinear model fitted to iteration 0, so identification.trajectory
// auto plays no replay around the trajectory. Measured: 0.2 % at correction 1 or 2 after 3-4
// replays, iteration 2 at 0.085-0.141 %, 1.20-1.34x the noise floor. The earlier default (the
// model around the trajectory) took 5 replays on every one of these cases, which fails here.
TEST_P(OnRoad, TwoTenthsPercentWithinTwoCorrectionsAndFourReplaysAndTheFloorWithinOneAndAHalf) {
  const Case& c = GetParam();
  const CampaignResult r = RunCampaign(c.rig, c.reference, DefaultSettings(Name(c)));
  ASSERT_EQ(r.outcome, CampaignOutcome::kMaxIterations) << r.message;
  const int to = CorrectionsTo(r, 0.2);
  EXPECT_GE(to, 1);
  EXPECT_LE(to, 2);
  const int replays_to = ReplaysTo(r, 0.2);
  std::printf("[%s] 0.2 %% at correction %d, replay %d\n", Name(c).c_str(), to, replays_to);
  EXPECT_GE(replays_to, 3);
  EXPECT_LE(replays_to, 4);
  // The identification run and 7 iterations: no replay around the trajectory.
  EXPECT_EQ(r.replays, 8);
  ASSERT_GE(r.iterations.size(), 3u);
  EXPECT_LE(r.iterations[2].metrics.rel_rms_error_percent, 0.15);
  ASSERT_GT(r.noise_floor_percent, 0.0);
  EXPECT_LE(r.final_rel_rms_error_percent, 1.5 * r.noise_floor_percent);
  // identification.trajectory auto: a road's content stays put (drift 1.2-1.7) and the nonlinear
  // model makes the first correction, so rest.
  EXPECT_EQ(r.trajectory_choice.rfind("model around the trajectory: rest (auto", 0), 0u)
      << r.trajectory_choice;
  EXPECT_NE(r.trajectory_choice.find("the nonlinear model fitted to iteration 0"),
            std::string::npos)
      << r.trajectory_choice;
}

INSTANTIATE_TEST_SUITE_P(
    EveryRigThreeSeeds, OnRoad,
    ::testing::Values(Case{"msp25_bypass_closed", "13"}, Case{"msp25_bypass_closed", "17"},
                      Case{"msp25_bypass_closed", "19"}, Case{"msp25_bypass_open", "13"},
                      Case{"msp25_bypass_open", "17"}, Case{"msp25_bypass_open", "19"},
                      Case{"msp25_no_specimen", "13"}, Case{"msp25_no_specimen", "17"},
                      Case{"msp25_no_specimen", "19"}),
    [](const auto& info) { return Name(info.param); });

class OnSweep : public ::testing::TestWithParam<Case> {};

// The 1-100 Hz sweep does NOT reach the goal of 0.2 % within 2 corrections
// (docs/correction.md, "What sets the sweep's floor", "The sweep: which model to invert", "The
// first correction from iteration 0", "The band that follows the error" and "A step gain
// measured per time window"); the floor within 1.5x the noise floor is reached on every rig.
// identification.trajectory auto inverts the identification run's model on it (content drift
// 27 > 4), correction.learning.origin drifting learns the first correction from iteration 0's
// replay against the origin, and inverse.harmonics drifting widens the band to where iteration
// 0's error lies above the noise (220-270 Hz) with one replay of an excitation there: 9 replays
// for 6 corrections; correction.learning.measured_step drifting takes every learned correction
// after the first with the gain per 1 s window measured from the last learned step (the record's
// gain is then gamma, 1, not gamma x step_gain). correction.change drifting makes every
// correction after the first from the branch fitted on the last replay's change (gain gamma x
// change.step_gain, 1; docs/correction.md, "The second step from a branch fitted on the
// change"). What is reached, and asserted so that a regression fails: at most one roll-back,
// iteration 1 within 1.6 % (measured 1.26-1.44 %; from the model alone 1.65-2.45 %, which fails
// it on every rig), iteration 2 within 0.45 % (0.333 %, 0.395 %, 0.399 %; the learned step
// before the branch 0.48-0.62 %, which fails it on every rig), 0.2 % within 5 corrections
// (4, 4, 5; before the branch 6 on the closed rig, never in 6 on the others) and the best of 6
// corrections within 1.5x the noise floor (1.17x closed, 1.12x open, 1.16x without specimen;
// before the branch 1.22x, 1.31x, 1.24x; without the band that follows the error and the
// measured step 1.53x, 1.99x, 1.82x).
TEST_P(OnSweep, FallsEveryCorrectionButStaysAboveTheGoal) {
  const Case& c = GetParam();
  const CampaignResult r = RunCampaign(c.rig, c.reference, DefaultSettings(Name(c)));
  ASSERT_EQ(r.outcome, CampaignOutcome::kMaxIterations) << r.message;
  EXPECT_EQ(r.trajectory_choice.rfind("model around the trajectory: rest (auto", 0), 0u)
      << r.trajectory_choice;
  EXPECT_EQ(r.band_choice.rfind("band: widened to ", 0), 0u) << r.band_choice;
  EXPECT_EQ(r.replays, 9);  // the identification run, 7 iterations and the harmonics' replay
  // Every iteration's replay number counts the harmonics' replay after iteration 0.
  ASSERT_EQ(r.iteration_replays.size(), r.iterations.size());
  EXPECT_EQ(r.iteration_replays[1], 4);
  EXPECT_EQ(r.iteration_replays.back(), r.replays);
  ASSERT_GE(r.iterations.size(), 3u);
  EXPECT_LE(r.iterations[1].metrics.rel_rms_error_percent, 1.6);
  EXPECT_LE(r.iterations[2].metrics.rel_rms_error_percent, 0.45);
  const int to = CorrectionsTo(r, 0.2);
  EXPECT_GE(to, 1);
  EXPECT_LE(to, 5);
  ASSERT_GT(r.noise_floor_percent, 0.0);
  EXPECT_LE(r.final_rel_rms_error_percent, 1.5 * r.noise_floor_percent);
  // The second correction is the change branch's (gamma x change.step_gain, 1; a learned step's
  // would be gamma x learning.step_gain, 0.7), and so is the third unless a roll-back reduced
  // gamma (at most one is allowed below).
  EXPECT_NEAR(r.iterations[2].gain, 1.0, 1e-12);
  ASSERT_GE(r.iterations.size(), 4u);
  if (!r.iterations[2].rolled_back) {
    EXPECT_NEAR(r.iterations[3].gain, 1.0, 1e-12);
  }
  int rollbacks = 0;
  for (const auto& it : r.iterations) rollbacks += it.rolled_back ? 1 : 0;
  EXPECT_LE(rollbacks, 1);
}

INSTANTIATE_TEST_SUITE_P(EveryRig, OnSweep,
                         ::testing::Values(Case{"msp25_bypass_closed", "sweep"},
                                           Case{"msp25_bypass_open", "sweep"},
                                           Case{"msp25_no_specimen", "sweep"}),
                         [](const auto& info) { return Name(info.param); });

// A model from another rig config recovers: the closed-bypass rig's model (identified here as
// `rigloop campaign` does, then reused as `--model` reuses its model.json) on the open-bypass
// rig and on the rig without specimen. No divergence: 0.2 % within 4 corrections (measured
// within 3), and the best of 6 within 2x the noise floor.
TEST(WrongRigModel, RecoversOnTheOpenRigAndWithoutSpecimen) {
  CampaignSettings identify = DefaultSettings("closed-model");
  identify.correction.max_iterations = 0;
  const CampaignResult closed = RunCampaign("msp25_bypass_closed", "5", identify);
  ASSERT_FALSE(closed.model_json.empty());
  const SavedModel model = ParseSavedModel(closed.model_json, "the closed rig's model", 1024.0);
  for (const std::string rig : {"msp25_bypass_open", "msp25_no_specimen"}) {
    const CampaignResult r = RunCampaign(rig, "5", DefaultSettings("closed-model-on-" + rig), &model);
    EXPECT_EQ(r.outcome, CampaignOutcome::kMaxIterations) << rig << ": " << r.message;
    const int to = CorrectionsTo(r, 0.2);
    EXPECT_GE(to, 1) << rig;
    EXPECT_LE(to, 4) << rig;
    ASSERT_GT(r.noise_floor_percent, 0.0);
    EXPECT_LE(r.final_rel_rms_error_percent, 2.0 * r.noise_floor_percent) << rig;
  }
}

// Learning against the model's inverse alone on the same rig and reference: identical up to the
// first learned correction (iteration 2), then lower; on the closed rig the best of 6
// corrections is at most 0.7 times the one without learning (measured 0.5 on road seed 5).
TEST(LearningAgainstNone, EndsLowerOnTheClosedRig) {
  CampaignSettings none = DefaultSettings("closed-5-none");
  none.correction.learning.mode = correction::LearningMode::kNone;
  const CampaignResult without = RunCampaign("msp25_bypass_closed", "5", none);
  const CampaignResult with = RunCampaign("msp25_bypass_closed", "5", DefaultSettings("closed-5-secant"));
  ASSERT_GE(without.iterations.size(), 3u);
  ASSERT_GE(with.iterations.size(), 3u);
  EXPECT_EQ(without.iterations[1].metrics.rel_rms_error_percent,
            with.iterations[1].metrics.rel_rms_error_percent);
  EXPECT_LE(with.final_rel_rms_error_percent, 0.7 * without.final_rel_rms_error_percent);
}

// Iterating on a nonlinear model (correction.nonlinear, docs/correction.md "Iterating on a
// nonlinear model"): with use always and corrections 1 on the closed rig's sweep the first
// correction comes from the model fitted to iteration 0 and the later ones from the learning.
// What is reached, asserted so that a regression fails: iteration 1 within 1.2 % (measured
// 1.116 %; the learning's first correction, the default, 1.318 % fails it) and iteration 2 within
// 0.6 % (0.535 %): not the goal's 0.2 %. Measured with the band of the settings
// (inverse.harmonics none): with the band that follows the error iteration 1 is 1.225 %.
TEST(NonlinearModel, FirstCorrectionOnTheClosedSweepBelowTheLearningsNotTheGoal) {
  CampaignSettings settings = DefaultSettings("closed-sweep-nonlinear");
  settings.harmonics = correction::LearningOrigin::kNone;
  settings.correction.nonlinear.use = correction::LearningOrigin::kAlways;
  settings.correction.nonlinear.corrections = 1;
  const CampaignResult r = RunCampaign("msp25_bypass_closed", "sweep", settings);
  ASSERT_EQ(r.outcome, CampaignOutcome::kMaxIterations) << r.message;
  ASSERT_GE(r.iterations.size(), 3u);
  EXPECT_LE(r.iterations[1].metrics.rel_rms_error_percent, 1.2);
  EXPECT_LE(r.iterations[2].metrics.rel_rms_error_percent, 0.6);
}

}  // namespace
}  // namespace rigloop::services
