#include "core/fit_metrics.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

namespace rigloop::core {
namespace {

Eigen::VectorXd WhiteNoise(Eigen::Index n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> dist(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (Eigen::Index t = 0; t < n; ++t) x(t) = dist(rng);
  return x;
}

TEST(FitMetricsTest, FitPercentMatchesDefinition) {
  Eigen::VectorXd y(4);
  y << 1.0, 2.0, 3.0, 4.0;  // mean 2.5, ||y - mean|| = sqrt(5)
  Eigen::VectorXd yhat(4);
  yhat << 1.0, 2.0, 3.0, 5.0;  // ||y - yhat|| = 1
  EXPECT_NEAR(FitPercent(y, yhat), 100.0 * (1.0 - 1.0 / std::sqrt(5.0)), 1e-12);
  EXPECT_NEAR(FitPercent(y, y), 100.0, 1e-12);
  EXPECT_THROW(FitPercent(Eigen::VectorXd::Ones(4), yhat), std::invalid_argument);
  EXPECT_THROW(FitPercent(y, Eigen::VectorXd::Ones(3)), std::invalid_argument);
}

TEST(FitMetricsTest, PaperRSquaredIsNotMeanRemoved) {
  // y with a large offset: the paper's R^2 is near 1 even for yhat = mean, the mean-removed
  // coefficient of determination is 0.
  const Eigen::VectorXd y = (WhiteNoise(500, 1).array() + 100.0).matrix();
  const Eigen::VectorXd yhat = Eigen::VectorXd::Constant(500, y.mean());
  EXPECT_GT(PaperRSquared(y, yhat), 0.999);
  EXPECT_NEAR(CoefficientOfDetermination(y, yhat), 0.0, 1e-12);
  const double expected = 1.0 - (y - yhat).squaredNorm() / y.squaredNorm();
  EXPECT_NEAR(PaperRSquared(y, yhat), expected, 1e-14);
}

TEST(FitMetricsTest, InformationCriteriaFollowMatlabFormulas) {
  const double v = 0.25;
  const Eigen::Index n = 1000;
  const Eigen::Index d = 7;
  const InformationCriteria ic = ComputeInformationCriteria(v, n, d);
  const double c = n * (std::log(2.0 * M_PI) + 1.0);
  EXPECT_NEAR(ic.aic, n * std::log(v) + 2.0 * d + c, 1e-9);
  EXPECT_NEAR(ic.bic, n * std::log(v) + d * std::log(1000.0) + c, 1e-9);
  EXPECT_NEAR(ic.aicc - ic.aic, 2.0 * 7 * 8 / (1000.0 - 8.0), 1e-12);
  EXPECT_NEAR(ic.fpe, v * (1.0 + 0.007) / (1.0 - 0.007), 1e-14);
  // More parameters at the same loss must be penalised, harder by BIC than by AIC for large N.
  const InformationCriteria bigger = ComputeInformationCriteria(v, n, d + 1);
  EXPECT_NEAR(bigger.aic - ic.aic, 2.0, 1e-9);
  EXPECT_NEAR(bigger.bic - ic.bic, std::log(1000.0), 1e-9);
}

TEST(FitMetricsTest, NormalQuantileKnownValues) {
  EXPECT_NEAR(TwoSidedNormalQuantile(0.95), 1.959963985, 1e-8);
  EXPECT_NEAR(TwoSidedNormalQuantile(0.99), 2.575829304, 1e-8);
  EXPECT_THROW(TwoSidedNormalQuantile(1.0), std::invalid_argument);
}

TEST(FitMetricsTest, WhitenessTestAcceptsWhiteAndRejectsColouredNoise) {
  const Eigen::Index n = 4000;
  const Eigen::VectorXd e = WhiteNoise(n, 7);
  const CorrelationTest white = ResidualWhitenessTest(e, 20, 0.99);
  // 20 lags at 99%: the chance of one or more false alarms is ~18%; seeded, and we allow one.
  EXPECT_LE(white.violations, 1) << white.Summary();
  EXPECT_NEAR(white.bound, 2.5758 / std::sqrt(4000.0), 1e-4);
  Eigen::VectorXd coloured(n);
  coloured(0) = e(0);
  for (Eigen::Index t = 1; t < n; ++t) coloured(t) = 0.8 * coloured(t - 1) + e(t);
  const CorrelationTest bad = ResidualWhitenessTest(coloured, 20, 0.99);
  EXPECT_FALSE(bad.passed);
  EXPECT_NEAR(bad.values(0), 0.8, 0.05);  // lag-1 autocorrelation of an AR(1) with pole 0.8
}

TEST(FitMetricsTest, CrossCorrelationDetectsUnmodelledInputPath) {
  const Eigen::Index n = 4000;
  const Eigen::VectorXd u = WhiteNoise(n, 11);
  const Eigen::VectorXd w = WhiteNoise(n, 12);
  const CorrelationTest independent = InputResidualCorrelationTest(u, w, 10, 0.99);
  EXPECT_LE(independent.violations, 1) << independent.Summary();
  Eigen::VectorXd e = w;
  for (Eigen::Index t = 2; t < n; ++t) e(t) += 0.5 * u(t - 2);
  const CorrelationTest leaking = InputResidualCorrelationTest(u, e, 10, 0.99);
  EXPECT_FALSE(leaking.passed);
  // Lag +2 (index max_lag + 2) carries the leak: 0.5 / sqrt(1.25) ~ 0.447.
  EXPECT_NEAR(leaking.values(12), 0.5 / std::sqrt(1.25), 0.05);
}

}  // namespace
}  // namespace rigloop::core
