// Goodness-of-fit measures, information criteria and residual tests for identified models. They
// work on plain signals, so any model family (polynomial, state-space, Hammerstein-Wiener) can
// use them: simulate or predict with the model, then score the output here.
//
// Shapes: every signal is an N-vector (one output channel); the MIMO helpers take N x ny
// matrices and score each column.
#pragma once

#include <string>

#include <Eigen/Core>

namespace rigloop::core {

// MATLAB `compare` fit: 100 (1 - ||y - yhat||_2 / ||y - mean(y)||_2), in percent; 100 is a
// perfect fit and it can be negative. @throws std::invalid_argument if the lengths differ, if
// they are 0, or if y is constant (the normaliser is zero).
double FitPercent(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat);
// Column by column for N x ny matrices.
Eigen::VectorXd FitPercentPerChannel(const Eigen::MatrixXd& y, const Eigen::MatrixXd& yhat);

// The seed paper's R^2 (its eq. 13), NOT mean-removed:
//   R^2 = 1 - (1/N) sum |y - yhat|^2 / ((1/N) sum |y|^2),
// returned as a fraction (multiply by 100 for percent). @throws std::invalid_argument on
// length mismatch, empty input or y identically zero.
double PaperRSquared(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat);

// The usual mean-removed coefficient of determination 1 - SSE / sum (y - mean y)^2 (fraction).
double CoefficientOfDetermination(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat);

// Information criteria of a model with `parameters` free parameters whose N = `samples`
// residuals have mean square `loss` = (1/N) sum e^2 (MATLAB's loss function V, SISO).
// With c = N (log(2 pi) + 1) (the Gaussian likelihood constant), MATLAB conventions:
//   FPE  = V (1 + d/N) / (1 - d/N)
//   AIC  = N log V + 2 d + c
//   AICc = AIC + 2 d (d + 1) / (N - d - 1)
//   BIC  = N log V + d log N + c
// AICc and FPE are +inf when N <= d + 1.
struct InformationCriteria {
  double loss = 0.0;  // V
  double fpe = 0.0;
  double aic = 0.0;
  double aicc = 0.0;
  double bic = 0.0;
};
// @throws std::invalid_argument if samples < 1, parameters < 0 or loss is negative/non-finite.
InformationCriteria ComputeInformationCriteria(double loss, Eigen::Index samples,
                                               Eigen::Index parameters);

// A sample correlation test: values(k) for lags k = min_lag..max_lag (values(0) is lag
// min_lag), a symmetric confidence bound, and whether every value lies inside it.
struct CorrelationTest {
  Eigen::Index min_lag = 0;
  Eigen::Index max_lag = 0;
  Eigen::VectorXd values;   // normalised correlation, in [-1, 1]
  double bound = 0.0;       // |value| <= bound is consistent with "no correlation"
  double confidence = 0.0;  // e.g. 0.99
  Eigen::Index violations = 0;
  bool passed = false;
  std::string Summary() const;  // one line: "12/25 lags outside +-0.081 (99%)"
};

// Whiteness of the residuals e (MATLAB `resid`): r_e(k) = R_ee(k) / R_ee(0) for k = 1..max_lag,
// R_ee(k) = (1/N) sum_t e(t) e(t - k). Under "e is white", r_e(k) ~ N(0, 1/N); the bound is
// z_{(1+confidence)/2} / sqrt(N). @throws std::invalid_argument if max_lag < 1,
// max_lag >= N, confidence not in (0, 1), or e is identically zero.
CorrelationTest ResidualWhitenessTest(const Eigen::VectorXd& e, Eigen::Index max_lag,
                                      double confidence = 0.99);

// Independence of residuals e and input u: r_eu(k) = R_eu(k) / sqrt(R_ee(0) R_uu(0)) for
// k = -max_lag..max_lag, R_eu(k) = (1/N) sum_t e(t) u(t - k) (positive k: past inputs). Under
// independence with white e, the variance of r_eu(k) is P/N with
// P = sum_m r_e(m) r_u(m) ~ 1 + 2 sum_{m>=1} r_e(m) r_u(m) (Ljung 1999, eq. 16.64); the bound
// uses that P estimated to lag max_lag. Means of e and u are removed first.
// @throws std::invalid_argument on length mismatch, max_lag < 0 or >= N, constant u or zero e.
CorrelationTest InputResidualCorrelationTest(const Eigen::VectorXd& u, const Eigen::VectorXd& e,
                                             Eigen::Index max_lag, double confidence = 0.99);

// The standard-normal quantile z with P(|Z| <= z) = confidence (two-sided). @pre 0<confidence<1.
double TwoSidedNormalQuantile(double confidence);

}  // namespace rigloop::core
