#include "core/hammerstein_wiener.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>

#include "core/state_space_model.hpp"

namespace rigloop::core {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// w(t) = sum_k b_k x(t - nk - k) - sum_k f_k w(t - k), zero initial conditions.
VectorXd FilterBF(const VectorXd& b, const VectorXd& f, int nk, const VectorXd& x) {
  const Index n = x.size();
  VectorXd w(n);
  for (Index t = 0; t < n; ++t) {
    double acc = 0.0;
    for (Index k = 0; k < b.size(); ++k) {
      const Index s = t - nk - k;
      if (s >= 0) acc += b(k) * x(s);
    }
    for (Index k = 0; k < f.size(); ++k) {
      const Index s = t - 1 - k;
      if (s >= 0) acc -= f(k) * w(s);
    }
    w(t) = acc;
  }
  return w;
}

VectorXd Shift(const VectorXd& x, Index lag) {
  VectorXd out = VectorXd::Zero(x.size());
  if (lag < x.size()) out.tail(x.size() - lag) = x.head(x.size() - lag);
  return out;
}

bool Stable(const VectorXd& f) {
  if (f.size() == 0) return true;
  MatrixXd comp = MatrixXd::Zero(f.size(), f.size());
  comp.row(0) = -f.transpose();
  if (f.size() > 1) comp.bottomLeftCorner(f.size() - 1, f.size() - 1).setIdentity();
  return SpectralRadius(comp) < 1.0 - 1e-10;
}

double Quantile(VectorXd x, double p) {
  std::sort(x.data(), x.data() + x.size());
  const double pos = p * static_cast<double>(x.size() - 1);
  const auto i = static_cast<Index>(std::floor(pos));
  const Index j = std::min<Index>(i + 1, x.size() - 1);
  return x(i) + (pos - static_cast<double>(i)) * (x(j) - x(i));
}

struct Fit {
  HammersteinWienerModel model;
  double loss = 0.0;
  int iterations = 0;
  bool converged = false;
};

double Loss(const HammersteinWienerModel& m, const VectorXd& u, const VectorXd& y) {
  return (y - m.Simulate(u)).squaredNorm() / static_cast<double>(y.size());
}

// Levenberg-Marquardt over the free blocks (input theta, b, f, output theta).
Fit Refine(const HammersteinWienerModel& start, const VectorXd& u, const VectorXd& y,
           bool free_in, bool free_out, int max_iterations, double tolerance) {
  Fit fit{start, Loss(start, u, y), 0, false};
  const Index n = u.size();
  double mu = 1e-3;
  int small = 0;
  for (int iter = 1; iter <= max_iterations; ++iter) {
    const HammersteinWienerModel& m = fit.model;
    const Index p_in = free_in ? m.input().parameters() : 0;
    const Index nb = m.b().size(), nf = m.f().size();
    const Index p_out = free_out ? m.output().parameters() : 0;
    const Index p = p_in + nb + nf + p_out;
    const VectorXd v = m.input().Evaluate(u);
    const VectorXd w = FilterBF(m.b(), m.f(), m.nk(), v);
    const VectorXd gp = m.output().Slope(w);
    const VectorXd e = y - m.output().Evaluate(w);
    MatrixXd jac(n, p);
    const VectorXd one = VectorXd::Ones(1);
    const VectorXd vf = FilterBF(one, m.f(), 0, v);
    const VectorXd wf = FilterBF(one, m.f(), 0, w);
    if (p_in > 0) {
      const MatrixXd dv = m.input().ParameterJacobian(u);
      for (Index i = 0; i < p_in; ++i) {
        jac.col(i) = -gp.cwiseProduct(FilterBF(m.b(), m.f(), m.nk(), dv.col(i)));
      }
    }
    for (Index k = 0; k < nb; ++k) jac.col(p_in + k) = -gp.cwiseProduct(Shift(vf, m.nk() + k));
    for (Index k = 0; k < nf; ++k) jac.col(p_in + nb + k) = gp.cwiseProduct(Shift(wf, k + 1));
    if (p_out > 0) jac.rightCols(p_out) = -m.output().ParameterJacobian(w);
    MatrixXd jtj = MatrixXd::Zero(p, p);
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(jac.transpose());
    jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
    const VectorXd jte = jac.transpose() * e;
    const VectorXd diag =
        jtj.diagonal().cwiseMax(1e-12 * std::max(jtj.diagonal().maxCoeff(), 1e-300));
    bool accepted = false;
    Fit trial = fit;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      MatrixXd lhs = jtj;
      lhs.diagonal() += mu * diag;
      const VectorXd step = -lhs.ldlt().solve(jte);
      if (!step.allFinite()) {
        mu *= 10.0;
        continue;
      }
      StaticNonlinearity in = m.input(), out = m.output();
      if (p_in > 0) in.set_theta(in.theta() + step.head(p_in));
      if (p_out > 0) out.set_theta(out.theta() + step.tail(p_out));
      const VectorXd b = m.b() + step.segment(p_in, nb);
      const VectorXd f = m.f() + step.segment(p_in + nb, nf);
      if (Stable(f)) {
        HammersteinWienerModel cand(in, b, f, m.nk(), out, m.ts());
        const double loss = Loss(cand, u, y);
        if (std::isfinite(loss) && loss < fit.loss) {
          trial.model = cand;
          trial.loss = loss;
          accepted = true;
          break;
        }
      }
      mu *= 10.0;
    }
    fit.iterations = iter;
    if (!accepted) {
      fit.converged = true;
      break;
    }
    const double improvement = (fit.loss - trial.loss) / std::max(fit.loss, 1e-300);
    fit.model = trial.model;
    fit.loss = trial.loss;
    mu = std::max(mu / 10.0, 1e-10);
    if (improvement < tolerance) {
      if (++small >= 2) {
        fit.converged = true;
        break;
      }
    } else {
      small = 0;
    }
  }
  return fit;
}

