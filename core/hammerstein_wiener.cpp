#include "core/hammerstein_wiener.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

#include "core/levenberg_marquardt.hpp"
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
  LevenbergMarquardtSummary lm;
  double loss = 0.0;
};

double Loss(const HammersteinWienerModel& m, const VectorXd& u, const VectorXd& y) {
  return (y - m.Simulate(u)).squaredNorm() / static_cast<double>(y.size());
}

// V over the free blocks x = [input theta (free_in), b, f, output theta (free_out)], s = 1/N.
// A candidate whose F is unstable lies outside the domain.
class HwProblem final : public LevenbergMarquardtProblem {
 public:
  HwProblem(const HammersteinWienerModel& start, const VectorXd& u, const VectorXd& y,
            bool free_in, bool free_out)
      : u_(u), y_(y), cur_(start), trial_(start),
        p_in_(free_in ? start.input().parameters() : 0),
        p_out_(free_out ? start.output().parameters() : 0) {}

  const HammersteinWienerModel& current() const { return cur_; }

  VectorXd Start() const {
    const Index nb = cur_.b().size(), nf = cur_.f().size();
    VectorXd x(p_in_ + nb + nf + p_out_);
    x << cur_.input().theta().head(p_in_), cur_.b(), cur_.f(), cur_.output().theta().head(p_out_);
    return x;
  }

  bool Evaluate(const VectorXd& x, double* cost) override {
    const Index nb = cur_.b().size(), nf = cur_.f().size();
    const VectorXd f = x.segment(p_in_ + nb, nf);
    if (!Stable(f)) return false;
    StaticNonlinearity in = cur_.input(), out = cur_.output();
    if (p_in_ > 0) in.set_theta(x.head(p_in_));
    if (p_out_ > 0) out.set_theta(x.tail(p_out_));
    trial_ = HammersteinWienerModel(in, x.segment(p_in_, nb), f, cur_.nk(), out, cur_.ts());
    // Loss(trial_, u_, y_), keeping the signals for the Jacobian.
    trial_v_ = trial_.input().Evaluate(u_);
    trial_w_ = FilterBF(trial_.b(), trial_.f(), trial_.nk(), trial_v_);
    trial_e_ = y_ - trial_.output().Evaluate(trial_w_);
    *cost = trial_e_.squaredNorm() / static_cast<double>(y_.size());
    return true;
  }
  void Accept(const VectorXd&) override {
    cur_ = trial_;
    v_.swap(trial_v_);
    w_.swap(trial_w_);
    e_.swap(trial_e_);
  }
  void Linearize(const VectorXd&, GaussNewtonModel* model) override;

 private:
  const VectorXd& u_;
  const VectorXd& y_;
  HammersteinWienerModel cur_, trial_;
  Index p_in_, p_out_;
  VectorXd v_, w_, e_;  // f(u), B/F v and y - g(w) at cur_
  VectorXd trial_v_, trial_w_, trial_e_;
};

void HwProblem::Linearize(const VectorXd&, GaussNewtonModel* model) {
  const HammersteinWienerModel& m = cur_;
  const Index n = u_.size();
  const Index nb = m.b().size(), nf = m.f().size();
  const Index p = p_in_ + nb + nf + p_out_;
  const VectorXd& v = v_;
  const VectorXd& w = w_;
  const VectorXd& e = e_;
  const VectorXd gp = m.output().Slope(w);
  MatrixXd jac(n, p);
  const VectorXd one = VectorXd::Ones(1);
  const VectorXd vf = FilterBF(one, m.f(), 0, v);
  const VectorXd wf = FilterBF(one, m.f(), 0, w);
  if (p_in_ > 0) {
    const MatrixXd dv = m.input().ParameterJacobian(u_);
    for (Index i = 0; i < p_in_; ++i) {
      jac.col(i) = -gp.cwiseProduct(FilterBF(m.b(), m.f(), m.nk(), dv.col(i)));
    }
  }
  for (Index k = 0; k < nb; ++k) jac.col(p_in_ + k) = -gp.cwiseProduct(Shift(vf, m.nk() + k));
  for (Index k = 0; k < nf; ++k) jac.col(p_in_ + nb + k) = gp.cwiseProduct(Shift(wf, k + 1));
  if (p_out_ > 0) jac.rightCols(p_out_) = -m.output().ParameterJacobian(w);
  model->jtj = MatrixXd::Zero(p, p);
  model->jtj.selfadjointView<Eigen::Lower>().rankUpdate(jac.transpose());
  model->jtj.triangularView<Eigen::StrictlyUpper>() = model->jtj.transpose();
  model->jtr = jac.transpose() * e;
  model->scale = 1.0 / static_cast<double>(n);
}

