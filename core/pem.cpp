// Prediction-error minimisation for polynomial models by Levenberg-Marquardt on the exact
// filtered-signal Jacobian (see polynomial_estimation.hpp for the equations), with starts from
// IV4 / Steiglitz-McBride and Hannan-Rissanen.
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "core/block_least_squares.hpp"
#include "core/iv4_start.hpp"
#include "core/levenberg_marquardt.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_filter.hpp"

namespace rigloop::core {
namespace {

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Eigen::VectorXd One() { return Eigen::VectorXd::Ones(1); }

Eigen::VectorXd MonicFrom(const Eigen::VectorXd& tail) {
  Eigen::VectorXd p = Eigen::VectorXd::Ones(tail.size() + 1);
  p.tail(tail.size()) = tail;
  return p;
}

// Data and scratch signals of one PEM problem. Signals are length-N arrays.
struct Problem {
  Eigen::Index n = 0;
  Eigen::Index t_skip = 0;  // samples [0, t_skip) are left out of V
  const double* y = nullptr;
  std::vector<const double*> u;
  // Scratch, sized once.
  std::vector<Eigen::VectorXd> w;  // (B_i/F_i) u_i(t - nk_i)
  Eigen::VectorXd v;               // A y - sum w_i
  Eigen::VectorXd e;               // (D/C) v
  Eigen::VectorXd tmp;
  // Estimated initial state (InitialCondition::kEstimate): tau = X(q)/(C prod F) impulse,
  // X = ic (n_ic coefficients).
  int n_ic = 0;
  Eigen::VectorXd ic, tau, impulse, sig_ic;
  // Jacobian base signals.
  Eigen::VectorXd sig_a, sig_c, sig_d;
  std::vector<Eigen::VectorXd> sig_b, sig_f;