// ARX(nf, nb, nk) least squares on (v, y) as the start of the OE block; F = 1 if unstable.
void ArxStart(const VectorXd& v, const VectorXd& y, int nb, int nf, int nk, VectorXd* b,
              VectorXd* f) {
  const Index n = v.size();
  MatrixXd phi = MatrixXd::Zero(n, nf + nb);
  for (int k = 0; k < nf; ++k) phi.col(k) = -Shift(y, k + 1);
  for (int k = 0; k < nb; ++k) phi.col(nf + k) = Shift(v, nk + k);
  const VectorXd theta = phi.colPivHouseholderQr().solve(y);
  *f = theta.head(nf);
  *b = theta.tail(nb);
  if (!Stable(*f) || !f->allFinite()) {
    *f = VectorXd::Zero(nf);
    *b = MatrixXd(phi.rightCols(nb)).colPivHouseholderQr().solve(y);
  }
}

// Linear OE fit of y on v (no nonlinearities held free).
Fit LinearFit(const StaticNonlinearity& in, const StaticNonlinearity& out, const VectorXd& u,
              const VectorXd& y, const HammersteinWienerOptions& o, double ts, int iterations) {
  VectorXd b, f;
  ArxStart(in.Evaluate(u), y, o.nb, o.nf, o.nk, &b, &f);
  const HammersteinWienerModel start(in, b, f, o.nk, out, ts);
  return Refine(start, u, y, false, false, iterations, o.tolerance);
}

}  // namespace

HammersteinWienerModel::HammersteinWienerModel(StaticNonlinearity input, Eigen::VectorXd b,
                                               Eigen::VectorXd f, int nk,
                                               StaticNonlinearity output, double ts)
    : input_(std::move(input)), output_(std::move(output)), b_(std::move(b)), f_(std::move(f)),
      nk_(nk), ts_(ts) {
  if (b_.size() < 1) throw std::invalid_argument("Hammerstein-Wiener: nb must be >= 1");
  if (nk_ < 0) throw std::invalid_argument("Hammerstein-Wiener: nk " + std::to_string(nk) + " < 0");
  if (!b_.allFinite() || !f_.allFinite()) {
    throw std::invalid_argument("Hammerstein-Wiener: non-finite B or F coefficient");
  }
}

Eigen::Index HammersteinWienerModel::parameters() const {
  return input_.parameters() + b_.size() + f_.size() + output_.parameters();
}

Eigen::VectorXd HammersteinWienerModel::LinearOutput(const Eigen::VectorXd& u) const {
  return FilterBF(b_, f_, nk_, input_.Evaluate(u));
}

Eigen::VectorXd HammersteinWienerModel::Simulate(const Eigen::VectorXd& u) const {
  return output_.Evaluate(LinearOutput(u));
}

Eigen::VectorXcd HammersteinWienerModel::FrequencyResponseG(const Eigen::VectorXd& omega) const {
  Eigen::VectorXcd g(omega.size());
  for (Index i = 0; i < omega.size(); ++i) {
    const std::complex<double> zi = std::polar(1.0, -omega(i));  // z^-1
    std::complex<double> num = 0.0, den = 1.0, p = std::pow(zi, nk_);
    for (Index k = 0; k < b_.size(); ++k, p *= zi) num += b_(k) * p;
    p = zi;
    for (Index k = 0; k < f_.size(); ++k, p *= zi) den += f_(k) * p;
    g(i) = num / den;
  }
  return g;
}

bool HammersteinWienerOptions::Validate(std::string* error) const {
  const auto fail = [&](const std::string& what) {
    if (error) *error = "hw: " + what;
    return false;
  };
  if (nb < 1) return fail("nb " + std::to_string(nb) + " < 1");
  if (nf < 0) return fail("nf " + std::to_string(nf) + " < 0");
  if (nk < 0) return fail("nk " + std::to_string(nk) + " < 0");
  if (max_iterations < 0) return fail("max_iterations < 0");
  return true;
}

