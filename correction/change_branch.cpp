#include "correction/change_branch.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

// Rows per block of the normal equations: bounds the shifted regressors held at once
// (4,096 x 690 doubles for the default taps, 23 MB) instead of the whole record's.
constexpr Eigen::Index kChangeBlockRows = 4096;

void RequireRecord(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index n, const char* what) {
  if (x.size() != n) {
    throw std::invalid_argument(std::string("change branch: ") + what + " must have " +
                                std::to_string(n) + " samples");
  }
  if (!x.allFinite()) throw std::invalid_argument(std::string("change branch: ") + what + " is not finite");
}

// phi(y) as columns (N x 10).
Eigen::MatrixXd ChangeRegressors(const FrequencyDomainInverse& inverse,
                               const ChangeBranchOptions& options,
                               const Eigen::Ref<const Eigen::VectorXd>& y) {
  const Eigen::Index n = y.size();
  const Eigen::Index fft_length = inverse.grid().fft_length;
  const Eigen::VectorXd& q = inverse.robustness_filter();
  const Eigen::VectorXd& omega = inverse.grid().omega;
  const Eigen::VectorXcd spectrum = RealFft(y, fft_length);
  Eigen::VectorXcd yq(spectrum.size());
  Eigen::VectorXcd dyq(spectrum.size());
  for (Eigen::Index k = 0; k < spectrum.size(); ++k) {
    yq[k] = q[k] * spectrum[k];
    dyq[k] = std::complex<double>(0.0, omega[k] * inverse.sample_rate_hz()) * yq[k];
  }
  Eigen::MatrixXd phi(n, ChangeBranch::kRegressors);
  phi.col(0) = InverseRealFft(yq, fft_length, n);
  phi.col(1) = InverseRealFft(dyq, fft_length, n);
  const double v1 = options.velocity_1_m_s;
  const double v2 = options.velocity_2_m_s;
  const double k1 = options.knee_1_m_s;
  const double k2 = options.knee_2_m_s;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = phi(i, 1);
    phi(i, 2) = std::tanh(v / v1);
    phi(i, 3) = std::tanh(v / v2);
    phi(i, 4) = std::max(v, 0.0);
    phi(i, 5) = std::abs(v) * v;
    phi(i, 6) = std::max(v - k1, 0.0);
    phi(i, 7) = std::max(-v - k1, 0.0);
    phi(i, 8) = std::max(v - k2, 0.0);
    phi(i, 9) = std::max(-v - k2, 0.0);
  }
  return phi;
}

// Rows [begin, begin + rows) of the shifted regressors: column (i, m) at row n is phi_i(n - m),
// zero where n - m leaves the record.
Eigen::MatrixXd ChangeShiftedRows(const Eigen::MatrixXd& phi, const ChangeBranchOptions& options,
                            Eigen::Index begin, Eigen::Index rows) {
  const Eigen::Index n = phi.rows();
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(rows, ChangeBranch::Parameters(options));
  Eigen::Index col = 0;
  for (int i = 0; i < ChangeBranch::kRegressors; ++i) {
    for (int m = -options.taps_before; m <= options.taps_after; ++m) {
      // Rows r with 0 <= begin + r - m < n.
      const Eigen::Index first = std::max<Eigen::Index>(0, m - begin);
      const Eigen::Index last = std::min<Eigen::Index>(rows, n + m - begin);
      if (last > first) {
        x.col(col).segment(first, last - first) = phi.col(i).segment(begin + first - m, last - first);
      }
      ++col;
    }
  }
  return x;
}

}  // namespace

bool ChangeBranchOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (taps_before < 0 || taps_before > 64) return fail("change.taps_before must lie in [0, 64]");
  if (taps_after < 0 || taps_after > 256) return fail("change.taps_after must lie in [0, 256]");
  for (const auto& [name, value] : {std::pair{"velocity_1_m_s", velocity_1_m_s},
                                    std::pair{"velocity_2_m_s", velocity_2_m_s},
                                    std::pair{"knee_1_m_s", knee_1_m_s},
                                    std::pair{"knee_2_m_s", knee_2_m_s}}) {
    if (!(value > 0) || !std::isfinite(value)) {
      return fail(std::string("change.") + name + " must be finite and > 0");
    }
  }
  if (!(ridge >= 0 && ridge < 1)) return fail("change.ridge must lie in [0, 1)");
  if (!(step_gain > 0 && step_gain <= 1)) return fail("change.step_gain must lie in (0, 1]");
  if (corrections < 0 || corrections > 100) return fail("change.corrections must lie in [0, 100]");
  return true;
}