  Problem(const IoData& data, Eigen::Index skip) {
    n = data.samples();
    t_skip = std::min(skip, n);
    y = data.outputs().col(0).data();
    for (Eigen::Index i = 0; i < data.nu(); ++i) u.push_back(data.inputs().col(i).data());
    w.assign(u.size(), Eigen::VectorXd(n));
    sig_b.assign(u.size(), Eigen::VectorXd(n));
    sig_f.assign(u.size(), Eigen::VectorXd(n));
    v.resize(n);
    e.resize(n);
    tmp.resize(n);
  }
};

void RunFilter(const Eigen::VectorXd& num, const Eigen::VectorXd& den, int delay, const double* x,
               double* out, Eigen::Index n) {
  FilterRaw(num.data(), static_cast<int>(num.size()), den.data(), static_cast<int>(den.size()),
            delay, x, out, n);
}

Eigen::VectorXd PredictorDenominator(const PolynomialModel& m) {
  Eigen::VectorXd den = m.c();
  for (int i = 0; i < m.nu(); ++i) den = PolyMultiply(den, m.f(i));
  return den;
}

// Fills w, v and e for model m (and the transient tau of p.ic); returns
// sum_{t >= t_skip} e(t)^2.
double ComputeResiduals(const PolynomialModel& m, Problem& p) {
  const Eigen::Index n = p.n;
  RunFilter(m.a(), One(), 0, p.y, p.v.data(), n);
  for (int i = 0; i < m.nu(); ++i) {
    RunFilter(m.b(i), m.f(i), m.nk(i), p.u[i], p.w[i].data(), n);
    p.v -= p.w[i];
  }
  RunFilter(m.d(), m.c(), 0, p.v.data(), p.e.data(), n);
  if (p.n_ic > 0) {
    RunFilter(p.ic, PredictorDenominator(m), 0, p.impulse.data(), p.tau.data(), n);
    p.e -= p.tau;
  }
  return p.e.tail(n - p.t_skip).squaredNorm();
}

// J^T J (lower triangle filled, then symmetrised) and J^T e at m, from the signals that
// ComputeResiduals left in p. Columns follow PolynomialModel::Parameters().
void NormalEquations(const PolynomialModel& m, Problem& p, Eigen::MatrixXd& jtj,
                     Eigen::VectorXd& jte) {
  const Eigen::Index n = p.n;
  std::vector<LaggedColumn> cols;
  if (m.na() > 0) {
    RunFilter(m.d(), m.c(), 0, p.y, p.sig_a.data(), n);
    for (int k = 1; k <= m.na(); ++k) cols.push_back({p.sig_a.data(), k, 1.0});
  }
  // The B_i and F_i signals share their filter D/(C F_i), the C and D signals 1/C: each pair
  // runs through it in one pass (FilterRaw2), and the sign of -D/(C F_i) u_i and -(1/C) eps
  // is carried by the column's scale (exact: every product and sum only changes sign).
  for (int i = 0; i < m.nu(); ++i) {
    if (m.nb(i) == 0 && m.nf(i) == 0) continue;
    const Eigen::VectorXd cf = PolyMultiply(m.c(), m.f(i));
    const Eigen::VectorXd& d = m.d();
    const int dl = static_cast<int>(d.size());
    const int cl = static_cast<int>(cf.size());
    if (m.nb(i) > 0 && m.nf(i) > 0) {
      FilterRaw2(d.data(), dl, cf.data(), cl, 0, p.u[i], p.sig_b[i].data(), p.w[i].data(),
                 p.sig_f[i].data(), n);
    } else if (m.nb(i) > 0) {
      FilterRaw(d.data(), dl, cf.data(), cl, 0, p.u[i], p.sig_b[i].data(), n);
    } else {
      FilterRaw(d.data(), dl, cf.data(), cl, 0, p.w[i].data(), p.sig_f[i].data(), n);
    }
  }
  for (int i = 0; i < m.nu(); ++i) {
    for (int k = 0; k < m.nb(i); ++k) cols.push_back({p.sig_b[i].data(), m.nk(i) + k, -1.0});
  }
  const double one = 1.0;
  const Eigen::VectorXd& c = m.c();
  const int cl = static_cast<int>(c.size());
  if (m.nc() > 0 && m.nd() > 0) {
    FilterRaw2(&one, 1, c.data(), cl, 0, p.e.data(), p.sig_c.data(), p.v.data(), p.sig_d.data(), n);
  } else if (m.nc() > 0) {
    FilterRaw(&one, 1, c.data(), cl, 0, p.e.data(), p.sig_c.data(), n);
  } else if (m.nd() > 0) {
    FilterRaw(&one, 1, c.data(), cl, 0, p.v.data(), p.sig_d.data(), n);
  }
  for (int k = 1; k <= m.nc(); ++k) cols.push_back({p.sig_c.data(), k, -1.0});
  for (int k = 1; k <= m.nd(); ++k) cols.push_back({p.sig_d.data(), k, 1.0});
  for (int i = 0; i < m.nu(); ++i) {
    if (m.nf(i) == 0) continue;
    if (p.n_ic > 0) {
      // The transient X/(C prod F) moves with F_i too: d tau / d f_ik = -(1/F_i) tau(t-k).
      RunFilter(One(), m.f(i), 0, p.tau.data(), p.tmp.data(), n);
      p.sig_f[i] += p.tmp;
    }
    for (int k = 1; k <= m.nf(i); ++k) cols.push_back({p.sig_f[i].data(), k, 1.0});
  }
  if (p.n_ic > 0) {
    // d eps / d x_j = -q^-j / (C prod F) impulse. (The C columns already use the corrected eps.)
    RunFilter(-One(), PredictorDenominator(m), 0, p.impulse.data(), p.sig_ic.data(), n);
    for (int j = 0; j < p.n_ic; ++j) cols.push_back({p.sig_ic.data(), j, 1.0});
  }
  LaggedGram(cols, p.e.data(), p.t_skip, n, jtj, jte);
}

// C, D and every F_i with roots reflected to modulus <= 1 - margin.
PolynomialModel Stabilized(const PolynomialModel& m, double margin, bool* changed) {
  *changed = false;
  auto fix = [&](const Eigen::VectorXd& poly) {
    if (poly.size() <= 1 || MaxRootModulus(poly) <= 1.0 - margin) return poly;
    *changed = true;
    Eigen::VectorXd r = ReflectIntoUnitCircle(poly, margin);
    r(0) = 1.0;
    return r;
  };
  std::vector<Eigen::VectorXd> f;
  std::vector<Eigen::VectorXd> b;
  std::vector<int> nk;
  for (int i = 0; i < m.nu(); ++i) {
    f.push_back(fix(m.f(i)));
    b.push_back(m.b(i));
    nk.push_back(m.nk(i));
  }
  Eigen::VectorXd c = fix(m.c());
  Eigen::VectorXd d = fix(m.d());
  if (!*changed) return m;
  return PolynomialModel(m.a(), b, c, d, f, nk, m.ts());
}

// Hannan-Rissanen: D v = C e. A long AR model gives e-hat, then v is regressed on its own past
// and the past of e-hat. Returns {D, C}, both stabilised.
std::pair<Eigen::VectorXd, Eigen::VectorXd> FitArma(const Eigen::VectorXd& v, int nd, int nc,
                                                    Eigen::Index t_begin) {
  const Eigen::Index n = v.size();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(1);
  Eigen::VectorXd c = Eigen::VectorXd::Ones(1);
  if (nc == 0 && nd == 0) return {d, c};
  Eigen::VectorXd ehat;
  int m = 0;
  if (nc > 0) {
    m = static_cast<int>(std::min<Eigen::Index>(std::max(3 * (nc + nd), 10), (n - t_begin) / 10));
    m = std::max(m, nc + nd);
    std::vector<LaggedColumn> cols;
    for (int k = 1; k <= m; ++k) cols.push_back({v.data(), k, -1.0});
    const Eigen::VectorXd ar = StartLeastSquares(cols, v.data(), t_begin + m, n);
    ehat = Filter(MonicFrom(ar), One(), v);
    ehat.head(std::min<Eigen::Index>(t_begin + m, n)).setZero();
  }
  std::vector<LaggedColumn> cols;
  for (int k = 1; k <= nd; ++k) cols.push_back({v.data(), k, -1.0});
  for (int k = 1; k <= nc; ++k) cols.push_back({ehat.data(), k, 1.0});
  const Eigen::Index start = t_begin + m + std::max(nc, nd);
  const Eigen::VectorXd theta = StartLeastSquares(cols, v.data(), std::min(start, n), n);
  d = MonicFrom(theta.head(nd));
  c = MonicFrom(theta.tail(nc));
  d = ReflectIntoUnitCircle(d, 1e-3);
  c = ReflectIntoUnitCircle(c, 1e-3);
  d(0) = 1.0;
  c(0) = 1.0;
  return {d, c};
}

IoData SingleInput(const IoData& data, int i) {
  return IoData(data.inputs().col(i), data.outputs().col(0), data.ts(), {data.input_names()[i]},
                {data.output_names()[0]});
}

// Adds the noise model to a deterministic start (A, B_i, F_i): C, D from the ARMA fit of
// v = A y - sum (B_i/F_i) u_i.
PolynomialModel WithNoiseModel(const IoData& data, const PolynomialOrders& orders,
                               const Eigen::VectorXd& a, const std::vector<Eigen::VectorXd>& b,
                               const std::vector<Eigen::VectorXd>& f) {
  PolynomialModel det(a, b, One(), One(), f, orders.nk, data.ts());
  Eigen::VectorXd c = One();
  Eigen::VectorXd d = One();
  if (orders.nc > 0 || orders.nd > 0) {
    const Eigen::VectorXd v = det.Residuals(data.outputs().col(0), data.inputs());
    std::tie(d, c) = FitArma(v, orders.nd, orders.nc, orders.MaxLag());
  }
  return PolynomialModel(a, b, c, d, f, orders.nk, data.ts());
}

// Start 1: IV4 for the deterministic part, Hannan-Rissanen for the noise part.
// Start 2: Steiglitz-McBride for F (structures without A), plain ARX for A.
PolynomialModel InitialModel(const IoData& data, const PolynomialOrders& orders, int which) {
  const int nu = orders.nu();
  Eigen::VectorXd a = Eigen::VectorXd::Ones(orders.na + 1);
  std::vector<Eigen::VectorXd> b(nu);
  std::vector<Eigen::VectorXd> f(nu);
  const bool any_f = std::any_of(orders.nf.begin(), orders.nf.end(), [](int v) { return v > 0; });
  if (orders.na > 0 || !any_f) {
    // A (or FIR) structure for the input path; F starts at 1.
    PolynomialOrders arx = orders;
    arx.nc = arx.nd = 0;
    std::fill(arx.nf.begin(), arx.nf.end(), 0);
    const PolynomialModel est =
        (which == 0 && orders.na > 0) ? Iv4Start(data, arx) : EstimateArx(data, arx).model;
    a = est.a();
    for (int i = 0; i < nu; ++i) {
      b[i] = est.b(i);
      f[i] = Eigen::VectorXd::Zero(orders.nf[i] + 1);
      f[i](0) = 1.0;
    }
  } else {
    // No A: each input path B_i/F_i from a single-input fit (other inputs act as noise).
    for (int i = 0; i < nu; ++i) {
      const IoData di = nu == 1 ? data : SingleInput(data, i);
      const PolynomialOrders arx = PolynomialOrders::Arx(orders.nf[i], orders.nb[i], orders.nk[i]);
      if (orders.nb[i] == 0) {
        b[i].resize(0);
        f[i] = One();
        continue;
      }
      const PolynomialModel est = Iv4Start(di, arx);
      Eigen::VectorXd fi = ReflectIntoUnitCircle(est.a(), 1e-3);
      Eigen::VectorXd bi = est.b();
      if (which == 1 && orders.nf[i] > 0) {
        // Steiglitz-McBride: refit B/F on data prefiltered by 1/F, a few rounds.
        const Eigen::VectorXd ui = di.inputs().col(0);
        const Eigen::VectorXd yi = di.outputs().col(0);
        for (int round = 0; round < 8; ++round) {
          const IoData filtered = IoData::Siso(Filter(One(), fi, ui), Filter(One(), fi, yi));
          const PolynomialEstimate sm = EstimateArx(filtered, arx);
          fi = ReflectIntoUnitCircle(sm.model.a(), 1e-3);
          bi = sm.model.b();
        }
      }
      fi(0) = 1.0;
      f[i] = fi;
      b[i] = bi;
    }
  }
  return WithNoiseModel(data, orders, a, b, f);
}

struct LmOutcome {
  PolynomialModel model;
  LevenbergMarquardtSummary lm;
  // J^T J at the solution, over the model parameters and then the n_ic initial-state ones.
  Eigen::MatrixXd jtj;
  int n_ic = 0;
};

// V(theta) as the minimiser sees it: F = sum eps^2 over t >= t_skip (s = 1), theta the model
// parameters followed by the n_ic initial-state coefficients. Plus reflects the roots of C, D
// and F_i into the unit disc.
class PemProblem final : public LevenbergMarquardtProblem {
 public:
  PemProblem(const IoData& data, const PolynomialModel& start, const PemOptions& options,
             Eigen::Index skip)
      : p_(data, skip), model_(start), trial_(start), margin_(options.stability_margin) {
    if (options.initial_condition == InitialCondition::kEstimate) {
      p_.n_ic = std::max(1, start.PredictorTransientOrder());
      p_.ic = Eigen::VectorXd::Zero(p_.n_ic);
      p_.tau = Eigen::VectorXd::Zero(p_.n);
      p_.sig_ic.resize(p_.n);
      p_.impulse = Eigen::VectorXd::Zero(p_.n);
      p_.impulse(0) = 1.0;
    }
    if (start.na() > 0) p_.sig_a.resize(p_.n);
    if (start.nc() > 0) p_.sig_c.resize(p_.n);
    if (start.nd() > 0) p_.sig_d.resize(p_.n);
  }

