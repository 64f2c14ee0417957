#include "correction/nonlinear_model.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>
#include <utility>

#include <Eigen/Cholesky>

#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

constexpr int kRegressors = 5;  // y_Q, v, tanh(v / v_1), tanh(v / v_2), |v| v
constexpr int kBranches = 2;    // direct, through G

// phi(x), x = G u, as columns (N x 5), and the same through G (N x 5).
void BaseRegressors(const Eigen::VectorXcd& g, const Eigen::VectorXcd& q, const Eigen::VectorXcd& dq,
                    Eigen::Index fft_length, const NonlinearModelOptions& options,
                    const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::MatrixXd* direct,
                    Eigen::MatrixXd* through_g) {
  const Eigen::Index n = u.size();
  const Eigen::VectorXcd spectrum = g.cwiseProduct(RealFft(u, fft_length));
  const Eigen::VectorXd yq = InverseRealFft(q.cwiseProduct(spectrum), fft_length, n);
  const Eigen::VectorXd v = InverseRealFft(dq.cwiseProduct(spectrum), fft_length, n);
  direct->resize(n, kRegressors);
  direct->col(0) = yq;
  direct->col(1) = v;
  for (Eigen::Index i = 0; i < n; ++i) {
    (*direct)(i, 2) = std::tanh(v[i] / options.velocity_1_m_s);
    (*direct)(i, 3) = std::tanh(v[i] / options.velocity_2_m_s);
    (*direct)(i, 4) = std::abs(v[i]) * v[i];
  }
  through_g->resize(n, kRegressors);
  for (int c = 0; c < kRegressors; ++c) {
    through_g->col(c) = FilterOnGrid(direct->col(c), g, fft_length);
  }
}

// out(n) += w x(n - m) where both lie in [0, N).
void AddShifted(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index m, double w,
                Eigen::Ref<Eigen::VectorXd> out) {
  const Eigen::Index n = x.size();
  const Eigen::Index len = n - std::abs(m);
  if (len <= 0) return;
  out.segment(std::max<Eigen::Index>(0, m), len) += w * x.segment(std::max<Eigen::Index>(0, -m), len);
}

Eigen::VectorXcd ComplexOf(const Eigen::VectorXd& x) { return x.cast<std::complex<double>>(); }

// j w Q on the grid, w in rad/s.
Eigen::VectorXcd DerivativeOnGrid(const FrequencyDomainInverse& inverse) {
  const Eigen::VectorXd& omega = inverse.grid().omega;
  const Eigen::VectorXd& q = inverse.robustness_filter();
  Eigen::VectorXcd dq(omega.size());
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    dq[k] = std::complex<double>(0.0, omega[k] * inverse.sample_rate_hz() * q[k]);
  }
  return dq;
}

double Percent(const Eigen::Ref<const Eigen::VectorXd>& e, const Eigen::Ref<const Eigen::VectorXd>& r,
               const EvaluationWindow& w) {
  return 100.0 * e.segment(w.begin, w.size()).norm() / r.segment(w.begin, w.size()).norm();
}

}  // namespace

std::string ToString(NonlinearLinearPart part) {
  return part == NonlinearLinearPart::kLearned ? "learned" : "model";
}

NonlinearLinearPart NonlinearLinearPartFromString(const std::string& name) {
  if (name == "model") return NonlinearLinearPart::kModel;
  if (name == "learned") return NonlinearLinearPart::kLearned;
  throw std::invalid_argument("unknown value '" + name + "' (model | learned)");
}

bool NonlinearModelOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (taps < 0 || taps > 32) return fail("nonlinear.taps must lie in [0, 32]");
  if (!(velocity_1_m_s > 0) || !std::isfinite(velocity_1_m_s)) {
    return fail("nonlinear.velocity_1_m_s must be finite and > 0");
  }
  if (!(velocity_2_m_s > 0) || !std::isfinite(velocity_2_m_s)) {
    return fail("nonlinear.velocity_2_m_s must be finite and > 0");
  }
  if (iterations < 1 || iterations > 100) return fail("nonlinear.iterations must lie in [1, 100]");
  if (!(step_gain > 0 && step_gain <= 1)) return fail("nonlinear.step_gain must lie in (0, 1]");
  if (!(ridge >= 0 && ridge < 1)) return fail("nonlinear.ridge must lie in [0, 1)");
  if (corrections < 0 || corrections > 100) {
    return fail("nonlinear.corrections must lie in [0, 100]");
  }
  return true;
}

