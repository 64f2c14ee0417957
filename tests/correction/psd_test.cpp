// Tests of correction/psd: the Welch PSD of white noise is flat at 2 sigma^2 / fs, its integral
// is the variance (Parseval), and a sine's power sits at its frequency.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "correction/psd.hpp"

namespace rigloop::correction {
namespace {

TEST(WelchPsd, WhiteNoiseIsFlatAtTwiceTheVarianceOverTheRate) {
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 2e-3);
  Eigen::VectorXd x(200000);
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = normal(rng);
  const double fs = 1024.0;
  WelchOptions o;
  o.segment_length = 1024;
  const PsdEstimate psd = EstimatePsdWelch(x, fs, o);
  ASSERT_EQ(psd.density.size(), 513);
  EXPECT_NEAR(psd.frequency_hz[512], 512.0, 1e-12);
  const double level = 2.0 * 4e-6 / fs;
  // Mean over the inner bins within 2 %; 390 segments (50 % overlap) average each bin.
  EXPECT_NEAR(psd.density.segment(10, 490).mean(), level, 0.02 * level);
  // Parseval: sum P df = variance within 2 %.
  EXPECT_NEAR(psd.density.sum() * fs / 1024.0, 4e-6, 0.02 * 4e-6);
}

TEST(WelchPsd, PutsASinesPowerAtItsFrequency) {
  const double fs = 1000.0, f0 = 125.0, a = 0.01;
  Eigen::VectorXd x(50000);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    x[i] = a * std::sin(2 * std::numbers::pi * f0 * static_cast<double>(i) / fs);
  }
  WelchOptions o;
  o.segment_length = 1000;
  const PsdEstimate psd = EstimatePsdWelch(x, fs, o);
  Eigen::Index peak = 0;
  psd.density.maxCoeff(&peak);
  EXPECT_NEAR(psd.frequency_hz[peak], f0, 1e-9);
  // Its power a^2/2 over the bins of the Hann main lobe, within 1 %.
  const double df = fs / 1000.0;
  EXPECT_NEAR(psd.density.segment(peak - 2, 5).sum() * df, a * a / 2, 0.01 * a * a / 2);
}

TEST(WelchPsd, RefusesShortOrBadInput) {
  EXPECT_THROW(EstimatePsdWelch(Eigen::VectorXd::Zero(100), 1000.0), std::invalid_argument);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5000);
  x[3] = std::nan("");
  EXPECT_THROW(EstimatePsdWelch(x, 1000.0), std::invalid_argument);
  EXPECT_THROW(EstimatePsdWelch(Eigen::VectorXd::Zero(5000), 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
