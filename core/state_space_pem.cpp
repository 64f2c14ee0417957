#include "core/state_space_pem.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include "core/levenberg_marquardt.hpp"
#include "core/state_space_kernels.hpp"

namespace rigloop::core {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using kernels::AddProduct;

// Samples per block of the sensitivity pass: the forcing of 60 directions of order 8 for a
// block (n d x kBlock doubles, 240 KB) stays in the second-level cache.
constexpr Index kBlock = 64;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Which blocks are free, and where they sit in the parameter vector.
struct Layout {
  Index n = 0, m = 0, l = 0;
  bool d = false, k = false, x0 = false;
  Index Size() const {
    return n * n + n * m + l * n + (d ? l * m : 0) + (k ? n * l : 0) + (x0 ? n : 0);
  }
};

struct Blocks {
  MatrixXd a, b, c, d, k;
  VectorXd x0;
};

VectorXd Pack(const Layout& lay, const Blocks& m) {
  VectorXd v(lay.Size());
  Index o = 0;
  const auto put = [&](const MatrixXd& x) {
    v.segment(o, x.size()) = Eigen::Map<const VectorXd>(x.data(), x.size());
    o += x.size();
  };
  put(m.a);
  put(m.b);
  put(m.c);
  if (lay.d) put(m.d);
  if (lay.k) put(m.k);
  if (lay.x0) put(m.x0);
  return v;
}

// Unpacks v; blocks that are not free are zero (a direction) or copied from `fixed`.
Blocks Unpack(const Layout& lay, const VectorXd& v, const Blocks* fixed) {
  Blocks m;
  Index o = 0;
  const auto get = [&](Index r, Index c) {
    MatrixXd x = Eigen::Map<const MatrixXd>(v.data() + o, r, c);
    o += r * c;
    return x;
  };
  m.a = get(lay.n, lay.n);
  m.b = get(lay.n, lay.m);
  m.c = get(lay.l, lay.n);
  m.d = lay.d ? get(lay.l, lay.m) : (fixed ? fixed->d : MatrixXd::Zero(lay.l, lay.m));
  m.k = lay.k ? get(lay.n, lay.l) : (fixed ? fixed->k : MatrixXd::Zero(lay.n, lay.l));
  m.x0 = lay.x0 ? VectorXd(get(lay.n, 1)) : (fixed ? fixed->x0 : VectorXd::Zero(lay.n));
  return m;
}

// Orthonormal basis of the complement of the similarity directions dA = E A - A E,
// dB = E B, dC = -C E, dK = E K, dx0 = E x0 at the point m.
MatrixXd LocalBasis(const Layout& lay, const Blocks& m) {
  const Index n = lay.n;
  const Index p = lay.Size();
  MatrixXd q(p, n * n);
  for (Index j = 0; j < n; ++j) {
    for (Index i = 0; i < n; ++i) {
      Blocks dm;
      MatrixXd e = MatrixXd::Zero(n, n);
      e(i, j) = 1.0;
      dm.a = e * m.a - m.a * e;
      dm.b = e * m.b;
      dm.c = -m.c * e;
      dm.d = MatrixXd::Zero(lay.l, lay.m);
      dm.k = e * m.k;
      dm.x0 = e * m.x0;
      q.col(j * n + i) = Pack(lay, dm);
    }
  }
  Eigen::JacobiSVD<MatrixXd> svd(q, Eigen::ComputeFullU);
  const VectorXd& sv = svd.singularValues();
  Index rank = 0;
  const double tol = 1e-10 * std::max(sv(0), 1.0);
  while (rank < sv.size() && sv(rank) > tol) ++rank;
  return svd.matrixU().rightCols(p - rank);
}

// Runs the predictor; returns false when it is unstable or the result is not finite.
bool Residuals(const Blocks& m, const MatrixXd& ut, const MatrixXd& yt, MatrixXd* et,
               MatrixXd* xh) {
  const MatrixXd a_bar = m.a - m.k * m.c;
  if (SpectralRadius(a_bar) >= 1.0) return false;
  const Index n = m.a.rows(), nu = ut.rows(), l = yt.rows();
  const Index n_samples = ut.cols();
  // xh(t+1) = [Abar Bbar K] z(t), e(t) = y(t) - [C D] z(t), z(t) = [xh(t); u(t); y(t)].
  MatrixXd g(n, n + nu + l), h(l, n + nu);
  g << a_bar, m.b - m.k * m.d, m.k;
  h << m.c, m.d;
  et->resize(l, n_samples);
  if (xh != nullptr) xh->resize(n, n_samples);
  VectorXd z(n + nu + l), x_next(n), yh(l);
  z.head(n) = m.x0;
  for (Index t = 0; t < n_samples; ++t) {
    if (xh != nullptr) std::copy_n(z.data(), n, xh->data() + t * n);
    const double* y = yt.data() + t * l;
    std::copy_n(ut.data() + t * nu, nu, z.data() + n);
    std::copy_n(y, l, z.data() + n + nu);
    kernels::Product(h.data(), l, n + nu, z.data(), yh.data());
    double* e = et->data() + t * l;
    for (Index r = 0; r < l; ++r) e[r] = y[r] - yh(r);
    kernels::Product(g.data(), n, n + nu + l, z.data(), x_next.data());
    std::copy_n(x_next.data(), n, z.data());
  }
  return et->allFinite();
}

// log det of the residual covariance (the criterion) and that covariance.
double Criterion(const MatrixXd& et, MatrixXd* lambda) {
  *lambda = (et * et.transpose()) / static_cast<double>(et.cols());
  const Eigen::LLT<MatrixXd> llt(*lambda);
  if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
  return 2.0 * MatrixXd(llt.matrixL()).diagonal().array().log().sum();
}

// The criterion F = log det((1/N) sum e e') over the free blocks packed by Pack. Steps are
// taken in the local coordinates of LocalBasis (x [+] delta = x + basis delta); the
// Gauss-Newton model is that of the whitened sum of squares sum e' Lambda^-1 e at the current
// Lambda, s = 1/N: d log det Lambda = (2/N) sum e' Lambda^-1 de.
class StateSpaceProblem final : public LevenbergMarquardtProblem {
 public:
  StateSpaceProblem(const Layout& lay, const MatrixXd& ut, const MatrixXd& yt, Blocks fixed)
      : lay_(lay), ut_(ut), yt_(yt), fixed_(std::move(fixed)) {}

