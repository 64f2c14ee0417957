// Tests of correction/trajectory_learning: the secant estimate of the rig's response from the
// replays (prior where the drive change has no energy, the rig where it has), and the session
// with learning on a plant whose gain the model misses by 60 %.
#include "correction/trajectory_learning.hpp"

#include <cmath>
#include <complex>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/reference_synthesis.hpp"
#include "correction/spectral.hpp"
#include "tests/correction/fake_plant.hpp"

namespace rigloop::correction {
namespace {

using testing::FakeTfPlant;
using testing::MakeLoopPlant;

constexpr double kFs = 512.0;

FrequencyDomainInverse InverseOfGain(const FakeTfPlant& plant, double gain, Eigen::Index n) {
  return *testing::InverseOf(plant, gain, n, kFs);
}

// Band-limited (0-30 Hz) seeded noise: the energy of a drive change is where a correction puts it.
Eigen::VectorXd BandNoise(Eigen::Index n, std::uint64_t seed, const FrequencyDomainInverse& inv) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1e-4);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = normal(rng);
  const Eigen::VectorXd f = inv.grid().FrequenciesHz(kFs);
  const Eigen::VectorXd mask = CosineBandMask(f, 0.0, 30.0, 5.0);
  return FilterOnGrid(x, mask.cast<std::complex<double>>(), inv.grid().fft_length);
}

// The plant's response is 1.6 times the model's: where the change has energy (below 30 Hz) the
// estimate follows the plant to within 5 %; where its energy is far below the noise's (above
// 50 Hz, where only the truncation of the band-limited change leaks) it stays within 2 % of the
// model.
TEST(TrajectoryLearning, FollowsTheRigWhereTheChangeHasEnergyAndTheModelElsewhere) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::Index n = 8 * 512;
  const FrequencyDomainInverse inv = InverseOfGain(plant, 1.0 / 1.6, n);
  LearningOptions options;
  SecantSums sums;
  EXPECT_THROW(LearnedResponse(inv, options, sums), std::invalid_argument);
  const Eigen::VectorXd du = BandNoise(n, 7, inv);
  const Eigen::VectorXd dy = plant.Play(du, 1) - plant.Play(Eigen::VectorXd::Zero(n), 2);
  AddSecantPair(inv, options, du, dy, &sums);
  EXPECT_EQ(sums.pairs, 1);
  EXPECT_GT(sums.noise, 0.0);
  const Eigen::VectorXcd g = LearnedResponse(inv, options, sums);
  const Eigen::VectorXd f = inv.grid().FrequenciesHz(kFs);
  int checked_in = 0, checked_out = 0;
  for (Eigen::Index k = 0; k < g.size(); ++k) {
    const std::complex<double> ratio = g[k] / inv.model_response()[k];
    if (f[k] > 2.0 && f[k] < 25.0) {
      EXPECT_NEAR(std::abs(ratio - 1.6), 0.0, 0.08) << f[k] << " Hz";
      ++checked_in;
    } else if (f[k] > 50.0) {
      EXPECT_NEAR(std::abs(ratio - 1.0), 0.0, 0.02) << f[k] << " Hz";
      ++checked_out;
    }
  }
  EXPECT_GT(checked_in, 100);
  EXPECT_GT(checked_out, 100);
}

TEST(TrajectoryLearning, RejectsBadOptionsAndRecords) {
  LearningOptions o;
  std::string error;
  EXPECT_TRUE(o.Validate(&error));
  o.forgetting = 1.5;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("learning.forgetting"), std::string::npos) << error;
  o = {};
  o.prior_std = 0.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(LearningModeFromString("secant"), LearningMode::kSecant);
  EXPECT_THROW(LearningModeFromString("broyden"), std::invalid_argument);

  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  const FrequencyDomainInverse inv = InverseOfGain(plant, 1.0, 1024);
  SecantSums sums;
  EXPECT_THROW(AddSecantPair(inv, {}, Eigen::VectorXd::Zero(1000), Eigen::VectorXd::Zero(1024), &sums),
               std::invalid_argument);
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(1024);
  bad[3] = std::nan("");
  EXPECT_THROW(AddSecantPair(inv, {}, bad, Eigen::VectorXd::Zero(1024), &sums), std::invalid_argument);
  EXPECT_TRUE(sums.empty());
}