  Eigen::VectorXd Start() const {
    Eigen::VectorXd theta(model_.NumParameters() + p_.n_ic);
    theta << model_.Parameters(), p_.ic;
    return theta;
  }
  int n_ic() const { return p_.n_ic; }
  const PolynomialModel& model() const { return model_; }  // at the current point
  const Eigen::MatrixXd& jtj() const { return jtj_; }      // of the last Linearize

  bool Evaluate(const Eigen::VectorXd& theta, double* cost) override {
    trial_ = model_.WithParameters(theta.head(model_.NumParameters()));
    p_.ic = theta.tail(p_.n_ic);
    *cost = ComputeResiduals(trial_, p_);
    return true;
  }
  void Accept(const Eigen::VectorXd&) override { model_ = trial_; }
  // The signals of the Evaluate at this point are still in p_.
  void Linearize(const Eigen::VectorXd&, GaussNewtonModel* gn) override {
    NormalEquations(model_, p_, gn->jtj, gn->jtr);
    gn->scale = 1.0;
    jtj_ = gn->jtj;
  }
  Eigen::VectorXd Plus(const Eigen::VectorXd& theta, const Eigen::VectorXd& delta) override {
    const Eigen::Index n_model = model_.NumParameters();
    const Eigen::VectorXd candidate = theta + delta;
    bool changed = false;
    const PolynomialModel stable =
        Stabilized(model_.WithParameters(candidate.head(n_model)), margin_, &changed);
    Eigen::VectorXd out(candidate.size());
    out << stable.Parameters(), candidate.tail(p_.n_ic);
    return out;
  }

