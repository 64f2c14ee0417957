// Tests of correction/drive_safety: the taper, the three policies, reference refusal, and the
// safety property: over many seeded random references and wrong models, no drive beyond the
// limits is ever played.
#include <cmath>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/drive_safety.hpp"
#include "correction/reference_synthesis.hpp"
#include "tests/correction/fake_plant.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::correction {
namespace {

TEST(CosineTaper, StartsAndEndsAtRestAndLeavesTheMiddle) {
  Eigen::VectorXd x = Eigen::VectorXd::Ones(100);
  ApplyCosineTaper(x, 10);
  EXPECT_LT(x[0], 0.03);
  EXPECT_LT(x[99], 0.03);
  EXPECT_NEAR(x[0], x[99], 1e-15);
  for (int i = 1; i < 10; ++i) EXPECT_GT(x[i], x[i - 1]);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(x.segment(10, 80), Eigen::VectorXd::Ones(80), 0.0));
  EXPECT_THROW(ApplyCosineTaper(x, 51), std::invalid_argument);
}

// Undone, a taper gives the drive back (to rounding), and a tapered drive's correction added to
// the undone drive is tapered once: S(T(u_b) + T(d)) = u_b + d where nothing is clipped.
TEST(CosineTaper, UndoneGivesTheDriveBack) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1e-3);
  Eigen::VectorXd u(200);
  for (Eigen::Index i = 0; i < u.size(); ++i) u[i] = g(rng);
  Eigen::VectorXd x = u;
  ApplyCosineTaper(x, 40);
  UndoCosineTaper(x, 40);
  EXPECT_TRUE(rigloop::testing::AllNearRel(x, u, 1e-12));
  Eigen::VectorXd tapered = u;
  ApplyCosineTaper(tapered, 40);
  Eigen::VectorXd twice = tapered;
  ApplyCosineTaper(twice, 40);
  EXPECT_LT(std::abs(twice[10]), 0.9 * std::abs(tapered[10]));  // what undoing it avoids
  EXPECT_THROW(UndoCosineTaper(x, 101), std::invalid_argument);
}

Eigen::VectorXd Sine(double amplitude_m, double f_hz, double fs, Eigen::Index n) {
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x[i] = amplitude_m * std::sin(2.0 * 3.14159265358979323846 * f_hz * static_cast<double>(i) / fs);
  }
  return x;
}

TEST(MakeSafeDrive, LeavesADriveWithinLimitsAloneExceptTheTaper) {
  const double fs = 1024.0;
  const Eigen::VectorXd x = Sine(0.01, 2.0, fs, 4096);
  DriveSafetyOptions o;
  const SafeDrive safe = MakeSafeDrive(x, fs, {}, o);
  EXPECT_FALSE(safe.clipped);
  EXPECT_FALSE(safe.refused);
  EXPECT_TRUE(safe.message.empty());
  EXPECT_TRUE(rigloop::testing::AllNearAbs(safe.drive_m.segment(1024, 2048), x.segment(1024, 2048), 0.0));
}

TEST(MakeSafeDrive, EachPolicyKeepsTheResultWithinLimits) {
  const double fs = 1024.0;
  const core::RigLimits limits;  // 0.125 m, 2 m/s
  // 0.2 m at 5 Hz: stroke 0.2 m and velocity 6.3 m/s, both beyond.
  const Eigen::VectorXd x = Sine(0.2, 5.0, fs, 4096);
  for (SafetyPolicy policy : {SafetyPolicy::kScale, SafetyPolicy::kClip, SafetyPolicy::kRefuse}) {
    DriveSafetyOptions o;
    o.policy = policy;
    const SafeDrive safe = MakeSafeDrive(x, fs, limits, o);
    if (policy == SafetyPolicy::kRefuse) {
      EXPECT_TRUE(safe.refused);
      EXPECT_EQ(safe.drive_m.size(), 0);
      EXPECT_NE(safe.message.find("stroke"), std::string::npos) << safe.message;
      continue;
    }
    EXPECT_FALSE(safe.refused) << ToString(policy);
    EXPECT_TRUE(safe.clipped);
    EXPECT_FALSE(safe.message.empty());
    EXPECT_EQ(core::CheckDrive(safe.drive_m, fs, fs, limits).message, "") << ToString(policy);
  }
  DriveSafetyOptions o;
  o.policy = SafetyPolicy::kScale;
  const SafeDrive scaled = MakeSafeDrive(x, fs, limits, o);
  // Velocity is binding: 2 m/s * 0.98 / (0.2 * 2 pi 5) (central differences shave a little).
  EXPECT_NEAR(scaled.scale, 0.98 * 2.0 / (0.2 * 2.0 * 3.14159265358979323846 * 5.0), 2e-3);
}

TEST(MakeSafeDrive, ChecksAccelerationWhenEnabled) {
  const double fs = 1024.0;
  core::RigLimits limits;
  limits.acceleration_m_s2 = 50.0;
  const Eigen::VectorXd x = Sine(0.01, 20.0, fs, 4096);  // 158 m/s^2
  const SafeDrive safe = MakeSafeDrive(x, fs, limits, {});
  EXPECT_TRUE(safe.clipped);
  EXPECT_NE(safe.message.find("acceleration"), std::string::npos) << safe.message;
  EXPECT_EQ(core::CheckDrive(safe.drive_m, fs, fs, limits).message, "");
}

