// Tests of correction/measured_step: the gain per time window from the last step's measured and
// predicted response (a known excess per window gives its inverse, clamped; weak or opposite
// windows fall back), and the per-sample profile between the windows' centres.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "correction/measured_step.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::correction {
namespace {

// A 4-window record (windows of 100 samples): a sine as the predicted change.
Eigen::VectorXd Predicted() {
  Eigen::VectorXd p(400);
  for (Eigen::Index i = 0; i < p.size(); ++i) p[i] = 1e-5 * std::sin(0.3 * static_cast<double>(i));
  return p;
}

TEST(MeasuredStepGains, AreTheTargetOverTheMeasuredExcessPerWindow) {
  const Eigen::VectorXd p = Predicted();
  // The rig responded 1.25x, 2x, 0.8x and 1.6x as much as predicted, with seeded noise 1 % of
  // the change.
  const double excess[] = {1.25, 2.0, 0.8, 1.6};
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-7);
  Eigen::VectorXd dy(p.size());
  for (Eigen::Index i = 0; i < p.size(); ++i) dy[i] = excess[i / 100] * p[i] + noise(rng);
  const Eigen::VectorXd g = MeasuredStepGains(p, dy, 100, 1.0, 0.7);
  ASSERT_EQ(g.size(), 4);
  EXPECT_NEAR(g[0], 0.8, 0.01);
  EXPECT_NEAR(g[1], 0.5, 0.01);
  EXPECT_DOUBLE_EQ(g[2], 1.0);  // 1 / 0.8 clamped to 1: never more than the full step
  EXPECT_NEAR(g[3], 0.625, 0.01);
  const Eigen::VectorXd half = MeasuredStepGains(p, dy, 100, 0.5, 0.7);
  EXPECT_NEAR(half[1], 0.25, 0.01);
  EXPECT_NEAR(half[0], 0.4, 0.01);
}

TEST(MeasuredStepGains, FallBackWhereTheStepIsWeakOrTheResponseOpposite) {
  Eigen::VectorXd p = Predicted();
  p.segment(100, 100) *= 1e-3;  // power 1e-6 of the others: below kMeasuredPowerFloor
  Eigen::VectorXd dy = 3.0 * p;  // a 3x excess: 1/3, above the clamp's lower end (0.25)
  dy.segment(300, 100) *= -1.0;  // the rig moved against the prediction
  const Eigen::VectorXd g = MeasuredStepGains(p, dy, 100, 1.0, 0.7);
  EXPECT_NEAR(g[0], 1.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(g[1], 0.7);
  EXPECT_NEAR(g[2], 1.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(g[3], 0.7);
  // A tenfold excess is clamped to kMinMeasuredGain.
  EXPECT_DOUBLE_EQ(MeasuredStepGains(p, 10.0 * p, 100, 1.0, 0.7)[0], kMinMeasuredGain);
  // The last window may be shorter than the others.
  EXPECT_EQ(MeasuredStepGains(p.head(350), dy.head(350), 100, 1.0, 0.7).size(), 4);
}

TEST(MeasuredStepGains, RefuseBadInput) {
  const Eigen::VectorXd p = Predicted();
  EXPECT_THROW(MeasuredStepGains(p, p.head(10), 100, 1.0, 0.7), std::invalid_argument);
  EXPECT_THROW(MeasuredStepGains(p, p, 0, 1.0, 0.7), std::invalid_argument);
  EXPECT_THROW(MeasuredStepGains(p, p, 100, 0.0, 0.7), std::invalid_argument);
  EXPECT_THROW(MeasuredStepGains(p, p, 100, 1.0, 1.5), std::invalid_argument);
  Eigen::VectorXd bad = p;
  bad[3] = std::nan("");
  EXPECT_THROW(MeasuredStepGains(p, bad, 100, 1.0, 0.7), std::invalid_argument);
}

TEST(GainProfile, IsLinearBetweenTheWindowsCentresAndConstantBeyond) {
  Eigen::VectorXd gains(3);
  gains << 0.5, 1.0, 0.25;
  // Windows of 10 over 25 samples: centres 4.5, 14.5 and 22 (the last window 20-24).
  const Eigen::VectorXd g = GainProfile(gains, 10, 25);
  ASSERT_EQ(g.size(), 25);
  EXPECT_DOUBLE_EQ(g[0], 0.5);
  EXPECT_DOUBLE_EQ(g[4], 0.5);
  EXPECT_NEAR(g[9], 0.5 + 0.5 * 4.5 / 10.0, 1e-15);
  EXPECT_NEAR(g[14], 0.5 + 0.5 * 9.5 / 10.0, 1e-15);
  EXPECT_NEAR(g[18], 1.0 - 0.75 * 3.5 / 7.5, 1e-15);
  EXPECT_DOUBLE_EQ(g[22], 0.25);
  EXPECT_DOUBLE_EQ(g[24], 0.25);
  for (Eigen::Index i = 1; i < g.size(); ++i) EXPECT_LE(std::abs(g[i] - g[i - 1]), 0.1 + 1e-12) << i;  // the steepest: 0.75 over 7.5
  EXPECT_THROW(GainProfile(gains, 10, 40), std::invalid_argument);
  EXPECT_THROW(GainProfile(Eigen::VectorXd(), 10, 25), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
