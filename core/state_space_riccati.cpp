#include "core/state_space_riccati.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <stdexcept>

#include "core/state_space_model.hpp"

namespace rigloop::core {

KalmanGainResult SteadyStateKalmanGain(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c,
                                       const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                                       const Eigen::MatrixXd& s, int max_iterations,
                                       double tolerance) {
  const Eigen::Index n = a.rows();
  const Eigen::Index ny = c.rows();
  if (a.cols() != n || c.cols() != n || q.rows() != n || q.cols() != n || r.rows() != ny ||
      r.cols() != ny || s.rows() != n || s.cols() != ny) {
    throw std::invalid_argument("Kalman gain: covariance shapes do not fit A (" +
                                std::to_string(n) + " states) and C (" + std::to_string(ny) +
                                " outputs)");
  }
  const Eigen::LLT<Eigen::MatrixXd> r_llt(r);
  if (r_llt.info() != Eigen::Success) {
    throw std::invalid_argument("Kalman gain: output noise covariance R is not positive definite");
  }
  KalmanGainResult result;
  // Remove the cross term: A_s = A - S R^-1 C, Q_s = Q - S R^-1 S'.
  const Eigen::MatrixXd r_inv_c = r_llt.solve(c);
  const Eigen::MatrixXd a_s = a - s * r_inv_c;
  Eigen::MatrixXd q_s = q - s * r_llt.solve(s.transpose());
  q_s = 0.5 * (q_s + q_s.transpose());
  // Doubling on the dual (control-form) equation X = Ad' X (I + G X)^-1 Ad + H with
  // Ad = A_s', G = C' R^-1 C, H = Q_s; H_k converges quadratically to P.
  Eigen::MatrixXd ak = a_s.transpose();
  Eigen::MatrixXd gk = c.transpose() * r_inv_c;
  Eigen::MatrixXd hk = q_s;
  const Eigen::MatrixXd eye = Eigen::MatrixXd::Identity(n, n);
  for (int it = 1; it <= max_iterations; ++it) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> w(eye + gk * hk);
    const Eigen::MatrixXd w_inv_a = w.solve(ak);
    const Eigen::MatrixXd w_inv_g = w.solve(gk);
    const Eigen::MatrixXd h_next = hk + ak.transpose() * hk * w_inv_a;
    const Eigen::MatrixXd g_next = gk + ak * w_inv_g * ak.transpose();
    const Eigen::MatrixXd a_next = ak * w_inv_a;
    const double change = (h_next - hk).norm();
    hk = 0.5 * (h_next + h_next.transpose());
    gk = 0.5 * (g_next + g_next.transpose());
    ak = a_next;
    result.iterations = it;
    if (!hk.allFinite()) break;
    if (change <= tolerance * std::max(1.0, hk.norm())) {
      result.converged = true;
      break;
    }
  }
  if (!result.converged || !hk.allFinite()) {
    result.converged = false;
    result.message = "Riccati doubling did not converge in " +
                     std::to_string(result.iterations) + " iterations; K set to 0";
    result.k = Eigen::MatrixXd::Zero(n, ny);
    result.p = Eigen::MatrixXd::Zero(n, n);
    result.innovation_covariance = r;
    return result;
  }
  result.p = hk;
  result.innovation_covariance = c * hk * c.transpose() + r;
  const Eigen::MatrixXd cross = a * hk * c.transpose() + s;
  result.k = result.innovation_covariance.llt().solve(cross.transpose()).transpose();
  const double rho = SpectralRadius(a - result.k * c);
  if (!(rho < 1.0)) {
    result.converged = false;
    result.message = "Riccati solution is not stabilising (|eig(A-KC)| = " +
                     std::to_string(rho) + "); K set to 0";
    result.k.setZero();
    return result;
  }
  result.message = "converged in " + std::to_string(result.iterations) + " doubling steps";
  return result;
}

}  // namespace rigloop::core
