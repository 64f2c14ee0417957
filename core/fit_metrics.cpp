#include "core/fit_metrics.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rigloop::core {
namespace {

void RequireSameLength(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat, const char* what) {
  if (y.size() != yhat.size() || y.size() == 0) {
    throw std::invalid_argument(std::string(what) + ": signals have lengths " +
                                std::to_string(y.size()) + " and " +
                                std::to_string(yhat.size()) + " (need equal and non-zero)");
  }
}

// Biased sample cross-covariance (1/N) sum_t a(t) b(t - k), k >= 0.
double CrossCov(const Eigen::VectorXd& a, const Eigen::VectorXd& b, Eigen::Index k) {
  const Eigen::Index n = a.size();
  if (k >= n) return 0.0;
  return a.tail(n - k).dot(b.head(n - k)) / static_cast<double>(n);
}

}  // namespace

double FitPercent(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat) {
  RequireSameLength(y, yhat, "fit");
  const double denom = (y.array() - y.mean()).matrix().norm();
  if (!(denom > 0.0)) throw std::invalid_argument("fit: measured output is constant");
  return 100.0 * (1.0 - (y - yhat).norm() / denom);
}

Eigen::VectorXd FitPercentPerChannel(const Eigen::MatrixXd& y, const Eigen::MatrixXd& yhat) {
  if (y.cols() != yhat.cols()) throw std::invalid_argument("fit: channel counts differ");
  Eigen::VectorXd out(y.cols());
  for (Eigen::Index j = 0; j < y.cols(); ++j) out(j) = FitPercent(y.col(j), yhat.col(j));
  return out;
}

double PaperRSquared(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat) {
  RequireSameLength(y, yhat, "R^2");
  const double denom = y.squaredNorm();
  if (!(denom > 0.0)) throw std::invalid_argument("R^2: measured output is identically zero");
  return 1.0 - (y - yhat).squaredNorm() / denom;
}

double CoefficientOfDetermination(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat) {
  RequireSameLength(y, yhat, "coefficient of determination");
  const double denom = (y.array() - y.mean()).matrix().squaredNorm();
  if (!(denom > 0.0)) throw std::invalid_argument("coefficient of determination: y is constant");
  return 1.0 - (y - yhat).squaredNorm() / denom;
}

InformationCriteria ComputeInformationCriteria(double loss, Eigen::Index samples,
                                               Eigen::Index parameters) {
  if (samples < 1 || parameters < 0 || !(loss >= 0.0) || !std::isfinite(loss)) {
    throw std::invalid_argument("information criteria: need samples >= 1, parameters >= 0 and "
                                "a finite non-negative loss");
  }
  const double n = static_cast<double>(samples);
  const double d = static_cast<double>(parameters);
  const double inf = std::numeric_limits<double>::infinity();
  // A perfect fit (loss 0) would give -inf; floor it so criteria stay comparable numbers.
  const double log_v = std::log(std::max(loss, std::numeric_limits<double>::min()));
  const double c = n * (std::log(2.0 * std::numbers::pi) + 1.0);
  InformationCriteria ic;
  ic.loss = loss;
  ic.fpe = (d < n) ? loss * (1.0 + d / n) / (1.0 - d / n) : inf;
  ic.aic = n * log_v + 2.0 * d + c;
  ic.aicc = (n > d + 1.0) ? ic.aic + 2.0 * d * (d + 1.0) / (n - d - 1.0) : inf;
  ic.bic = n * log_v + d * std::log(n) + c;
  return ic;
}

double TwoSidedNormalQuantile(double confidence) {
  if (!(confidence > 0.0 && confidence < 1.0)) {
    throw std::invalid_argument("confidence must lie in (0, 1), got " + std::to_string(confidence));
  }
  // Solve erf(z / sqrt 2) = confidence by Newton's method on a monotone function.
  double z = 2.0;
  for (int i = 0; i < 100; ++i) {
    const double f = std::erf(z / std::numbers::sqrt2) - confidence;
    const double df = std::sqrt(2.0 / std::numbers::pi) * std::exp(-0.5 * z * z);
    const double step = f / df;
    z = std::max(z - step, 0.5 * z);
    if (std::abs(step) < 1e-14) break;
  }
  return z;
}

std::string CorrelationTest::Summary() const {
  std::ostringstream out;
  out << violations << "/" << values.size() << " lags outside +-" << bound << " ("
      << 100.0 * confidence << "%)";
  return out.str();
}

CorrelationTest ResidualWhitenessTest(const Eigen::VectorXd& e, Eigen::Index max_lag,
                                      double confidence) {
  const Eigen::Index n = e.size();
  if (max_lag < 1 || max_lag >= n) {
    throw std::invalid_argument("whiteness test: max_lag " + std::to_string(max_lag) +
                                " must lie in [1, N) with N = " + std::to_string(n));
  }
  const Eigen::VectorXd ec = e.array() - e.mean();
  const double r0 = CrossCov(ec, ec, 0);
  if (!(r0 > 0.0)) throw std::invalid_argument("whiteness test: residuals are identically zero");
  CorrelationTest test;
  test.min_lag = 1;
  test.max_lag = max_lag;
  test.confidence = confidence;
  test.bound = TwoSidedNormalQuantile(confidence) / std::sqrt(static_cast<double>(n));
  test.values.resize(max_lag);
  for (Eigen::Index k = 1; k <= max_lag; ++k) {
    test.values(k - 1) = CrossCov(ec, ec, k) / r0;
    if (std::abs(test.values(k - 1)) > test.bound) ++test.violations;
  }
  test.passed = test.violations == 0;
  return test;
}

CorrelationTest InputResidualCorrelationTest(const Eigen::VectorXd& u, const Eigen::VectorXd& e,
                                             Eigen::Index max_lag, double confidence) {
  const Eigen::Index n = e.size();
  if (u.size() != n || max_lag < 0 || max_lag >= n) {
    throw std::invalid_argument("cross-correlation test: need equal lengths and 0 <= max_lag < N");
  }
  const Eigen::VectorXd ec = e.array() - e.mean();
  const Eigen::VectorXd uc = u.array() - u.mean();
  const double ree = CrossCov(ec, ec, 0);
  const double ruu = CrossCov(uc, uc, 0);
  if (!(ree > 0.0)) throw std::invalid_argument("cross-correlation test: residuals are zero");
  if (!(ruu > 0.0)) throw std::invalid_argument("cross-correlation test: input is constant");
  double p = 1.0;
  for (Eigen::Index m = 1; m <= max_lag; ++m) {
    p += 2.0 * (CrossCov(ec, ec, m) / ree) * (CrossCov(uc, uc, m) / ruu);
  }
  p = std::max(p, 1e-3);
  CorrelationTest test;
  test.min_lag = -max_lag;
  test.max_lag = max_lag;
  test.confidence = confidence;
  test.bound = TwoSidedNormalQuantile(confidence) * std::sqrt(p / static_cast<double>(n));
  test.values.resize(2 * max_lag + 1);
  const double norm = std::sqrt(ree * ruu);
  for (Eigen::Index k = -max_lag; k <= max_lag; ++k) {
    const double r = (k >= 0 ? CrossCov(ec, uc, k) : CrossCov(uc, ec, -k)) / norm;
    test.values(k + max_lag) = r;
    if (std::abs(r) > test.bound) ++test.violations;
  }
  test.passed = test.violations == 0;
  return test;
}

}  // namespace rigloop::core