 private:
  Problem p_;
  PolynomialModel model_;  // at the current point
  PolynomialModel trial_;  // at the last evaluated point
  Eigen::MatrixXd jtj_;
  double margin_;
};

// Levenberg-Marquardt with the gain-ratio damping from mu = 1e-4 and three stop tests: the
// Gauss-Newton decrement (PemOptions::function_tolerance), the step (step_tolerance) and the
// damping limit 1e16 (no progress); every damped solve counts as an iteration.
LevenbergMarquardtOptions LmOptions(const PemOptions& options, bool check_rank) {
  LevenbergMarquardtOptions lm;
  lm.max_iterations = options.max_iterations;
  lm.iteration_unit = IterationUnit::kTrialStep;
  lm.damping_rule = DampingRule::kGainRatio;
  lm.initial_damping = 1e-4;
  lm.max_damping = 1e16;
  lm.gradient_tolerance = options.function_tolerance;
  lm.function_tolerance = 0.0;
  lm.step_tolerance = options.step_tolerance;
  lm.step_max_decrease = 1e-8;
  lm.check_rank_at_solution = check_rank;
  // Gauss-Newton converges linearly (rate 0.35 per step on the BJ(2,2,2,2,1) benchmark of
  // docs/performance.md) when the residuals at the optimum are coloured, as for any structure
  // below the true one; the secant second-order term halves the steps there.
  lm.secant_second_order = true;
  return lm;
}

// check_rank: the covariance will be taken from this run (its J'J at the solution, rank tested).
LmOutcome LevenbergMarquardt(const IoData& data, const PolynomialModel& start,
                             const PemOptions& options, Eigen::Index skip, bool check_rank = true) {
  bool changed = false;
  PemProblem problem(data, Stabilized(start, options.stability_margin, &changed), options, skip);
  Eigen::VectorXd theta = problem.Start();
  const LevenbergMarquardtSummary summary =
      MinimizeLevenbergMarquardt(LmOptions(options, check_rank), problem, &theta);
  if (summary.termination_type == LevenbergMarquardtTermination::kInvalidStart) {
    throw std::invalid_argument("PEM start gives a non-finite loss (data scaling?)");
  }
  return LmOutcome{problem.model(), summary, problem.jtj(), problem.n_ic()};
}

void FinishEstimate(PolynomialEstimate& est, const LmOutcome& lm, Eigen::Index used_samples) {
  const Eigen::Index d = est.model.NumParameters();
  const Eigen::Index all = d + lm.n_ic;
  const double lambda =
      lm.lm.final_cost / static_cast<double>(std::max<Eigen::Index>(used_samples - all, 1));
  est.model.set_noise_variance(lambda);
  est.summary.method = "PEM (Levenberg-Marquardt)";
  est.summary.status = ToEstimationStatus(lm.lm.termination_type);
  est.summary.message = lm.lm.message;
  est.summary.iterations = lm.lm.iterations;
  est.summary.initial_loss = lm.lm.initial_cost / static_cast<double>(used_samples);
  est.summary.loss = lm.lm.final_cost / static_cast<double>(used_samples);
  // The model block of the joint covariance (the initial state is a nuisance parameter).
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(lm.jtj);
  est.model.set_parameter_covariance(lambda * cod.pseudoInverse().topLeftCorner(d, d));
}

void RequirePemInput(const IoData& data, const PolynomialOrders& orders,
                     const PemOptions& options) {
  options.Validate();
  if (data.ny() != 1) {
    throw std::invalid_argument("polynomial models need one output channel, data has " +
                                std::to_string(data.ny()));
  }
  orders.Validate(static_cast<int>(data.nu()), data.samples());
  data.RequireExcitation();
}

Eigen::Index SkipFor(const PemOptions& options, int max_lag) {
  return options.initial_condition == InitialCondition::kSkip ? max_lag : 0;
}

int MaxLagOf(const PolynomialModel& m) {
  int lag = std::max({m.na(), m.nc(), m.nd()});
  for (int i = 0; i < m.nu(); ++i) lag = std::max({lag, m.nk(i) + m.nb(i) - 1, m.nf(i)});
  return lag;
}

}  // namespace

std::string ToString(InitialCondition ic) {
  switch (ic) {
    case InitialCondition::kZero:
      return "zero";
    case InitialCondition::kSkip:
      return "skip";
    case InitialCondition::kEstimate:
      return "estimate";
  }
  return "zero";
}

InitialCondition InitialConditionFromString(std::string_view text) {
  if (text == "zero") return InitialCondition::kZero;
  if (text == "skip") return InitialCondition::kSkip;
  if (text == "estimate") return InitialCondition::kEstimate;
  throw std::invalid_argument("unknown initial condition '" + std::string(text) +
                              "' (expected zero, skip or estimate)");
}

bool PemOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(function_tolerance >= 0.0)) return fail("function_tolerance must be >= 0");
  if (!(step_tolerance >= 0.0)) return fail("step_tolerance must be >= 0");
  if (max_start_samples < 100) return fail("max_start_samples must be >= 100");
  if (!(stability_margin > 0.0 && stability_margin < 0.5)) {
    return fail("stability_margin must lie in (0, 0.5)");
  }
  return true;
}