Eigen::VectorXd Reference(std::uint64_t seed) {
  RoadReferenceOptions o;
  o.duration_s = 16.0;
  o.sample_rate_hz = kFs;
  o.seed = seed;
  o.band_high_hz = 25.0;
  o.peak_displacement_m = 0.03;
  o.peak_velocity_m_s = 0.8;
  return SynthesizeRoadReference(o);
}

std::vector<IterationRecord> RunWith(LearningMode mode, double model_gain, std::uint64_t seed,
                                     LearningOrigin origin = LearningOrigin::kNone) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(seed);
  CorrectionOptions options;
  options.learning.mode = mode;
  // Full learned steps: on this linear plant the learned gain is the plant's, and what is under
  // test is that it is learned (step_gain shortens learned steps for the MSP25's nonlinearity;
  // LearnedStepsTakeTheStepGain below).
  options.learning.step_gain = 1.0;
  options.learning.origin = origin;
  options.learning.origin_step_gain = 1.0;
  options.tolerance_percent = 0.0;
  options.stall_threshold = 0.0;
  options.max_iterations = 4;
  CorrectionSession session(r, kFs, plant.limits(), options,
                            testing::InverseOf(plant, model_gain, r.size(), kFs));
  RunSession(session, [&plant](const PendingDrive& d) {
    return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
  });
  EXPECT_TRUE(plant.violations().empty());
  return session.history();
}

// A model with 1/1.6 of the plant's gain: each correction overshoots by 60 %, so without
// learning the error falls by only 0.6 per replay; learning measures the gain from the first
// correction and the second correction lands at least 10 times closer than without.
TEST(TrajectoryLearning, SessionLearnsAGainTheModelMissed) {
  for (std::uint64_t seed : {21u, 22u}) {
    const auto none = RunWith(LearningMode::kNone, 1.0 / 1.6, seed);
    const auto secant = RunWith(LearningMode::kSecant, 1.0 / 1.6, seed);
    ASSERT_GE(none.size(), 3u);
    ASSERT_GE(secant.size(), 3u);
    // Identical until the first learned step.
    EXPECT_EQ(none[1].metrics.rel_rms_error_percent, secant[1].metrics.rel_rms_error_percent);
    const double e_none = none[2].metrics.rel_rms_error_percent;
    const double e_secant = secant[2].metrics.rel_rms_error_percent;
    std::printf("seed %llu: iteration 2 e_rel %.4f %% without learning, %.4f %% with\n",
                static_cast<unsigned long long>(seed), e_none, e_secant);
    EXPECT_LT(10.0 * e_secant, e_none);
  }
}

// Iteration 0's replay as a secant through the origin (learning.origin always): the first
// correction already inverts the plant's gain, not the model's 1/1.6 of it, so iteration 1 lands
// at least 10 times closer than the model's inverse alone (which overshoots by 60 %). `drifting`
// leaves a road reference (content drift below 4) to the model: bit for bit the same as `none`.
TEST(TrajectoryLearning, TheOriginPairTeachesTheFirstCorrection) {
  for (std::uint64_t seed : {21u, 22u}) {
    const auto model = RunWith(LearningMode::kSecant, 1.0 / 1.6, seed, LearningOrigin::kNone);
    const auto origin = RunWith(LearningMode::kSecant, 1.0 / 1.6, seed, LearningOrigin::kAlways);
    const auto drifting = RunWith(LearningMode::kSecant, 1.0 / 1.6, seed, LearningOrigin::kDrifting);
    ASSERT_GE(model.size(), 3u);
    ASSERT_GE(origin.size(), 2u);
    ASSERT_EQ(drifting.size(), model.size());
    EXPECT_EQ(model[0].metrics.rel_rms_error_percent, origin[0].metrics.rel_rms_error_percent);
    const double e_model = model[1].metrics.rel_rms_error_percent;
    const double e_origin = origin[1].metrics.rel_rms_error_percent;
    std::printf("seed %llu: iteration 1 e_rel %.4f %% from the model, %.4f %% from the origin pair\n",
                static_cast<unsigned long long>(seed), e_model, e_origin);
    EXPECT_LT(10.0 * e_origin, e_model);
    for (std::size_t k = 0; k < model.size(); ++k) {
      EXPECT_EQ(drifting[k].metrics.rel_rms_error_percent, model[k].metrics.rel_rms_error_percent);
    }
  }
  EXPECT_EQ(LearningOriginFromString("drifting"), LearningOrigin::kDrifting);
  EXPECT_EQ(ToString(LearningOrigin::kAlways), "always");
  EXPECT_THROW(LearningOriginFromString("sometimes"), std::invalid_argument);
  LearningOptions bad;
  bad.origin_drift_limit = 0.5;
  std::string error;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.origin_drift_limit must be finite and >= 1");
  bad = {};
  bad.origin_step_gain = 1.5;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.origin_step_gain must lie in (0, 1]");
}