  // The model at the current point and its residual covariance.
  const Blocks& current() const { return cur_; }
  const MatrixXd& lambda() const { return lambda_; }
  Index free_parameters() const { return basis_.cols(); }

  bool Evaluate(const VectorXd& x, double* cost) override {
    if (have_trial_ && x == trial_x_) {  // the start, already run by the caller
      *cost = trial_v_;
      return true;
    }
    have_trial_ = false;
    trial_ = Unpack(lay_, x, &fixed_);
    if (!Residuals(trial_, ut_, yt_, &et_trial_, &xh_trial_)) return false;
    trial_v_ = Criterion(et_trial_, &lambda_trial_);
    trial_x_ = x;
    have_trial_ = true;
    *cost = trial_v_;
    return true;
  }
  void Accept(const VectorXd&) override {
    cur_ = trial_;
    et_.swap(et_trial_);
    xh_.swap(xh_trial_);
    lambda_ = lambda_trial_;
    have_trial_ = false;
  }
  void Linearize(const VectorXd&, GaussNewtonModel* model) override;
  VectorXd Plus(const VectorXd& x, const VectorXd& delta) override { return x + basis_ * delta; }

 private:
  const Layout lay_;
  const MatrixXd& ut_;
  const MatrixXd& yt_;
  const Blocks fixed_;  // the blocks that are not free
  Blocks cur_, trial_;
  MatrixXd et_, xh_, lambda_;
  MatrixXd et_trial_, xh_trial_, lambda_trial_;
  VectorXd trial_x_;
  double trial_v_ = 0.0;
  bool have_trial_ = false;
  MatrixXd basis_;  // local coordinates at cur_
};

void StateSpaceProblem::Linearize(const VectorXd&, GaussNewtonModel* model) {
  const Index n = lay_.n, m = lay_.m, l = lay_.l;
  const Index nz = n + m + l;
  const Index n_samples = ut_.cols();
  const Blocks& cur = cur_;
  basis_ = LocalBasis(lay_, cur);
  const MatrixXd& basis = basis_;
  const Index d = basis.cols();
  // Whitening with the current covariance: W = Lambda^-1 = Lc^-T Lc^-1, folded into the output
  // equation once: the whitened error derivative is -(Lc^-1 C Sx + Lc^-1 H_i z).
  const Eigen::LLT<MatrixXd> lam_llt(lambda_);
  const MatrixXd lc_inv = lam_llt.matrixL().solve(MatrixXd::Identity(l, l));
  const MatrixXd c_white = lc_inv * cur.c;
  // Per direction i: G_i = [dAbar dBbar dK] acting on z = [xh; u; y], Lc^-1 H_i = Lc^-1 [dC dD]
  // on [xh; u], stacked so that one product over a block of samples gives every direction's
  // forcing (a matrix product instead of one matrix-vector product per sample).
  MatrixXd gbig(n * d, nz), hbig(l * d, n + m);
  MatrixXd dx0(n, d);
  for (Index i = 0; i < d; ++i) {
    const Blocks dm = Unpack(lay_, basis.col(i), nullptr);
    gbig.middleRows(i * n, n) << dm.a - dm.k * cur.c - cur.k * dm.c,
        dm.b - dm.k * cur.d - cur.k * dm.d, dm.k;
    MatrixXd h(l, n + m);
    h << dm.c, dm.d;
    hbig.middleRows(i * l, l).noalias() = lc_inv * h;
    dx0.col(i) = dm.x0;
  }
  const MatrixXd a_bar = cur.a - cur.k * cur.c;
  MatrixXd& jtj = model->jtj;
  VectorXd& jte = model->jtr;
  jtj = MatrixXd::Zero(d, d);
  jte = VectorXd::Zero(d);
  // Sensitivities S(t) = d xh(t) / d zeta (n x d): S(t+1) = Abar S(t) + G_i z(t) per direction.
  // S(t+1) is formed in place in the forcing block's column t, so the recursion copies nothing.
  MatrixXd zc(nz, kBlock);
  MatrixXd forcing(n * d, kBlock), output(l * d, kBlock);
  MatrixXd jc(kBlock * l, d);
  MatrixXd sx = dx0;  // S(t) at the start of the block
  for (Index t0 = 0; t0 < n_samples; t0 += kBlock) {
    const Index rows = std::min(kBlock, n_samples - t0);
    zc.topLeftCorner(n, rows) = xh_.middleCols(t0, rows);
    zc.block(n, 0, m, rows) = ut_.middleCols(t0, rows);
    zc.block(n + m, 0, l, rows) = yt_.middleCols(t0, rows);
    forcing.leftCols(rows).noalias() = gbig * zc.leftCols(rows);
    output.leftCols(rows).noalias() = hbig * zc.topLeftCorner(n + m, rows);
    const double* s_now = sx.data();
    for (Index r = 0; r < rows; ++r) {
      // d e_w / d zeta = -(Lc^-1 C S + Lc^-1 H z), l x d, into rows r l .. r l + l - 1.
      double* de = output.col(r).data();
      AddProduct(c_white.data(), l, n, s_now, d, de);
      jc.middleRows(r * l, l) = -Eigen::Map<const MatrixXd>(de, l, d);
      double* s_next = forcing.col(r).data();
      AddProduct(a_bar.data(), n, n, s_now, d, s_next);
      s_now = s_next;
    }
    sx = Eigen::Map<const MatrixXd>(s_now, n, d);
    const auto jb = jc.topRows(rows * l);
    const MatrixXd ew = lc_inv * et_.middleCols(t0, rows);
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(jb.transpose());
    jte.noalias() += jb.transpose() * Eigen::Map<const VectorXd>(ew.data(), rows * l);
  }
  jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
  model->scale = 1.0 / static_cast<double>(n_samples);
}

// Levenberg-Marquardt as levmar runs it: from mu = 1e-3, a rejected step raises mu tenfold and
// is retried from the same linearisation, at most 12 times (then no step lowers F: at a
// minimum); an accepted one lowers it tenfold, to 1e-9 at least. Converged when two accepted
// steps in a row improve F = log det by less than options.tolerance (relative to max(1, |F|),
// since F crosses zero).
LevenbergMarquardtOptions LmOptions(const StateSpacePemOptions& options) {
  LevenbergMarquardtOptions lm;
  lm.max_iterations = options.max_iterations;
  lm.iteration_unit = IterationUnit::kLinearization;
  lm.damping_rule = DampingRule::kFixedFactor;
  lm.initial_damping = 1e-3;
  lm.damping_factor = 10.0;
  lm.min_damping = 1e-9;
  lm.max_damping = std::numeric_limits<double>::infinity();
  lm.max_consecutive_rejections = 12;
  lm.min_relative_diagonal = 1e-12;
  lm.gradient_tolerance = 0.0;
  lm.function_tolerance = options.tolerance;
  lm.function_tolerance_repeats = 2;
  lm.min_cost_scale = 1.0;
  lm.step_tolerance = 0.0;
  return lm;
}

}  // namespace

