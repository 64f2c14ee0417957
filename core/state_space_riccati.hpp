// The steady-state Kalman filter of a state-space model with given noise covariances: the
// filter algebraic Riccati equation solved by structure-preserving doubling. Subspace
// identification uses it to turn the residual covariances of its state sequence into the
// innovations-form gain K.
//
// Model: x(t+1) = A x + B u + w,  y = C x + D u + v,  E[w w'] = Q, E[w v'] = S, E[v v'] = R.
// Filter DARE for the one-step prediction-error covariance P:
//   P = A P A' + Q - (A P C' + S)(C P C' + R)^-1 (A P C' + S)'
//   K = (A P C' + S)(C P C' + R)^-1,   innovation covariance = C P C' + R.
// Shapes: A n x n, C ny x n, Q n x n, S n x ny, R ny x ny.
#pragma once

#include <string>

#include <Eigen/Core>

namespace rigloop::core {

struct KalmanGainResult {
  bool converged = false;
  int iterations = 0;
  std::string message;
  Eigen::MatrixXd k;                      // n x ny
  Eigen::MatrixXd p;                      // n x n, the stabilising solution
  Eigen::MatrixXd innovation_covariance;  // ny x ny
};

// @throws std::invalid_argument if the shapes do not fit A and C, or R is not positive
//         definite. A non-converged doubling (e.g. (C, A) not detectable) is reported in the
//         result, with K = 0.
KalmanGainResult SteadyStateKalmanGain(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c,
                                       const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                                       const Eigen::MatrixXd& s, int max_iterations = 100,
                                       double tolerance = 1e-12);

}  // namespace rigloop::core