Eigen::Index NonlinearModel::Parameters(int taps) {
  return static_cast<Eigen::Index>(kBranches) * kRegressors * (2 * taps + 1);
}

Eigen::MatrixXd NonlinearModel::Regressors(const FrequencyDomainInverse& inverse,
                                           const NonlinearModelOptions& options,
                                           const Eigen::Ref<const Eigen::VectorXd>& u) {
  const Eigen::Index n = inverse.grid().record_length;
  if (u.size() != n) {
    throw std::invalid_argument("nonlinear model: a drive must have " + std::to_string(n) +
                                " samples");
  }
  Eigen::MatrixXd direct;
  Eigen::MatrixXd through_g;
  BaseRegressors(inverse.model_response(), ComplexOf(inverse.robustness_filter()),
                 DerivativeOnGrid(inverse), inverse.grid().fft_length, options, u, &direct,
                 &through_g);
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(n, Parameters(options.taps));
  Eigen::Index col = 0;
  for (const Eigen::MatrixXd* base : {&direct, &through_g}) {
    for (int i = 0; i < kRegressors; ++i) {
      for (int m = -options.taps; m <= options.taps; ++m) {
        AddShifted(base->col(i), m, 1.0, phi.col(col));
        ++col;
      }
    }
  }
  return phi;
}

void NonlinearModel::AddReplay(const FrequencyDomainInverse& inverse,
                               const NonlinearModelOptions& options, const EvaluationWindow& window,
                               const Eigen::Ref<const Eigen::VectorXd>& u,
                               const Eigen::Ref<const Eigen::VectorXd>& y, NonlinearSums* sums) {
  const Eigen::Index n = inverse.grid().record_length;
  if (u.size() != n || y.size() != n) {
    throw std::invalid_argument("nonlinear model: a replay's drive and response must have " +
                                std::to_string(n) + " samples");
  }
  if (!u.allFinite() || !y.allFinite()) {
    throw std::invalid_argument("nonlinear model: a replay is not finite");
  }
  if (window.begin < 0 || window.end > n || window.size() <= 0) {
    throw std::invalid_argument("nonlinear model: the window lies outside the record");
  }
  const Eigen::Index p = Parameters(options.taps);
  if (!sums->empty() && (sums->gram.rows() != p || sums->moment.size() != p)) {
    throw std::invalid_argument("nonlinear model: the sums were made with another number of taps");
  }
  const Eigen::MatrixXd phi = Regressors(inverse, options, u);
  const Eigen::VectorXd d = y - FilterOnGrid(u, inverse.model_response(), inverse.grid().fft_length);
  const auto rows = phi.middleRows(window.begin, window.size());
  const auto dw = d.segment(window.begin, window.size());
  if (sums->empty()) {
    sums->gram = Eigen::MatrixXd::Zero(p, p);
    sums->moment = Eigen::VectorXd::Zero(p);
    sums->residual_square = 0.0;
  }
  sums->gram.noalias() += rows.transpose() * rows;
  sums->moment += rows.transpose() * dw;
  sums->residual_square += dw.squaredNorm();
  ++sums->replays;
}