Eigen::Index ChangeBranch::Parameters(const ChangeBranchOptions& options) {
  return static_cast<Eigen::Index>(kRegressors) * (options.taps_before + options.taps_after + 1);
}

Eigen::VectorXd ChangeBranch::Branch(const FrequencyDomainInverse& inverse,
                                     const ChangeBranchOptions& options,
                                     const Eigen::Ref<const Eigen::VectorXd>& theta,
                                     const Eigen::Ref<const Eigen::VectorXd>& y) {
  const Eigen::Index n = inverse.grid().record_length;
  RequireRecord(y, n, "a response");
  if (theta.size() != Parameters(options)) {
    throw std::invalid_argument("change branch: " + std::to_string(theta.size()) +
                                " parameters, the taps need " + std::to_string(Parameters(options)));
  }
  const Eigen::MatrixXd phi = ChangeRegressors(inverse, options, y);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  Eigen::Index col = 0;
  for (int i = 0; i < kRegressors; ++i) {
    for (int m = -options.taps_before; m <= options.taps_after; ++m) {
      const Eigen::Index len = n - std::abs(m);
      if (len > 0) {
        out.segment(std::max<Eigen::Index>(0, m), len) +=
            theta[col] * phi.col(i).segment(std::max<Eigen::Index>(0, -m), len);
      }
      ++col;
    }
  }
  return out;
}

Eigen::VectorXd ChangeBranch::FitPair(const FrequencyDomainInverse& inverse,
                                      const ChangeBranchOptions& options,
                                      const EvaluationWindow& window,
                                      const Eigen::Ref<const Eigen::VectorXd>& u_k,
                                      const Eigen::Ref<const Eigen::VectorXd>& y_k,
                                      const Eigen::Ref<const Eigen::VectorXd>& u_b,
                                      const Eigen::Ref<const Eigen::VectorXd>& y_b) {
  const Eigen::Index n = inverse.grid().record_length;
  RequireRecord(u_k, n, "a drive");
  RequireRecord(y_k, n, "a response");
  RequireRecord(u_b, n, "a drive");
  RequireRecord(y_b, n, "a response");
  if (window.begin < 0 || window.end > n || window.size() <= 0) {
    throw std::invalid_argument("change branch: the window lies outside the record");
  }
  const Eigen::MatrixXd dphi = ChangeRegressors(inverse, options, y_k) - ChangeRegressors(inverse, options, y_b);
  const Eigen::VectorXd dd =
      (y_k - y_b) - FilterOnGrid(u_k - u_b, inverse.model_response(), inverse.grid().fft_length);
  const Eigen::Index p = Parameters(options);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(p, p);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(p);
  for (Eigen::Index begin = window.begin; begin < window.end; begin += kChangeBlockRows) {
    const Eigen::Index rows = std::min(kChangeBlockRows, window.end - begin);
    const Eigen::MatrixXd x = ChangeShiftedRows(dphi, options, begin, rows);
    a.selfadjointView<Eigen::Lower>().rankUpdate(x.transpose());
    b.noalias() += x.transpose() * dd.segment(begin, rows);
  }
  a = Eigen::MatrixXd(a.selfadjointView<Eigen::Lower>());
  const double tiny = 1e-14 * std::max(a.diagonal().maxCoeff(), std::numeric_limits<double>::min());
  for (Eigen::Index i = 0; i < p; ++i) a(i, i) += options.ridge * a(i, i) + tiny;
  Eigen::VectorXd theta = a.ldlt().solve(b);
  if (!theta.allFinite()) theta.setZero();  // no information: the linear model
  return theta;
}

Eigen::VectorXd ChangeBranch::Error(const FrequencyDomainInverse& inverse,
                                    const ChangeBranchOptions& options,
                                    const Eigen::Ref<const Eigen::VectorXd>& theta,
                                    const Eigen::Ref<const Eigen::VectorXd>& r,
                                    const Eigen::Ref<const Eigen::VectorXd>& y_b) {
  return (r - y_b) - (Branch(inverse, options, theta, r) - Branch(inverse, options, theta, y_b));
}

}  // namespace rigloop::correction