// Levenberg-Marquardt as levmar runs it (from mu = 1e-3, x10 on a rejected step and at most 12
// in a row, /10 down to 1e-10 on an accepted one; an iteration is one Gauss-Newton model),
// converged when two accepted steps in a row lower V by less than `tolerance` (relative).
Fit Refine(const HammersteinWienerModel& start, const VectorXd& u, const VectorXd& y,
           bool free_in, bool free_out, int max_iterations, double tolerance,
           const StopFlag* stop) {
  LevenbergMarquardtOptions lm;
  lm.max_iterations = max_iterations;
  lm.iteration_unit = IterationUnit::kLinearization;
  lm.damping_rule = DampingRule::kFixedFactor;
  lm.initial_damping = 1e-3;
  lm.damping_factor = 10.0;
  lm.min_damping = 1e-10;
  lm.max_damping = std::numeric_limits<double>::infinity();
  lm.max_consecutive_rejections = 12;
  lm.min_relative_diagonal = 1e-12;
  lm.gradient_tolerance = 0.0;
  lm.function_tolerance = tolerance;
  lm.function_tolerance_repeats = 2;
  lm.step_tolerance = 0.0;
  lm.stop = stop;
  HwProblem problem(start, u, y, free_in, free_out);
  VectorXd x = problem.Start();
  const LevenbergMarquardtSummary summary = MinimizeLevenbergMarquardt(lm, problem, &x);
  if (summary.termination_type == LevenbergMarquardtTermination::kInvalidStart) {
    return Fit{start, summary, Loss(start, u, y)};  // not reached: every start has a stable F
  }
  return Fit{problem.current(), summary, summary.final_cost};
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
  return Refine(start, u, y, false, false, iterations, o.tolerance, o.stop);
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
  const auto t_start = std::chrono::steady_clock::now();
  const StaticNonlinearity identity;
  StaticNonlinearity in0 = StaticNonlinearity::Initial(o.input, u);
  const Index total = in0.parameters() + o.nb + o.nf + o.nk +
                      StaticNonlinearity::Initial(o.output, y).parameters();
  if (u.size() <= 2 * total) {
    throw std::invalid_argument("hw: " + std::to_string(u.size()) + " samples are too few for " +
                                std::to_string(total) + " parameters and delays");
  }
  HammersteinWienerResult result;
  result.summary.method = "Hammerstein-Wiener (Levenberg-Marquardt)";
  const Fit linear = LinearFit(identity, identity, u, y, o, ts, 100);
  result.summary.initial_loss = linear.loss;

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
                           o.tolerance, o.stop);
  result.model = joint.model;
  result.summary.loss = joint.loss;
  result.summary.iterations = joint.lm.iterations;
  result.summary.status = ToEstimationStatus(joint.lm.termination_type);
  result.summary.message = joint.lm.message;
  if (result.summary.loss > result.summary.initial_loss) {
    result.summary.message += "; the nonlinear fit is worse than the linear start (local minimum)";
  }
  result.summary.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return result;
}

}  // namespace rigloop::core