// steady is drifting's complement: a road (its content stays put) is steady, a 1-100 Hz sweep
// drifts, and a reference too short to measure counts as steady. The campaign asks
// UsesNonlinearModel before the first replay (identification.trajectory auto), the session
// applies the same rule to nonlinear.use, whatever the learning mode.
TEST(TrajectoryLearning, SteadyIsTheComplementOfDriftingAndAShortReferenceIsSteady) {
  const Eigen::VectorXd road = Reference(7);
  SweepReferenceOptions so;
  so.duration_s = 16.0;
  so.sample_rate_hz = kFs;
  const Eigen::VectorXd sweep = SynthesizeSweepReference(so);
  const Eigen::VectorXd short_road = road.head(static_cast<Eigen::Index>(2.4 * kFs));
  CorrectionOptions o;
  o.learning.mode = LearningMode::kNone;
  auto uses = [&o](LearningOrigin use, const Eigen::VectorXd& r) {
    o.nonlinear.use = use;
    return UsesNonlinearModel(o, r, kFs);
  };
  EXPECT_TRUE(uses(LearningOrigin::kSteady, road));
  EXPECT_FALSE(uses(LearningOrigin::kDrifting, road));
  EXPECT_FALSE(uses(LearningOrigin::kSteady, sweep));
  EXPECT_TRUE(uses(LearningOrigin::kDrifting, sweep));
  EXPECT_TRUE(uses(LearningOrigin::kSteady, short_road));
  EXPECT_FALSE(uses(LearningOrigin::kDrifting, short_road));
  for (const Eigen::VectorXd* r : {&road, &sweep}) {
    EXPECT_TRUE(uses(LearningOrigin::kAlways, *r));
    EXPECT_FALSE(uses(LearningOrigin::kNone, *r));
  }
  // The limit decides: a sweep under a limit above its drift is steady.
  o.learning.origin_drift_limit = 1000.0;
  EXPECT_TRUE(uses(LearningOrigin::kSteady, sweep));
  EXPECT_EQ(LearningOriginFromString("steady"), LearningOrigin::kSteady);
  EXPECT_EQ(ToString(LearningOrigin::kSteady), "steady");
}

// A correction computed from a learned response is offered with gamma x step_gain, and the one
// learned from the origin pair alone with gamma x origin_step_gain; the first correction (from the
// model alone, learning.origin none) with gamma. (The model misses the gain by 1/1.6, so that
// every step improves and none is rolled back.)
TEST(TrajectoryLearning, LearnedStepsTakeTheStepGain) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(23);
  CorrectionOptions options;
  options.learning.step_gain = 0.7;
  options.tolerance_percent = 0.0;
  options.stall_threshold = 0.0;
  options.max_iterations = 3;
  for (LearningOrigin origin : {LearningOrigin::kNone, LearningOrigin::kAlways}) {
    options.learning.origin = origin;
    options.learning.origin_step_gain = 0.9;
    CorrectionSession session(r, kFs, plant.limits(), options,
                              testing::InverseOf(plant, 1.0 / 1.6, r.size(), kFs));
    RunSession(session, [&plant](const PendingDrive& d) {
      return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
    });
    const auto& h = session.history();
    ASSERT_EQ(h.size(), 4u) << session.message();
    // From the model (nothing learned yet), or from the origin pair alone.
    EXPECT_NEAR(h[1].gain, origin == LearningOrigin::kAlways ? 0.9 : 1.0, 1e-15)
        << ToString(origin);
    for (std::size_t k = 2; k < h.size(); ++k) {
      ASSERT_FALSE(h[k - 1].rolled_back);
      EXPECT_NEAR(h[k].gain, 0.7, 1e-15) << "iteration " << k << ", " << ToString(origin);
    }
  }
  CorrectionOptions bad = options;
  bad.learning.step_gain = 0.0;
  std::string error;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.step_gain must lie in (0, 1]");
}

}  // namespace
}  // namespace rigloop::correction