NonlinearModel NonlinearModel::Fit(const FrequencyDomainInverse& inverse,
                                   const NonlinearModelOptions& options, const NonlinearSums& sums) {
  const Eigen::Index p = Parameters(options.taps);
  if (sums.empty() || sums.gram.rows() != p || sums.gram.cols() != p || sums.moment.size() != p) {
    throw std::invalid_argument("nonlinear model: no replay with these taps to fit to");
  }
  Eigen::MatrixXd a = sums.gram;
  const double tiny = 1e-14 * std::max(a.diagonal().maxCoeff(), std::numeric_limits<double>::min());
  for (Eigen::Index i = 0; i < p; ++i) a(i, i) += options.ridge * a(i, i) + tiny;
  Eigen::VectorXd theta = a.ldlt().solve(sums.moment);
  if (!theta.allFinite()) theta.setZero();  // no information: the linear model
  return NonlinearModel(inverse, options, std::move(theta));
}

NonlinearModel::NonlinearModel(const FrequencyDomainInverse& inverse,
                               const NonlinearModelOptions& options, Eigen::VectorXd theta)
    : options_(options),
      theta_(std::move(theta)),
      g_(inverse.model_response()),
      dq_(DerivativeOnGrid(inverse)),
      q_(ComplexOf(inverse.robustness_filter())),
      record_length_(inverse.grid().record_length),
      fft_length_(inverse.grid().fft_length) {
  if (theta_.size() != Parameters(options.taps)) {
    throw std::invalid_argument("nonlinear model: " + std::to_string(theta_.size()) +
                                " parameters, the taps need " +
                                std::to_string(Parameters(options.taps)));
  }
}

Eigen::VectorXd NonlinearModel::Branch(const Eigen::Ref<const Eigen::VectorXd>& u) const {
  if (u.size() != record_length_) {
    throw std::invalid_argument("nonlinear model: a drive must have " +
                                std::to_string(record_length_) + " samples");
  }
  Eigen::MatrixXd direct;
  Eigen::MatrixXd through_g;
  BaseRegressors(g_, q_, dq_, fft_length_, options_, u, &direct, &through_g);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(record_length_);
  Eigen::Index col = 0;
  for (const Eigen::MatrixXd* base : {&direct, &through_g}) {
    for (int i = 0; i < kRegressors; ++i) {
      for (int m = -options_.taps; m <= options_.taps; ++m) {
        AddShifted(base->col(i), m, theta_[col], out);
        ++col;
      }
    }
  }
  return out;
}

Eigen::VectorXd NonlinearModel::Simulate(const Eigen::Ref<const Eigen::VectorXd>& u) const {
  return FilterOnGrid(u, g_, fft_length_) + Branch(u);
}

ModelDriveResult NonlinearModel::Drive(const FrequencyDomainInverse& linear,
                                       const Eigen::Ref<const Eigen::VectorXd>& r,
                                       const Eigen::Ref<const Eigen::VectorXd>& u_b,
                                       const Eigen::Ref<const Eigen::VectorXd>& y_b,
                                       const EvaluationWindow& window,
                                       Eigen::Index taper_samples) const {
  const Eigen::Index n = record_length_;
  if (r.size() != n || u_b.size() != n || y_b.size() != n ||
      linear.grid().record_length != n) {
    throw std::invalid_argument("nonlinear model: the drive's records must have " +
                                std::to_string(n) + " samples");
  }
  const Eigen::VectorXd branch_b = Branch(u_b);
  Eigen::VectorXd step = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd yhat = y_b;
  ModelDriveResult best;
  best.predicted_error_percent = std::numeric_limits<double>::infinity();
  double previous = std::numeric_limits<double>::infinity();
  int growths = 0;
  for (int j = 1; j <= options_.iterations; ++j) {
    Eigen::VectorXd e = r - yhat;
    ApplyCosineTaper(e, taper_samples);
    step += linear.ApplyInverse(e);
    yhat = y_b + FilterOnGrid(step, linear.model_response(), linear.grid().fft_length) +
           Branch(u_b + step) - branch_b;
    const double err = Percent(r - yhat, r, window);
    if (j == 1) best.linear_error_percent = err;
    if (err < best.predicted_error_percent) {
      best.predicted_error_percent = err;
      best.iterations = j;
      best.drive_step = step;
    }
    growths = err > previous ? growths + 1 : 0;
    if (growths >= 2) break;
    previous = err;
  }
  return best;
}

}  // namespace rigloop::correction
