// Tests of correction/fatigue: rainflow counting against the example of ASTM E1049-85 (its
// section 5.4.4 history -2, 1, -3, 5, -1, 3, -4, 4, -2 and the table of ranges it counts),
// pseudo-damage ratios of a signal against itself and a scaled copy, level crossings.
#include <cmath>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "correction/fatigue.hpp"

namespace rigloop::correction {
namespace {

Eigen::VectorXd AstmExample() {
  Eigen::VectorXd x(9);
  x << -2, 1, -3, 5, -1, 3, -4, 4, -2;
  return x;
}

// A seeded, road-like random signal: a random walk of turning points sampled linearly.
Eigen::VectorXd RandomSignal(unsigned seed, Eigen::Index n) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd x(n);
  double state = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    state = 0.95 * state + normal(rng);
    x[i] = 1e-3 * state;
  }
  return x;
}

TEST(Rainflow, GivesTheCycleTableOfAstmE1049Example) {
  const std::vector<RainflowCycle> cycles = RainflowCount(AstmExample());
  // The standard's table: range 3 -> 0.5, 4 -> 1.5, 6 -> 0.5, 8 -> 1.0, 9 -> 0.5 (none of
  // 1, 2, 5, 7, 10).
  std::map<int, double> by_range;
  for (const RainflowCycle& c : cycles) {
    ASSERT_NEAR(c.range, std::round(c.range), 1e-12);
    by_range[static_cast<int>(std::lround(c.range))] += c.count;
  }
  const std::map<int, double> expected = {{3, 0.5}, {4, 1.5}, {6, 0.5}, {8, 1.0}, {9, 0.5}};
  EXPECT_EQ(by_range, expected);
}

TEST(Rainflow, CountsEachCycleWithItsMeanInTheStandardsOrder) {
  const std::vector<RainflowCycle> cycles = RainflowCount(AstmExample());
  ASSERT_EQ(cycles.size(), 7u);
  // Counted: -2..1 (half), 1..-3 (half), -1..3 (full), -3..5 (half), residue 5..-4, -4..4, 4..-2.
  EXPECT_DOUBLE_EQ(cycles[0].mean, -0.5);
  EXPECT_DOUBLE_EQ(cycles[0].count, 0.5);
  EXPECT_DOUBLE_EQ(cycles[2].range, 4.0);
  EXPECT_DOUBLE_EQ(cycles[2].mean, 1.0);
  EXPECT_DOUBLE_EQ(cycles[2].count, 1.0);
  EXPECT_DOUBLE_EQ(cycles[3].range, 8.0);
  EXPECT_DOUBLE_EQ(cycles[3].mean, 1.0);
  EXPECT_DOUBLE_EQ(cycles[6].range, 6.0);
  EXPECT_DOUBLE_EQ(cycles[6].mean, 1.0);
}

TEST(Rainflow, SampledSignalCountsAsItsTurningPoints) {
  // The example sampled with plateaus and points in between gives the same cycles.
  Eigen::VectorXd x(17);
  x << -2, -0.5, 1, 1, -1, -3, 0, 5, 2, -1, 3, 3, 3, -4, 0, 4, -2;
  const std::vector<double> points = TurningPoints(x);
  const std::vector<double> expected = {-2, 1, -3, 5, -1, 3, -4, 4, -2};
  EXPECT_EQ(points, expected);
  EXPECT_NEAR(PseudoDamage(RainflowCount(x), 3.0), PseudoDamage(RainflowCount(AstmExample()), 3.0),
              1e-9);
}

TEST(Rainflow, RefusesNaN) {
  Eigen::VectorXd x = AstmExample();
  x[4] = std::nan("");
  EXPECT_THROW(RainflowCount(x), std::invalid_argument);
}

TEST(PseudoDamage, IsTheSumOfCountedRangesToTheSlope) {
  // 0.5 3^m + 1.5 4^m + 0.5 6^m + 8^m + 0.5 9^m for m = 3.
  const double expected = 0.5 * 27 + 1.5 * 64 + 0.5 * 216 + 512 + 0.5 * 729;
  EXPECT_NEAR(PseudoDamage(RainflowCount(AstmExample()), 3.0), expected, 1e-9 * expected);
  EXPECT_THROW(PseudoDamage({}, 0.0), std::invalid_argument);
}

TEST(PseudoDamage, OfASignalAgainstItselfIsOne) {
  const Eigen::VectorXd r = RandomSignal(7, 20000);
  for (const double m : {3.0, 5.0, 10.0}) {
    EXPECT_NEAR(PseudoDamageRatio(r, r, m), 1.0, 1e-12) << "m = " << m;
  }
}

TEST(PseudoDamage, OfAScaledCopyIsTheScaleToTheSlope) {
  const Eigen::VectorXd r = RandomSignal(11, 20000);
  for (const double a : {0.9, 1.07, 2.0}) {
    const Eigen::VectorXd y = a * r;
    for (const double m : {3.0, 5.0, 10.0}) {
      EXPECT_NEAR(PseudoDamageRatio(y, r, m), std::pow(a, m), 1e-9 * std::pow(a, m))
          << "a = " << a << ", m = " << m;
    }
  }
  // An offset does not change a range: the same damage.
  const Eigen::VectorXd shifted = r.array() + 0.01;
  EXPECT_NEAR(PseudoDamageRatio(shifted, r, 5.0), 1.0, 1e-9);
}

TEST(PseudoDamage, ComparisonHoldsTheThreeSlopes) {
  const Eigen::VectorXd r = RandomSignal(3, 5000);
  const FatigueComparison c = CompareFatigue(1.1 * r, r);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(c.damage_ratio[k], std::pow(1.1, FatigueComparison::kSlopes[k]), 1e-9 * c.damage_ratio[k]);
  }
  EXPECT_DOUBLE_EQ(c.response_cycles, c.reference_cycles);
  EXPECT_NEAR(c.response_max_range, 1.1 * c.reference_max_range, 1e-15);
  EXPECT_THROW(CompareFatigue(r, Eigen::VectorXd::Constant(100, 1.0)), std::invalid_argument);
}

TEST(LevelCrossings, CountsUpwardCrossingsOfEachLevel) {
  Eigen::Vector4d levels(-3.5, 0.0, 2.0, 4.5);
  const Eigen::VectorXd n = UpCrossings(AstmExample(), levels);
  // Rising legs: -2->1, -3->5, -1->3, -4->4.
  EXPECT_DOUBLE_EQ(n[0], 1.0);  // -4 -> 4 only (-3 -> 5 starts at -3 > -3.5)
  EXPECT_DOUBLE_EQ(n[1], 4.0);
  EXPECT_DOUBLE_EQ(n[2], 3.0);
  EXPECT_DOUBLE_EQ(n[3], 1.0);
  // -cos over 10 periods crosses its mean upwards 10 times.
  Eigen::VectorXd sine(1000);
  for (int i = 0; i < 1000; ++i) sine[i] = -std::cos(2 * 3.141592653589793 * 10 * i / 1000.0);
  EXPECT_DOUBLE_EQ(UpCrossings(sine, Eigen::VectorXd::Zero(1))[0], 10.0);
}

}  // namespace
}  // namespace rigloop::correction
