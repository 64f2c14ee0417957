#include "core/state_space_model.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/state_space_kernels.hpp"

namespace rigloop::core {
namespace {

std::string Shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

void RequireFinite(const Eigen::MatrixXd& m, const char* name) {
  if (!m.allFinite()) {
    throw std::invalid_argument(std::string("state-space model: ") + name +
                                " has a non-finite entry");
  }
}

// C (zI - A)^-1 X + F at z = exp(i omega) for every omega.
std::vector<Eigen::MatrixXcd> Response(const Eigen::MatrixXd& a, const Eigen::MatrixXd& x,
                                       const Eigen::MatrixXd& c, const Eigen::MatrixXd& f,
                                       const Eigen::VectorXd& omega) {
  const Eigen::Index n = a.rows();
  std::vector<Eigen::MatrixXcd> out;
  out.reserve(static_cast<std::size_t>(omega.size()));
  const Eigen::MatrixXcd ac = a.cast<std::complex<double>>();
  const Eigen::MatrixXcd xc = x.cast<std::complex<double>>();
  const Eigen::MatrixXcd cc = c.cast<std::complex<double>>();
  for (Eigen::Index i = 0; i < omega.size(); ++i) {
    Eigen::MatrixXcd g = f.cast<std::complex<double>>();
    if (n > 0) {
      const std::complex<double> z = std::polar(1.0, omega(i));
      Eigen::MatrixXcd m = -ac;
      m.diagonal().array() += z;
      g += cc * m.partialPivLu().solve(xc);
    }
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace

double SpectralRadius(const Eigen::MatrixXd& m) {
  if (m.rows() == 0) return 0.0;
  return m.eigenvalues().cwiseAbs().maxCoeff();
}

StateSpaceModel::StateSpaceModel(Eigen::MatrixXd a, Eigen::MatrixXd b, Eigen::MatrixXd c,
                                 Eigen::MatrixXd d, Eigen::MatrixXd k, Eigen::VectorXd x0,
                                 double ts, Eigen::MatrixXd noise_covariance)
    : a_(std::move(a)), b_(std::move(b)), c_(std::move(c)), d_(std::move(d)) {
  const Eigen::Index n = a_.rows();
  if (a_.cols() != n) throw std::invalid_argument("state-space model: A is " + Shape(a_) +
                                                  ", not square");
  if (b_.rows() != n) throw std::invalid_argument("state-space model: B is " + Shape(b_) +
                                                  " but A has " + std::to_string(n) + " states");
  if (c_.cols() != n) throw std::invalid_argument("state-space model: C is " + Shape(c_) +
                                                  " but A has " + std::to_string(n) + " states");
  if (c_.rows() < 1) throw std::invalid_argument("state-space model: C has no output rows");
  if (d_.size() == 0) d_ = Eigen::MatrixXd::Zero(c_.rows(), b_.cols());
  if (d_.rows() != c_.rows() || d_.cols() != b_.cols()) {
    throw std::invalid_argument("state-space model: D is " + Shape(d_) + ", expected " +
                                std::to_string(c_.rows()) + "x" + std::to_string(b_.cols()));
  }
  RequireFinite(a_, "A");
  RequireFinite(b_, "B");
  RequireFinite(c_, "C");
  RequireFinite(d_, "D");
  set_k(k.size() == 0 ? Eigen::MatrixXd::Zero(n, c_.rows()) : k);
  set_x0(x0.size() == 0 ? Eigen::VectorXd::Zero(n) : x0);
  set_noise_covariance(noise_covariance.size() == 0
                           ? Eigen::MatrixXd::Identity(c_.rows(), c_.rows())
                           : noise_covariance);
  set_ts(ts);
}

void StateSpaceModel::set_x0(const Eigen::VectorXd& x0) {
  if (x0.size() != order()) {
    throw std::invalid_argument("state-space model: x0 has " + std::to_string(x0.size()) +
                                " entries, expected " + std::to_string(order()));
  }
  RequireFinite(x0, "x0");
  x0_ = x0;
}

void StateSpaceModel::set_k(const Eigen::MatrixXd& k) {
  if (k.rows() != order() || k.cols() != ny()) {
    throw std::invalid_argument("state-space model: K is " + Shape(k) + ", expected " +
                                std::to_string(order()) + "x" + std::to_string(ny()));
  }
  RequireFinite(k, "K");
  k_ = k;
}

void StateSpaceModel::set_noise_covariance(const Eigen::MatrixXd& lambda) {
  if (lambda.rows() != ny() || lambda.cols() != ny()) {
    throw std::invalid_argument("state-space model: noise covariance is " + Shape(lambda) +
                                ", expected " + std::to_string(ny()) + "x" +
                                std::to_string(ny()));
  }
  RequireFinite(lambda, "noise covariance");
  noise_covariance_ = lambda;
}

void StateSpaceModel::set_ts(double ts) {
  if (!(ts > 0.0) || !std::isfinite(ts)) {
    throw std::invalid_argument("state-space model: sample period " + std::to_string(ts) +
                                " is not positive and finite");
  }
  ts_ = ts;
}

void StateSpaceModel::CheckSignals(const Eigen::MatrixXd& u, const Eigen::MatrixXd* y) const {
  if (u.cols() != nu()) {
    throw std::invalid_argument("state-space model: input has " + std::to_string(u.cols()) +
                                " columns, model has " + std::to_string(nu()) + " inputs");
  }
  if (y != nullptr) {
    if (y->cols() != ny()) {
      throw std::invalid_argument("state-space model: output has " +
                                  std::to_string(y->cols()) + " columns, model has " +
                                  std::to_string(ny()) + " outputs");
    }
    if (y->rows() != u.rows()) {
      throw std::invalid_argument("state-space model: input has " + std::to_string(u.rows()) +
                                  " samples but output has " + std::to_string(y->rows()));
    }
  }
}

Eigen::MatrixXd StateSpaceModel::Simulate(const Eigen::MatrixXd& u) const {
  return Simulate(u, x0_);
}

Eigen::MatrixXd StateSpaceModel::Simulate(const Eigen::MatrixXd& u,
                                          const Eigen::VectorXd& x0) const {
  CheckSignals(u, nullptr);
  if (x0.size() != order()) {
    throw std::invalid_argument("state-space model: x0 has " + std::to_string(x0.size()) +
                                " entries, expected " + std::to_string(order()));
  }
  const Eigen::Index n_samples = u.rows();
  const Eigen::Index n = order(), m = nu(), l = ny();
  // Samples as columns; x(t+1) = [A B] [x; u], y(t) = [C D] [x; u] with w = [x; u].
  const Eigen::MatrixXd ut = u.transpose();
  Eigen::MatrixXd ab(n, n + m), cd(l, n + m);
  ab << a_, b_;
  cd << c_, d_;
  Eigen::MatrixXd yt(l, n_samples);
  Eigen::VectorXd w(n + m), x_next(n);
  w.head(n) = x0;
  for (Eigen::Index t = 0; t < n_samples; ++t) {
    std::copy_n(ut.data() + t * m, m, w.data() + n);
    kernels::Product(cd.data(), l, n + m, w.data(), yt.data() + t * l);
    kernels::Product(ab.data(), n, n + m, w.data(), x_next.data());
    std::copy_n(x_next.data(), n, w.data());
  }
  return yt.transpose();
}

Eigen::MatrixXd StateSpaceModel::Predict(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                         Eigen::Index k) const {
  CheckSignals(u, &y);
  if (k < 1) {
    throw std::invalid_argument("state-space model: prediction horizon " + std::to_string(k) +
                                " is less than 1");
  }
  const Eigen::Index n_samples = u.rows();
  if (k >= n_samples) return Simulate(u);
  const Eigen::MatrixXd ut = u.transpose();
  const Eigen::MatrixXd yt = y.transpose();
  const Eigen::Index n = order(), m = nu(), l = ny();
  // Predictor states xh(t|t-1), t = 0..N-1, as columns: xh(t+1) = [Abar Bbar K] [xh; u; y].
  Eigen::MatrixXd g(n, n + m + l);
  g << a_ - k_ * c_, b_ - k_ * d_, k_;
  Eigen::MatrixXd xh(n, n_samples);
  Eigen::VectorXd z(n + m + l), x_next(n);
  z.head(n) = x0_;
  for (Eigen::Index t = 0; t < n_samples; ++t) {
    std::copy_n(z.data(), n, xh.data() + t * n);
    std::copy_n(ut.data() + t * m, m, z.data() + n);
    std::copy_n(yt.data() + t * l, l, z.data() + n + m);
    kernels::Product(g.data(), n, n + m + l, z.data(), x_next.data());
    std::copy_n(x_next.data(), n, z.data());
  }
  Eigen::MatrixXd out(ny(), n_samples);
  if (k == 1) {
    out.noalias() = c_ * xh + d_ * ut;
    return out.transpose();
  }
  // yh(t|t-k): start at xh(t-k+1) (or x0 at time 0) and run k-1 noise-free steps.
  Eigen::MatrixXd ab(n, n + m), cd(l, n + m);
  ab << a_, b_;
  cd << c_, d_;
  Eigen::VectorXd w(n + m);
  for (Eigen::Index t = 0; t < n_samples; ++t) {
    const Eigen::Index start = t - k + 1;
    Eigen::Index j = start;
    if (start <= 0) {
      w.head(n) = x0_;
      j = 0;
    } else {
      w.head(n) = xh.col(start);
    }
    for (; j < t; ++j) {
      w.tail(m) = ut.col(j);
      kernels::Product(ab.data(), n, n + m, w.data(), x_next.data());
      w.head(n) = x_next;
    }
    w.tail(m) = ut.col(t);
    kernels::Product(cd.data(), l, n + m, w.data(), out.col(t).data());
  }
  return out.transpose();
}

Eigen::VectorXd StateSpaceModel::EstimateInitialState(const Eigen::MatrixXd& u,
                                                     const Eigen::MatrixXd& y,
                                                     Eigen::Index horizon) const {
  CheckSignals(u, &y);
  const Eigen::Index n = order();
  if (n == 0) return Eigen::VectorXd();
  const bool predictor = horizon == 1;
  const Eigen::MatrixXd a = predictor ? Eigen::MatrixXd(a_ - k_ * c_) : a_;
  const Eigen::Index l = ny();
  Eigen::Index rows = u.rows();
  const bool stable = core::SpectralRadius(a) < 1.0;
  if (!stable) rows = std::min<Eigen::Index>(rows, 10 * n);
  // The regressor's rows C a^t, transposed (column t l + r is row r of C a^t). For a stable a
  // they decay geometrically: once every entry is below kNegligible times the largest one seen,
  // the rest (and the samples they weigh) change no sum of the least squares beyond rounding
  // (their squares are 1e-60 of the first rows', their products with the residuals, summed over
  // the whole record, 1e-30 times N of them) and are left out.
  constexpr double kNegligible = 1e-30;
  const Eigen::MatrixXd at = a.transpose();
  Eigen::MatrixXd phit(n, rows * l);
  Eigen::MatrixXd obs_t = c_.transpose();  // (C a^t)'
  double largest = 0.0;
  Eigen::Index used = 0;
  while (used < rows) {
    phit.middleCols(used * l, l) = obs_t;
    ++used;
    const double now = obs_t.cwiseAbs().maxCoeff();
    largest = std::max(largest, now);
    if (stable && now < kNegligible * largest) break;
    const Eigen::MatrixXd prev = obs_t;
    obs_t.setZero();
    kernels::AddProduct(at.data(), n, n, prev.data(), l, obs_t.data());
  }
  StateSpaceModel from_rest = *this;
  from_rest.x0_.setZero();
  const Eigen::MatrixXd u_used = u.topRows(used);
  const Eigen::MatrixXd y_used = y.topRows(used);
  const Eigen::MatrixXd r =
      y_used - (predictor ? from_rest.Predict(u_used, y_used, 1) : from_rest.Simulate(u_used));
  const Eigen::MatrixXd phi = phit.leftCols(used * l).transpose();
  const Eigen::MatrixXd rt = r.transpose();
  const Eigen::VectorXd target = Eigen::Map<const Eigen::VectorXd>(rt.data(), used * l);
  return phi.colPivHouseholderQr().solve(target);
}

Eigen::MatrixXd StateSpaceModel::Residuals(const Eigen::MatrixXd& u,
                                           const Eigen::MatrixXd& y) const {
  return y - Predict(u, y, 1);
}

std::vector<Eigen::MatrixXcd> StateSpaceModel::FrequencyResponse(
    const Eigen::VectorXd& omega) const {
  return Response(a_, b_, c_, d_, omega);
}

std::vector<Eigen::MatrixXcd> StateSpaceModel::NoiseFrequencyResponse(
    const Eigen::VectorXd& omega) const {
  return Response(a_, k_, c_, Eigen::MatrixXd::Identity(ny(), ny()), omega);
}

Eigen::VectorXcd StateSpaceModel::FrequencyResponseG(const Eigen::VectorXd& omega) const {
  if (nu() != 1 || ny() != 1) {
    throw std::invalid_argument("state-space model: FrequencyResponseG needs a SISO model, this "
                                "one is " + std::to_string(ny()) + "x" + std::to_string(nu()));
  }
  const auto g = FrequencyResponse(omega);
  Eigen::VectorXcd out(omega.size());
  for (Eigen::Index i = 0; i < omega.size(); ++i) out(i) = g[static_cast<std::size_t>(i)](0, 0);
  return out;
}

Eigen::VectorXcd StateSpaceModel::Poles() const {
  if (order() == 0) return Eigen::VectorXcd();
  return a_.eigenvalues();
}

double StateSpaceModel::SpectralRadius() const { return core::SpectralRadius(a_); }

double StateSpaceModel::PredictorSpectralRadius() const {
  return core::SpectralRadius(a_ - k_ * c_);
}

Eigen::Index StateSpaceModel::IdentifiableParameters(bool with_d, bool with_x0) const {
  return order() * (nu() + 2 * ny()) + (with_d ? ny() * nu() : 0) + (with_x0 ? order() : 0);
}

}  // namespace rigloop::core