void PemOptions::Validate() const {
  std::string error;
  if (!IsValid(&error)) throw std::invalid_argument("PEM options: " + error);
}

double PredictionErrorLoss(const PolynomialModel& model, const IoData& data,
                           InitialCondition initial_condition) {
  if (initial_condition == InitialCondition::kEstimate) {
    const Eigen::VectorXd y = data.outputs().col(0);
    const Eigen::VectorXd e = y - model.Predict(y, data.inputs(), 1, InitialState::kEstimate);
    return e.squaredNorm() / static_cast<double>(e.size());
  }
  const Eigen::VectorXd e = model.Residuals(data.outputs().col(0), data.inputs());
  const Eigen::Index skip = initial_condition == InitialCondition::kSkip
                                ? std::min<Eigen::Index>(MaxLagOf(model), e.size() - 1)
                                : 0;
  return e.tail(e.size() - skip).squaredNorm() / static_cast<double>(e.size() - skip);
}

PolynomialEstimate RefinePem(const IoData& data, const PolynomialModel& start,
                             const PemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  options.Validate();
  if (data.ny() != 1 || data.nu() != start.nu()) {
    throw std::invalid_argument("data does not match the model's inputs/outputs");
  }
  const Eigen::Index skip = SkipFor(options, MaxLagOf(start));
  const LmOutcome lm = LevenbergMarquardt(data, start, options, skip);
  PolynomialEstimate est{lm.model, {}};
  FinishEstimate(est, lm, data.samples() - skip);
  est.summary.wall_s = Seconds(t_start);
  return est;
}