bool StateSpacePemOptions::Validate(std::string* error) const {
  if (max_iterations < 0) {
    if (error) *error = "ssest: max_iterations " + std::to_string(max_iterations) + " < 0";
    return false;
  }
  if (!(tolerance >= 0.0)) {
    if (error) *error = "ssest: tolerance " + std::to_string(tolerance) + " is negative";
    return false;
  }
  return true;
}

StateSpacePemResult RefineStateSpacePem(const StateSpaceModel& initial, const MatrixXd& u,
                                        const MatrixXd& y, const StateSpacePemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (u.cols() != initial.nu() || y.cols() != initial.ny() || u.rows() != y.rows()) {
    throw std::invalid_argument("ssest: data are " + std::to_string(u.rows()) + "x" +
                                std::to_string(u.cols()) + " inputs and " +
                                std::to_string(y.rows()) + "x" + std::to_string(y.cols()) +
                                " outputs, the model has " + std::to_string(initial.nu()) +
                                " inputs and " + std::to_string(initial.ny()) + " outputs");
  }
  if (!u.allFinite() || !y.allFinite())
    throw std::invalid_argument("ssest: data contain NaN or inf");
  Layout lay;
  lay.n = initial.order();
  lay.m = initial.nu();
  lay.l = initial.ny();
  lay.d = options.estimate_d;
  lay.k = options.estimate_k;
  lay.x0 = options.estimate_x0;
  const Index n_samples = u.rows();
  if (n_samples * lay.l <= lay.Size()) {
    throw std::invalid_argument("ssest: " + std::to_string(n_samples) +
                                " samples are too few for " + std::to_string(lay.Size()) +
                                " parameters of order " + std::to_string(lay.n));
  }
  const MatrixXd ut = u.transpose();
  const MatrixXd yt = y.transpose();
  Blocks cur{initial.a(), initial.b(), initial.c(), initial.d(), initial.k(), initial.x0()};

  StateSpacePemResult result;
  result.summary.method = "state-space PEM (Levenberg-Marquardt)";
  std::string note;
  std::unique_ptr<StateSpaceProblem> problem =
      std::make_unique<StateSpaceProblem>(lay, ut, yt, cur);
  VectorXd x = Pack(lay, cur);
  double v0 = 0.0;
  if (!problem->Evaluate(x, &v0)) {
    cur.k.setZero();  // fall back to the output-error predictor
    problem = std::make_unique<StateSpaceProblem>(lay, ut, yt, cur);
    x = Pack(lay, cur);
    if (!problem->Evaluate(x, &v0)) {
      throw std::invalid_argument("ssest: the initial model is unstable (|eig(A)| >= 1)");
    }
    note = "initial predictor unstable, started from K = 0";
  }
  const LevenbergMarquardtSummary lm = MinimizeLevenbergMarquardt(LmOptions(options), *problem, &x);
  const Blocks& fit = problem->current();
  result.free_parameters = problem->free_parameters();
  result.summary.status = ToEstimationStatus(lm.termination_type);
  result.summary.message = note.empty() ? lm.message : note + "; " + lm.message;
  result.summary.iterations = lm.iterations;
  result.summary.initial_loss = std::exp(lm.initial_cost);
  result.summary.loss = std::exp(lm.final_cost);
  result.model =
      StateSpaceModel(fit.a, fit.b, fit.c, fit.d, fit.k, fit.x0, initial.ts(), problem->lambda());
  result.summary.wall_s = Seconds(t_start);
  return result;
}

StateSpacePemResult EstimateStateSpacePem(const MatrixXd& u, const MatrixXd& y,
                                          const SubspaceOptions& subspace,
                                          StateSpacePemOptions options, double ts,
                                          SubspaceResult* start) {
  const auto t_start = std::chrono::steady_clock::now();
  SubspaceResult initial = EstimateSubspace(u, y, subspace, ts);
  options.estimate_d = options.estimate_d || subspace.feedthrough;
  StateSpacePemResult result = RefineStateSpacePem(initial.model, u, y, options);
  result.summary.wall_s = Seconds(t_start);  // the subspace start included
  if (start != nullptr) *start = std::move(initial);
  return result;
}

}  // namespace rigloop::core
