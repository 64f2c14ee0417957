// Least squares on very long regressions without storing the regressor matrix: rows arrive in
// blocks and are folded into the triangular factor R of a QR factorisation of [Phi y], so
// memory is O(block x d) and the numerics are those of QR, not of the normal equations.
// Internal to the polynomial estimators.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

// One regressor column: scale * signal[t - lag], taken as 0 for t - lag < 0.
struct LaggedColumn {
  const double* signal = nullptr;
  int lag = 0;
  double scale = 1.0;
};

// out(r, j) = columns[j].scale * columns[j].signal[t0 + r - columns[j].lag] for r < rows.
// @pre out has at least `rows` rows and columns.size() columns.
void FillLaggedBlock(const std::vector<LaggedColumn>& columns, Eigen::Index t0,
                     Eigen::Index rows, Eigen::MatrixXd& out);

class QrLeastSquares {
 public:
  struct Solution {
    Eigen::VectorXd theta;               // argmin ||y - Phi theta||
    double residual_sum_squares = 0.0;   // ||y - Phi theta||^2
    bool rank_deficient = false;         // R has a (relatively) negligible pivot
    Eigen::MatrixXd unscaled_covariance; // (Phi^T Phi)^-1 = R^-1 R^-T
    Eigen::Index rows = 0;
  };

  explicit QrLeastSquares(Eigen::Index parameters, Eigen::Index block_rows = 1024);

  // Appends rows: phi is rows x parameters, y has rows entries.
  void Add(const Eigen::Ref<const Eigen::MatrixXd>& phi, const Eigen::Ref<const Eigen::VectorXd>& y);
  Solution Solve();

 private:
  void Flush();

  Eigen::Index p_;
  Eigen::Index block_rows_;
  Eigen::Index filled_ = 0;
  Eigen::Index total_rows_ = 0;
  Eigen::MatrixXd work_;  // (p+1 + block_rows) x (p+1); top p+1 rows hold R
};

// Gram matrix and cross vector of a regressor made of lagged signals, without forming it:
//   gram(i, j) = sum_t J(t, i) J(t, j),  cross(i) = sum_t J(t, i) target(t),
// J(t, j) = columns[j].scale * columns[j].signal[t - lag_j] (0 for t - lag_j < 0), over
// t = t_begin .. t_end-1. Columns sharing a signal pointer are shifts of one signal, so each
// entry is a lagged correlation: one dot product per distinct (signal pair, lag difference)
// over the bulk of the range plus a few edge terms. O(N (#signal pairs) (#lags)) instead of
// O(N d^2). @pre every signal and target readable on [0, t_end).
void LaggedGram(const std::vector<LaggedColumn>& columns, const double* target,
                Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
                Eigen::VectorXd& cross);

// Least squares of y(t) on the lagged columns over t = t_begin .. t_end-1 for a start, by the
// normal equations from LaggedGram (O(N x lags) instead of the O(N d^2) of a QR on the
// regressor): a start only has to lie in the basin of the optimum, which the minimiser then
// finds to its own tolerance. When the Gram matrix is too ill-conditioned for that (reciprocal
// condition below 1e-10, about 5 digits left) the QR least squares below is used.
Eigen::VectorXd StartLeastSquares(const std::vector<LaggedColumn>& columns, const double* y,
                                  Eigen::Index t_begin, Eigen::Index t_end);

// Least squares of y(t) on the lagged columns over t = t_begin .. t_end-1, in blocks.
QrLeastSquares::Solution LaggedLeastSquares(const std::vector<LaggedColumn>& columns,
                                            const double* y, Eigen::Index t_begin,
                                            Eigen::Index t_end);

}  // namespace rigloop::core
