// rig_sim/exp_tanh: ExpTanh against std::tanh (its absolute error, the one that reaches the
// model's states), its symmetry and limits, and its inline exp against std::exp, on seeded
// arguments.
#include "rig_sim/exp_tanh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace rigloop::rig_sim {
namespace {

// Two million seeded arguments: half uniform in [-25, 25], half log-uniform in magnitude
// 1e-30..30 with either sign, so every branch and the small arguments are covered.
TEST(ExpTanh, WithinAFewUlpOfOneOfStdTanh) {
  std::mt19937_64 g(17);
  std::uniform_real_distribution<double> uniform(-25.0, 25.0), decade(-30.0, 1.5);
  double worst = 0.0, worst_z = 0.0;
  for (int i = 0; i < 2'000'000; ++i) {
    const double z =
        (i % 2 == 0) ? uniform(g) : std::copysign(std::pow(10.0, decade(g)), uniform(g));
    const double d = std::abs(ExpTanh(z) - std::tanh(z));
    if (d > worst) {
      worst = d;
      worst_z = z;
    }
  }
  // Four roundings and exp's ~2 ulp bound it by 4.4e-16 (2 ulp of 1).
  EXPECT_LE(worst, 4.4e-16) << "at z = " << worst_z;
}

TEST(ExpTanh, OddZeroAtZeroOneBeyondTwentyAndNaNForNaN) {
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> uniform(0.0, 30.0);
  for (int i = 0; i < 100'000; ++i) {
    const double z = uniform(g);
    EXPECT_EQ(ExpTanh(-z), -ExpTanh(z)) << z;
    EXPECT_LE(std::abs(ExpTanh(z)), 1.0) << z;
  }
  EXPECT_EQ(ExpTanh(0.0), 0.0);
  EXPECT_TRUE(std::signbit(ExpTanh(-0.0)));
  EXPECT_EQ(ExpTanh(20.0), 1.0);
  EXPECT_EQ(ExpTanh(-1e300), -1.0);
  EXPECT_EQ(ExpTanh(std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_TRUE(std::isnan(ExpTanh(std::numeric_limits<double>::quiet_NaN())));
  // Where std::tanh is ±1 already (|z| >= 20, servo_hydraulics.hpp's Tanh), so is ExpTanh.
  EXPECT_EQ(std::tanh(20.0), 1.0);
}

TEST(ExpTanhExp, TheTableIsExp2AndExpIsWithinTwoUlpOfStdExp) {
  for (int j = 0; j < 16; ++j) {
    EXPECT_EQ(exp_tanh_detail::kExp2Sixteenths[j], std::exp2(j / 16.0)) << j;
  }
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> uniform(0.0, 40.0);  // ExpTanh's 2|z| < 40
  double worst = 0.0;
  for (int i = 0; i < 1'000'000; ++i) {
    const double x = uniform(g);
    worst = std::max(worst, std::abs(exp_tanh_detail::Exp(x) / std::exp(x) - 1.0));
  }
  EXPECT_LE(worst, 4.5e-16);
  EXPECT_EQ(exp_tanh_detail::Exp(0.0), 1.0);
}

}  // namespace
}  // namespace rigloop::rig_sim