std::string ToString(HammersteinWienerStatus status) {
  return status == HammersteinWienerStatus::kConverged ? "converged" : "max_iterations";
}

std::string HammersteinWienerResult::BriefReport() const {
  std::ostringstream os;
  os << "hw(" << model.b().size() << "," << model.f().size() << "," << model.nk()
     << ", in=" << ToString(model.input().spec()) << ", out=" << ToString(model.output().spec())
     << "): " << ToString(status) << " after " << iterations << " iterations, loss "
     << linear_loss << " (linear) -> " << loss;
  if (!message.empty()) os << "; " << message;
  return os.str();
}

HammersteinWienerResult EstimateHammersteinWiener(const Eigen::VectorXd& u,
                                                  const Eigen::VectorXd& y,
                                                  const HammersteinWienerOptions& o, double ts) {
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument(error);
  if (u.size() != y.size()) {
    throw std::invalid_argument("hw: input has " + std::to_string(u.size()) +
                                " samples but output has " + std::to_string(y.size()));
  }
  if (!u.allFinite() || !y.allFinite()) throw std::invalid_argument("hw: data contain NaN or inf");
  const StaticNonlinearity identity;
  StaticNonlinearity in0 = StaticNonlinearity::Initial(o.input, u);
  const Index total = in0.parameters() + o.nb + o.nf + o.nk +
                      StaticNonlinearity::Initial(o.output, y).parameters();
  if (u.size() <= 2 * total) {
    throw std::invalid_argument("hw: " + std::to_string(u.size()) + " samples are too few for " +
                                std::to_string(total) + " parameters and delays");
  }
  HammersteinWienerResult result;
  const Fit linear = LinearFit(identity, identity, u, y, o, ts, 100);
  result.linear_loss = linear.loss;

  // Input nonlinearity start: levels scanned over quantiles for sat/deadzone, else the
  // identity-like start of StaticNonlinearity::Initial.
  const bool level_in = o.input.kind == NonlinearityKind::kSaturation ||
                        o.input.kind == NonlinearityKind::kDeadZone;
  Fit best = linear;
  best.model = HammersteinWienerModel(in0, linear.model.b(), linear.model.f(), o.nk, identity, ts);
  if (level_in) {
    best.loss = std::numeric_limits<double>::infinity();
    const bool sat = o.input.kind == NonlinearityKind::kSaturation;
    for (double alpha : {0.0, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4}) {
      const double lo = sat ? Quantile(u, alpha) : Quantile(u, 0.5 - alpha);
      const double hi = sat ? Quantile(u, 1.0 - alpha) : Quantile(u, 0.5 + alpha);
      const StaticNonlinearity cand = StaticNonlinearity::Initial(o.input, u, lo, hi);
      const Fit f = LinearFit(cand, identity, u, y, o, ts, 30);
      if (f.loss < best.loss) best = f;
    }
  } else if (o.input.kind != NonlinearityKind::kNone) {
    // Scale the identity-like start so that f(u) ~ u and keep the linear block.
    best.loss = Loss(best.model, u, y);
  }
  // Output nonlinearity start on the linear block's output.
  StaticNonlinearity out0 = identity;
  if (o.output.kind != NonlinearityKind::kNone) {
    const VectorXd w0 = best.model.LinearOutput(u);
    if (o.output.kind == NonlinearityKind::kSaturation ||
        o.output.kind == NonlinearityKind::kDeadZone) {
      const bool sat = o.output.kind == NonlinearityKind::kSaturation;
      double best_loss = std::numeric_limits<double>::infinity();
      for (double alpha : {0.0, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4}) {
        const double lo = sat ? Quantile(w0, alpha) : Quantile(w0, 0.5 - alpha);
        const double hi = sat ? Quantile(w0, 1.0 - alpha) : Quantile(w0, 0.5 + alpha);
        const StaticNonlinearity cand = StaticNonlinearity::Initial(o.output, w0, lo, hi);
        const double loss = (y - cand.Evaluate(w0)).squaredNorm();
        if (loss < best_loss) {
          best_loss = loss;
          out0 = cand;
        }
      }
    } else {
      out0 = StaticNonlinearity::Initial(o.output, w0);
      out0.FitLinearParameters(w0, y);
    }
  }
  const HammersteinWienerModel start(best.model.input(), best.model.b(), best.model.f(), o.nk,
                                     out0, ts);
  const Fit joint = Refine(start, u, y, o.input.kind != NonlinearityKind::kNone,
                           o.output.kind != NonlinearityKind::kNone, o.max_iterations,
                           o.tolerance);
  result.model = joint.model;
  result.loss = joint.loss;
  result.iterations = joint.iterations;
  result.status = joint.converged ? HammersteinWienerStatus::kConverged
                                  : HammersteinWienerStatus::kMaxIterations;
  if (result.loss > result.linear_loss) {
    result.message = "the nonlinear fit is worse than the linear start (local minimum)";
  }
  return result;
}

}  // namespace rigloop::core
