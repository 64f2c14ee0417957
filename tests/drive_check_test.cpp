// core::CheckDrive, the one drive check: each rule on a drive built to hit it, the messages, and
// core::ResampleLinear. Drives in m at 1024 Hz against the MSP25 limits (0.12 m, 2 m/s).
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/drive_check.hpp"
#include "core/resample.hpp"

namespace rigloop::core {
namespace {

constexpr double kFs = 1024.0;

RigLimits Msp25() {
  RigLimits limits;
  limits.stroke_m = 0.12;
  limits.velocity_m_s = 2.0;
  return limits;
}

TEST(CheckDrive, AcceptsASmoothDriveFromRestBackToRest) {
  Eigen::VectorXd x(2048);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    x[i] = 0.05 * (1.0 - std::cos(2.0 * M_PI * static_cast<double>(i) / 2047.0));
  }
  const DriveVerdict v = CheckDrive(x, kFs, kFs, Msp25());
  EXPECT_TRUE(v.accepted) << v.message;
  EXPECT_TRUE(v.message.empty());
}

TEST(CheckDrive, TheJumpFromRestAndBackCounts) {
  const Eigen::VectorXd constant = Eigen::VectorXd::Constant(100, 0.01);  // 10.24 m/s at sample 0
  DriveVerdict v = CheckDrive(constant, kFs, kFs, Msp25());
  EXPECT_FALSE(v.accepted);
  EXPECT_EQ(v.quantity, DriveQuantity::kVelocity);
  EXPECT_EQ(v.sample, 0);
  EXPECT_NEAR(v.value, 10.24, 1e-9);
  EXPECT_NE(v.message.find("the jump from rest at 0 m"), std::string::npos) << v.message;
  // Ramped in but left at 10 mm: the return to rest after the last sample.
  Eigen::VectorXd held = constant;
  for (Eigen::Index i = 0; i < 50; ++i) held[i] = 0.01 * static_cast<double>(i) / 50.0;
  v = CheckDrive(held, kFs, kFs, Msp25());
  EXPECT_FALSE(v.accepted);
  EXPECT_EQ(v.sample, 100);
  EXPECT_NE(v.message.find("after the last sample 99 (the return to rest"), std::string::npos)
      << v.message;
  // Without the rest jumps (a reference), the same signal passes.
  DriveCheckOptions within;
  within.from_rest = false;
  EXPECT_TRUE(CheckDrive(held, kFs, kFs, Msp25(), within).accepted);
}

TEST(CheckDrive, AlternatingSamplesAreSeenByOneSidedDifferences) {
  Eigen::VectorXd x(64);
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = (i % 2 == 0 ? 1.0 : -1.0) * 1e-3;
  const DriveVerdict v = CheckDrive(x, kFs, kFs, Msp25());
  EXPECT_FALSE(v.accepted);
  EXPECT_EQ(v.quantity, DriveQuantity::kVelocity);
  EXPECT_NEAR(v.value, 2.048, 1e-9);  // the central difference would be 0
}

TEST(CheckDrive, StrokeAccelerationMarginRateAndSamples) {
  RigLimits limits = Msp25();
  Eigen::VectorXd bell(4096);
  for (Eigen::Index i = 0; i < bell.size(); ++i) {
    bell[i] = 0.12 * 0.5 * (1.0 - std::cos(2.0 * M_PI * static_cast<double>(i) / 4095.0));
  }
  EXPECT_TRUE(CheckDrive(bell, kFs, kFs, limits).accepted);
  Eigen::VectorXd beyond = bell * (1.0 + 1e-6);
  DriveVerdict v = CheckDrive(beyond, kFs, kFs, limits);
  EXPECT_EQ(v.quantity, DriveQuantity::kStroke);
  EXPECT_EQ(v.sample, 2047);
  DriveCheckOptions margin;
  margin.margin = 0.02;
  v = CheckDrive(bell, kFs, kFs, limits, margin);
  EXPECT_EQ(v.quantity, DriveQuantity::kStroke);
  EXPECT_NEAR(v.limit, 0.1176, 1e-12);
  EXPECT_NE(v.message.find("(2 % margin)"), std::string::npos) << v.message;
  limits.acceleration_m_s2 = 0.1;  // the bell peaks at 0.06 (2 pi / 4 s)^2 = 0.148 m/s^2
  v = CheckDrive(bell, kFs, kFs, limits);
  EXPECT_EQ(v.quantity, DriveQuantity::kAcceleration);
  EXPECT_NEAR(v.value, 0.06 * std::pow(2.0 * M_PI * kFs / 4095.0, 2), 1e-4);

  v = CheckDrive(bell, 1000.0, kFs, Msp25());
  EXPECT_EQ(v.quantity, DriveQuantity::kSampleRate);
  EXPECT_NE(v.message.find("sampled at 1000 Hz but the rig plays at 1024 Hz"), std::string::npos);
  EXPECT_TRUE(CheckDrive(bell, kFs * (1 + 0.9e-6), kFs, Msp25()).accepted);
  EXPECT_EQ(CheckDrive(Eigen::VectorXd(), kFs, kFs, Msp25()).quantity, DriveQuantity::kSamples);
  Eigen::VectorXd nan = bell;
  nan[7] = std::numeric_limits<double>::quiet_NaN();
  v = CheckDrive(nan, kFs, kFs, Msp25());
  EXPECT_EQ(v.quantity, DriveQuantity::kSamples);
  EXPECT_EQ(v.sample, 7);
  EXPECT_THROW(CheckDrive(bell, kFs, kFs, RigLimits{0.0, 2.0, 0.0, 1.0}), std::invalid_argument);
}

TEST(SameSampleRate, OnePartPerMillion) {
  EXPECT_TRUE(SameSampleRate(1024.0, 1024.0 * (1 + 1e-6)));
  EXPECT_FALSE(SameSampleRate(1024.0, 1024.0 * (1 + 2e-6)));
  // A 60 s record whose t column has 10 significant digits: the rate from its span.
  const double last_t = std::round(61439.0 / 1024.0 * 1e8) / 1e8;  // 59.99902344
  EXPECT_TRUE(SameSampleRate(61439.0 / last_t, 1024.0));
  EXPECT_NE(61439.0 / last_t, 1024.0);
}

TEST(ResampleLinear, KeepsTheSpanAndNeverSteepens) {
  Eigen::VectorXd x(5);
  x << 0.0, 1.0, 0.0, -1.0, 0.0;
  const Eigen::VectorXd y = ResampleLinear(x, 8.0, 32.0);
  ASSERT_EQ(y.size(), 17);
  EXPECT_DOUBLE_EQ(y[4], 1.0);
  EXPECT_DOUBLE_EQ(y[2], 0.5);
  EXPECT_DOUBLE_EQ(y[16], 0.0);
  const double slope_in = 8.0, slope_out = (y.tail(16) - y.head(16)).cwiseAbs().maxCoeff() * 32.0;
  EXPECT_LE(slope_out, slope_in + 1e-12);
  EXPECT_THROW(ResampleLinear(Eigen::VectorXd(), 8.0, 32.0), std::invalid_argument);
  EXPECT_THROW(ResampleLinear(x, 0.0, 32.0), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::core