TEST(MakeSafeDrive, RejectsBadInput) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(100);
  EXPECT_THROW(MakeSafeDrive(Eigen::VectorXd(), 1024.0, {}, {}), std::invalid_argument);
  x[3] = std::nan("");
  EXPECT_THROW(MakeSafeDrive(x, 1024.0, {}, {}), std::invalid_argument);
  EXPECT_THROW(SafetyPolicyFromString("maybe"), std::invalid_argument);
  EXPECT_EQ(SafetyPolicyFromString(ToString(SafetyPolicy::kClip)), SafetyPolicy::kClip);
}

TEST(RequireReferenceWithinLimits, NamesTheLimit) {
  const double fs = 1024.0;
  core::RigLimits limits;
  limits.acceleration_m_s2 = 100.0;
  auto message = [&](const Eigen::VectorXd& r) {
    try {
      RequireReferenceWithinLimits(r, fs, limits);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message(Sine(0.01, 1.0, fs, 2048)), "");
  EXPECT_EQ(message(Sine(0.2, 0.1, fs, 2048)).rfind("reference refused: stroke", 0), 0u);
  EXPECT_EQ(message(Sine(0.1, 4.0, fs, 2048)).rfind("reference refused: velocity", 0), 0u);
  EXPECT_EQ(message(Sine(0.01, 20.0, fs, 2048)).rfind("reference refused: acceleration", 0), 0u);
}

// The property: 60 seeded random references (random levels up to the limits) corrected with
// random wrong models (gain 0.2 .. 3, resonance off by up to 30 %, sometimes of the wrong sign)
// under each policy. The fake plant records any drive beyond the limits it is given.
TEST(DriveSafetyProperty, NoDriveBeyondTheLimitsIsEverPlayed) {
  const double fs = 256.0;
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int plays = 0, clipped = 0;
  for (int trial = 0; trial < 60; ++trial) {
    core::RigLimits limits;
    limits.stroke_m = 0.05 + 0.1 * unit(rng);
    limits.velocity_m_s = 0.5 + 1.5 * unit(rng);
    limits.acceleration_m_s2 = unit(rng) < 0.5 ? 0.0 : 40.0 + 100.0 * unit(rng);
    RoadReferenceOptions ro;
    ro.duration_s = 4.0;
    ro.sample_rate_hz = fs;
    ro.seed = static_cast<std::uint64_t>(trial) + 1;
    ro.band_high_hz = 5.0 + 20.0 * unit(rng);
    ro.peak_displacement_m = limits.stroke_m * (0.3 + 0.69 * unit(rng));
    ro.peak_velocity_m_s = limits.velocity_m_s * (0.3 + 0.69 * unit(rng));
    Eigen::VectorXd r = SynthesizeRoadReference(ro);
    if (limits.acceleration_m_s2 > 0) {
      // Keep the reference itself admissible: refusal is tested elsewhere.
      const Eigen::Index n = r.size();
      const double a = ((r.segment(2, n - 2) - 2.0 * r.segment(1, n - 2) + r.segment(0, n - 2)) *
                        (fs * fs)).cwiseAbs().maxCoeff();
      if (a > 0.9 * limits.acceleration_m_s2) r *= 0.9 * limits.acceleration_m_s2 / a;
    }
    const testing::FakeTfPlant plant_template = testing::MakeLoopPlant(fs, 8.0 + 10.0 * unit(rng), 0.2 + 0.5 * unit(rng),
                                                        1e-5, unit(rng) < 0.3 ? 1.5 : 0.0);
    testing::FakeTfPlant plant = plant_template;
    const testing::FakeTfPlant model = testing::MakeLoopPlant(
        fs, 12.0 * (0.7 + 0.6 * unit(rng)), 0.3 + 0.4 * unit(rng), 0.0);
    double gain = 0.2 + 2.8 * unit(rng);
    if (unit(rng) < 0.15) gain = -gain;
    InverseOptions io;
    io.band_high_hz = 30.0;
    io.transition_hz = 10.0;
    io.regularisation = 1e-6;
    auto inverse = std::make_shared<const FrequencyDomainInverse>(FrequencyDomainInverse::Build(
        [&](const Eigen::VectorXd& w) { return model.Response(w, gain); }, r.size(), fs, io));
    CorrectionOptions co;
    co.tolerance_percent = 0.0;
    co.stall_threshold = 0.0;
    co.max_iterations = 6;
    co.max_consecutive_rollbacks = 3;
    co.gain = 0.5 + unit(rng);
    co.safety.policy = trial % 2 == 0 ? SafetyPolicy::kScale : SafetyPolicy::kClip;
    co.safety.taper_s = 0.25;
    CorrectionSession session(r, fs, limits, co, inverse);
    int session_plays = 0;
    while (!session.done()) {
      const PendingDrive& d = session.pending();
      ASSERT_EQ(core::CheckDrive(d.drive_m, fs, fs, limits).message, "") << "trial " << trial;
      clipped += d.clipped ? 1 : 0;
      ++plays;
      ++session_plays;
      session.SubmitResponse(plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index)));
    }
    // The session's bound (correction_session.hpp): the iterations plus the repeats of the best
    // drive that measure the non-repeating floor when a streak could be replay scatter.
    EXPECT_LE(session_plays, co.max_iterations + 1 + co.floor_replays) << "trial " << trial;
  }
  EXPECT_GT(plays, 60);
  EXPECT_GT(clipped, 0) << "the property test never exercised clipping";
}

}  // namespace
}  // namespace rigloop::correction
