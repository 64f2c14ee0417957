#include "core/state_space_pem.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace rigloop::core {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr Index kChunk = 1024;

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
  const MatrixXd b_bar = m.b - m.k * m.d;
  const Index n_samples = ut.cols();
  et->resize(yt.rows(), n_samples);
  if (xh != nullptr) xh->resize(m.a.rows(), n_samples);
  VectorXd x = m.x0;
  VectorXd x_next(x.size());
  for (Index t = 0; t < n_samples; ++t) {
    if (xh != nullptr) xh->col(t) = x;
    et->col(t).noalias() = yt.col(t) - m.c * x - m.d * ut.col(t);
    x_next.noalias() = a_bar * x + b_bar * ut.col(t) + m.k * yt.col(t);
    x = x_next;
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

std::string ToString(StateSpacePemStatus status) {
  switch (status) {
    case StateSpacePemStatus::kConverged: return "converged";
    case StateSpacePemStatus::kMaxIterations: return "max_iterations";
    case StateSpacePemStatus::kNoProgress: return "no_progress";
  }
  return "?";
}

std::string StateSpacePemResult::BriefReport() const {
  std::ostringstream os;
  os << "ssest: " << ToString(status) << " after " << iterations << " iterations, loss "
     << initial_loss << " -> " << loss << " (" << free_parameters << " free parameters)";
  if (!message.empty()) os << "; " << message;
  return os.str();
}

StateSpacePemResult RefineStateSpacePem(const StateSpaceModel& initial, const MatrixXd& u,
                                        const MatrixXd& y, const StateSpacePemOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (u.cols() != initial.nu() || y.cols() != initial.ny() || u.rows() != y.rows()) {
    throw std::invalid_argument("ssest: data are " + std::to_string(u.rows()) + "x" +
                                std::to_string(u.cols()) + " inputs and " +
                                std::to_string(y.rows()) + "x" + std::to_string(y.cols()) +
                                " outputs, the model has " + std::to_string(initial.nu()) +
                                " inputs and " + std::to_string(initial.ny()) + " outputs");
  }
  if (!u.allFinite() || !y.allFinite()) throw std::invalid_argument("ssest: data contain NaN or inf");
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
  MatrixXd et, xh, lambda;
  if (!Residuals(cur, ut, yt, &et, &xh)) {
    cur.k.setZero();  // fall back to the output-error predictor
    if (!Residuals(cur, ut, yt, &et, &xh)) {
      throw std::invalid_argument("ssest: the initial model is unstable (|eig(A)| >= 1)");
    }
    result.message = "initial predictor unstable, started from K = 0";
  }
  double v = Criterion(et, &lambda);
  result.initial_loss = std::exp(v);
  const Index n = lay.n, m = lay.m, l = lay.l;
  const Index nz = n + m + l;
  double mu = 1e-3;
  int small_steps = 0;
  result.status = StateSpacePemStatus::kMaxIterations;
  for (int iter = 1; iter <= options.max_iterations; ++iter) {
    const MatrixXd basis = LocalBasis(lay, cur);
    const Index d = basis.cols();
    result.free_parameters = d;
    // Per direction i: G_i = [dAbar dBbar dK] acting on z = [xh; u; y], H_i = [dC dD] on
    // [xh; u], stacked so that one product gives every direction's forcing.
    MatrixXd gbig(n * d, nz), hbig(l * d, n + m);
    MatrixXd dx0(n, d);
    for (Index i = 0; i < d; ++i) {
      const Blocks dm = Unpack(lay, basis.col(i), nullptr);
      gbig.middleRows(i * n, n) << dm.a - dm.k * cur.c - cur.k * dm.c,
          dm.b - dm.k * cur.d - cur.k * dm.d, dm.k;
      hbig.middleRows(i * l, l) << dm.c, dm.d;
      dx0.col(i) = dm.x0;
    }
    // Whitening with the current covariance: W = Lambda^-1 = Lc^-T Lc^-1.
    const Eigen::LLT<MatrixXd> lam_llt(lambda);
    const MatrixXd lc_inv = lam_llt.matrixL().solve(MatrixXd::Identity(l, l));
    const MatrixXd a_bar = cur.a - cur.k * cur.c;
    MatrixXd sx = dx0;  // d xh / d zeta, n x d
    MatrixXd sx_next(n, d);
    MatrixXd jtj = MatrixXd::Zero(d, d);
    VectorXd jte = VectorXd::Zero(d);
    MatrixXd jc(kChunk * l, d);
    VectorXd ec(kChunk * l);
    VectorXd z(nz), zo(n + m), f(n * d), g(l * d);
    MatrixXd de(l, d);
    for (Index t0 = 0; t0 < n_samples; t0 += kChunk) {
      const Index rows = std::min(kChunk, n_samples - t0);
      for (Index r = 0; r < rows; ++r) {
        const Index t = t0 + r;
        z << xh.col(t), ut.col(t), yt.col(t);
        zo << xh.col(t), ut.col(t);
        g.noalias() = hbig * zo;
        // d e / d zeta = -(C Sx + H z)
        de.noalias() = cur.c * sx;
        de += Eigen::Map<const MatrixXd>(g.data(), l, d);
        jc.middleRows(r * l, l).noalias() = -lc_inv * de;
        ec.segment(r * l, l).noalias() = lc_inv * et.col(t);
        f.noalias() = gbig * z;
        sx_next.noalias() = a_bar * sx;
        sx_next += Eigen::Map<const MatrixXd>(f.data(), n, d);
        sx.swap(sx_next);
      }
      const auto jb = jc.topRows(rows * l);
      jtj.selfadjointView<Eigen::Lower>().rankUpdate(jb.transpose());
      jte.noalias() += jb.transpose() * ec.head(rows * l);
    }
    jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
    const VectorXd diag = jtj.diagonal().cwiseMax(1e-12 * std::max(jtj.diagonal().maxCoeff(), 1e-300));
    const VectorXd theta = Pack(lay, cur);
    bool accepted = false;
    double v_new = v;
    Blocks trial;
    MatrixXd et_new, xh_new, lambda_new;
    for (int attempt = 0; attempt < 12; ++attempt) {
      MatrixXd lhs = jtj;
      lhs.diagonal() += mu * diag;
      const VectorXd step = -lhs.ldlt().solve(jte);
      trial = Unpack(lay, theta + basis * step, &cur);
      if (Residuals(trial, ut, yt, &et_new, &xh_new)) {
        v_new = Criterion(et_new, &lambda_new);
        if (v_new < v) {
          accepted = true;
          break;
        }
      }
      mu *= 10.0;
    }
    result.iterations = iter;
    if (!accepted) {
      result.status = StateSpacePemStatus::kConverged;
      result.message += (result.message.empty() ? "" : "; ") +
                        std::string("no descent step found (at a minimum)");
      break;
    }
    const double improvement = (v - v_new) / std::max(1.0, std::abs(v));
    cur = trial;
    et.swap(et_new);
    xh.swap(xh_new);
    lambda = lambda_new;
    v = v_new;
    mu = std::max(mu / 10.0, 1e-9);
    if (improvement < options.tolerance) {
      if (++small_steps >= 2) {
        result.status = StateSpacePemStatus::kConverged;
        break;
      }
    } else {
      small_steps = 0;
    }
  }
  result.loss = std::exp(v);
  result.model = StateSpaceModel(cur.a, cur.b, cur.c, cur.d, cur.k, cur.x0, initial.ts(), lambda);
  return result;
}

StateSpacePemResult EstimateStateSpacePem(const MatrixXd& u, const MatrixXd& y,
                                          const SubspaceOptions& subspace,
                                          StateSpacePemOptions options, double ts,
                                          SubspaceResult* start) {
  SubspaceResult initial = EstimateSubspace(u, y, subspace, ts);
  options.estimate_d = options.estimate_d || subspace.feedthrough;
  StateSpacePemResult result = RefineStateSpacePem(initial.model, u, y, options);
  if (start != nullptr) *start = std::move(initial);
  return result;
}

}  // namespace rigloop::core