PolynomialEstimate EstimatePem(const IoData& data, const PolynomialOrders& orders,
                               const PemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  RequirePemInput(data, orders, options);
  const bool is_arx = orders.nc == 0 && orders.nd == 0 &&
                      std::all_of(orders.nf.begin(), orders.nf.end(), [](int v) { return v == 0; });
  if (is_arx) return EstimateArx(data, orders);

  const Eigen::Index n = data.samples();
  const bool coarse = n > 2 * options.max_start_samples;
  std::optional<IoData> head;  // the first max_start_samples samples when coarse; no copy else
  if (coarse) head.emplace(data.Range(0, options.max_start_samples));
  const IoData& start_data = coarse ? *head : data;
  const Eigen::Index skip = SkipFor(options, orders.MaxLag());

  auto run_start = [&](int which) {
    PolynomialModel start = InitialModel(start_data, orders, which);
    if (coarse) start = LevenbergMarquardt(start_data, start, options, skip, false).model;
    return LevenbergMarquardt(data, start, options, skip);
  };
  LmOutcome best = run_start(0);
  int starts = 1;
  const bool poor = !best.lm.converged;
  if (options.second_start && (poor || options.always_second_start)) {
    LmOutcome second = run_start(1);
    ++starts;
    if (second.lm.final_cost < best.lm.final_cost) best = std::move(second);
  }
  PolynomialEstimate est{best.model, {}};
  FinishEstimate(est, best, n - skip);
  est.summary.starts = starts;
  est.summary.wall_s = Seconds(t_start);
  return est;
}

}  // namespace rigloop::core
