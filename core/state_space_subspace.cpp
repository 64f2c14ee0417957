#include "core/state_space_subspace.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "core/state_space_kernels.hpp"
#include "core/state_space_riccati.hpp"

namespace rigloop::core {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr Index kChunk = 2048;  // Hankel columns formed at a time

// Columns t0 .. t0+cols-1 of the stacked Hankel matrix [Uf; Up; Yp; Yf] with s block rows;
// ut is nu x N, yt is ny x N (one sample per column).
void FillHankel(const MatrixXd& ut, const MatrixXd& yt, Index s, Index t0, Index cols,
                MatrixXd* h) {
  const Index m = ut.rows();
  const Index l = yt.rows();
  h->resize(2 * (m + l) * s, cols);
  // Column c, top to bottom: future inputs u(t0+c+s+i), past inputs u(t0+c+i), past outputs
  // y(t0+c+i), future outputs y(t0+c+s+i), i < s. Samples are the columns of ut and yt, so each
  // of the four runs is contiguous in both: four copies per column, written in order (row
  // blocks written across the columns were strided, 0.1 us per element).
  for (Index c = 0; c < cols; ++c) {
    double* out = h->col(c).data();
    const double* u = ut.data() + (t0 + c) * m;
    const double* y = yt.data() + (t0 + c) * l;
    out = std::copy(u + s * m, u + 2 * s * m, out);
    out = std::copy(u, u + s * m, out);
    out = std::copy(y, y + s * l, out);
    std::copy(y + s * l, y + 2 * s * l, out);
  }
}

// H H' for the j columns of the stacked Hankel matrix of FillHankel, from the lagged products
// of w = [u; y] (p = nu + ny channels). Row r of H is the channel a(r) of w shifted by o(r)
// samples (o = s + i for the future block rows i, i for the past), so the entry of rows r1, r2
// with o(r1) >= o(r2) is
//   P_ab(d, k) = sum_{t=k}^{k+j-1} w_a(t + d) w_b(t),  a = a(r1), b = a(r2), d = o(r1) - o(r2),
// k = o(r2), and a window one sample later is P(d, k+1) = P(d, k) - w(k+d) w(k)' +
// w(k+j+d) w(k+j)'. The 2s lags P(d, 0) (one 2 s p x j times j x p product) and (2s)^2 / 2
// rank-one corrections replace the rank updates of the whole 2 p s x j matrix: s times fewer
// multiply-adds (SLICOT's IB01MD has a fast option built on the same block-Hankel
// structure). Each entry carries at most 2 (2s) more roundings of its size than a direct sum;
// against a long-double Gram matrix of the ss4 data (docs/performance.md) both are accurate to
// 5.3e-16 in norm.
MatrixXd HankelGram(const MatrixXd& ut, const MatrixXd& yt, Index s, Index j) {
  const Index m = ut.rows();
  const Index l = yt.rows();
  const Index p = m + l;
  const Index n_lags = 2 * s;
  MatrixXd w(p, ut.cols());
  w.topRows(m) = ut;
  w.bottomRows(l) = yt;
  // Every P(d, 0) in one product: column t of the 2s p x j matrix v is w(t), ..., w(t + 2s - 1)
  // stacked, which is w's storage from sample t on (columns one sample apart, overlapping).
  const Eigen::Map<const MatrixXd, 0, Eigen::OuterStride<>> v(w.data(), n_lags * p, j,
                                                              Eigen::OuterStride<>(p));
  const MatrixXd first = v * w.leftCols(j).transpose();
  // lag[d][k] = P(d, k), k < 2s - d (offsets run 0 .. 2s - 1).
  std::vector<std::vector<MatrixXd>> lag(static_cast<std::size_t>(n_lags));
  for (Index d = 0; d < n_lags; ++d) {
    auto& row = lag[static_cast<std::size_t>(d)];
    row.resize(static_cast<std::size_t>(n_lags - d));
    row[0] = first.middleRows(d * p, p);
    for (Index k = 0; k + 1 < n_lags - d; ++k) {
      MatrixXd next = row[static_cast<std::size_t>(k)];
      next.noalias() -= w.col(k + d) * w.col(k).transpose();
      next.noalias() += w.col(k + j + d) * w.col(k + j).transpose();
      row[static_cast<std::size_t>(k + 1)] = std::move(next);
    }
  }
  // Offset and channel of each row of [Uf; Up; Yp; Yf].
  const Index ms = m * s, ls = l * s, nr = 2 * (ms + ls);
  std::vector<Index> offset(static_cast<std::size_t>(nr)), channel(static_cast<std::size_t>(nr));
  for (Index r = 0; r < nr; ++r) {
    const bool input = r < 2 * ms;
    const Index q = input ? r : r - 2 * ms;  // row within [Uf; Up] or [Yp; Yf]
    const Index width = input ? m : l;
    const Index block = input ? (q < ms ? q + ms : q - ms) : q;  // Up / Yp first, then future
    offset[static_cast<std::size_t>(r)] = block / width;
    channel[static_cast<std::size_t>(r)] = (input ? 0 : m) + block % width;
  }
  MatrixXd gram(nr, nr);
  for (Index r2 = 0; r2 < nr; ++r2) {
    for (Index r1 = 0; r1 < nr; ++r1) {
      Index o1 = offset[static_cast<std::size_t>(r1)], o2 = offset[static_cast<std::size_t>(r2)];
      Index a = channel[static_cast<std::size_t>(r1)], b = channel[static_cast<std::size_t>(r2)];
      if (o1 < o2) {
        std::swap(o1, o2);
        std::swap(a, b);
      }
      gram(r1, r2) = lag[static_cast<std::size_t>(o1 - o2)][static_cast<std::size_t>(o2)](a, b);
    }
  }
  return gram;
}

// Lower-triangular L with H = L Q' (Q'Q = I): Cholesky of H H', or QR of H' when the
// Gram matrix is numerically singular.
MatrixXd CompressHankel(const MatrixXd& ut, const MatrixXd& yt, Index s, Index j,
                        bool* used_qr) {
  const Index nr = 2 * (ut.rows() + yt.rows()) * s;
  const MatrixXd gram = HankelGram(ut, yt, s, j);
  MatrixXd h;
  Eigen::LLT<MatrixXd> llt(gram);
  *used_qr = false;
  if (llt.info() == Eigen::Success) {
    const VectorXd diag = MatrixXd(llt.matrixL()).diagonal();
    if (diag.minCoeff() > 1e-7 * diag.maxCoeff()) return llt.matrixL();
  }
  *used_qr = true;
  FillHankel(ut, yt, s, 0, j, &h);
  Eigen::HouseholderQR<MatrixXd> qr(h.transpose());
  MatrixXd r = qr.matrixQR().topRows(nr).triangularView<Eigen::Upper>();
  return r.transpose();
}

// Least-squares solution of x * M = rhs for M square lower triangular (possibly
// ill-conditioned): via complete orthogonal decomposition for robustness.
MatrixXd RightSolve(const MatrixXd& m, const MatrixXd& rhs) {
  Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(m.transpose());
  return cod.solve(rhs.transpose()).transpose();
}

MatrixXd PseudoInverse(const MatrixXd& m) {
  Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(m);
  return cod.pseudoInverse();
}

Index OrderFromGap(const VectorXd& sv, Index max_order) {
  Index best = 1;
  double best_gap = -1.0;
  for (Index i = 0; i + 1 < sv.size() && i + 1 <= max_order; ++i) {
    if (!(sv(i + 1) > 0.0)) {
      if (sv(i) > 0.0) return i + 1;
      break;
    }
    const double gap = std::log(sv(i) / sv(i + 1));
    if (gap > best_gap) {
      best_gap = gap;
      best = i + 1;
    }
  }
  return best;
}

// B, D (columns of theta) and x0 by least squares on the simulation error with A, C fixed:
//   y(t) = C A^t x0 + sum_jj V_jj(t) b_jj + D u(t),  V_jj(t) = C sum_{k<t} A^(t-k-1) u_jj(k),
// b_jj the column jj of B. Regressor rows are t * ny + r. Every block comes from one filter run
// of n x ny (1 + nu) states, Z(t) = [(C A^t)', V_1(t)', ..., V_nu(t)'],
//   Z(t+1) = A' Z(t) + [0, u_1(t) C', ..., u_nu(t) C'],
// since sum_k A^(t-k-1) u(k) commutes with A (V_jj(t+1) = V_jj(t) A + u_jj(t) C; simulating the
// n x n state response to each input instead costs n times more). The rows are reduced a
// block at a time to the triangular factor of [regressor | y] (a Householder QR of the factor
// stacked on the new rows), so the N ny x p regressor is never stored; theta solves the p x p
// triangular system, by a column-pivoting QR (R has the regressor's singular values, so the
// rank decision is the full QR's). @pre A stable.
void LeastSquaresBdx0(const MatrixXd& a, const MatrixXd& c, const MatrixXd& ut,
                      const MatrixXd& yt, bool with_d, bool with_x0, MatrixXd* b, MatrixXd* d,
                      VectorXd* x0, const StopFlag* stop) {
  const Index n = a.rows();
  const Index m = ut.rows();
  const Index l = yt.rows();
  const Index n_samples = ut.cols();
  const Index p = (with_x0 ? n : 0) + n * m + (with_d ? l * m : 0);
  const Index z_cols = l * (1 + m);
  const MatrixXd at = a.transpose();
  const MatrixXd ct = c.transpose();
  MatrixXd z = MatrixXd::Zero(n, z_cols);
  MatrixXd z_next(n, z_cols);
  z.leftCols(l) = ct;
  constexpr Index kBlockRows = 512;  // regressor rows reduced at a time
  MatrixXd w = MatrixXd::Zero(p + 1 + kBlockRows, p + 1);
  Index fill = p + 1;  // rows 0..p hold the triangular factor so far
  const auto reduce = [&]() {
    ThrowIfStopped(stop);
    Eigen::Ref<MatrixXd> stacked(w.topRows(fill));
    const Eigen::HouseholderQR<Eigen::Ref<MatrixXd>> qr(stacked);
    w.topRows(p + 1).triangularView<Eigen::StrictlyLower>().setZero();
    fill = p + 1;
  };
  for (Index t = 0; t < n_samples; ++t) {
    if (fill + l > w.rows()) reduce();
    for (Index r = 0; r < l; ++r, ++fill) {
      Index col = 0;
      if (with_x0) {
        for (Index i = 0; i < n; ++i) w(fill, i) = z(i, r);
        col = n;
      }
      for (Index jj = 0; jj < m; ++jj) {
        for (Index i = 0; i < n; ++i) w(fill, col + jj * n + i) = z(i, l + jj * l + r);
      }
      col += n * m;
      if (with_d) {
        for (Index jj = 0; jj < m; ++jj) {
          for (Index rr = 0; rr < l; ++rr) w(fill, col + jj * l + rr) = rr == r ? ut(jj, t) : 0.0;
        }
      }
      w(fill, p) = yt(r, t);
    }
    z_next.setZero();
    kernels::AddProduct(at.data(), n, n, z.data(), z_cols, z_next.data());
    for (Index jj = 0; jj < m; ++jj) z_next.middleCols(l + jj * l, l) += ut(jj, t) * ct;
    z.swap(z_next);
  }
  if (fill > p + 1) reduce();
  const MatrixXd r_factor = w.topLeftCorner(p, p);
  const VectorXd theta = r_factor.colPivHouseholderQr().solve(VectorXd(w.col(p).head(p)));
  Index col = 0;
  *x0 = VectorXd::Zero(n);
  if (with_x0) {
    *x0 = theta.head(n);
    col = n;
  }
  b->resize(n, m);
  for (Index jj = 0; jj < m; ++jj) b->col(jj) = theta.segment(col + jj * n, n);
  col += n * m;
  *d = MatrixXd::Zero(l, m);
  if (with_d) {
    for (Index jj = 0; jj < m; ++jj) d->col(jj) = theta.segment(col + jj * l, l);
  }
}

}  // namespace

std::string ToString(SubspaceWeighting weighting) {
  switch (weighting) {
    case SubspaceWeighting::kN4sid: return "n4sid";
    case SubspaceWeighting::kMoesp: return "moesp";
    case SubspaceWeighting::kCva: return "cva";
  }
  return "?";
}

SubspaceWeighting SubspaceWeightingFromString(std::string_view text) {
  if (text == "n4sid") return SubspaceWeighting::kN4sid;
  if (text == "moesp") return SubspaceWeighting::kMoesp;
  if (text == "cva") return SubspaceWeighting::kCva;
  throw std::invalid_argument("unknown subspace weighting '" + std::string(text) +
                              "' (use n4sid, moesp or cva)");
}

std::string ToString(SubspaceStatus status) {
  switch (status) {
    case SubspaceStatus::kSuccess: return "success";
    case SubspaceStatus::kIllConditioned: return "ill_conditioned";
    case SubspaceStatus::kNoKalmanGain: return "no_kalman_gain";
  }
  return "?";
}

bool SubspaceOptions::Validate(std::string* error) const {
  const auto fail = [&](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (order < 0) return fail("subspace: order " + std::to_string(order) + " is negative");
  if (horizon < 0) return fail("subspace: horizon " + std::to_string(horizon) + " is negative");
  if (max_order < 0) {
    return fail("subspace: max_order " + std::to_string(max_order) + " is negative");
  }
  return true;
}

std::string SubspaceResult::BriefReport() const {
  std::ostringstream os;
  os << "subspace order " << order << ", horizon " << horizon << ": " << ToString(status)
     << ", loss " << loss;
  if (!message.empty()) os << " (" << message << ")";
  return os.str();
}

Index DefaultSubspaceHorizon(Index order, Index ny) {
  if (order <= 0) return 15;
  const Index needed = (order + ny - 1) / std::max<Index>(ny, 1) + 1;
  return std::max<Index>(needed, 15);
}

Index MinimumSubspaceSamples(Index horizon, Index nu, Index ny) {
  return 2 * (nu + ny + 1) * horizon - 1;
}

Index ResolveSubspaceHorizon(const SubspaceOptions& options, Index n_samples, Index m, Index l) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  Index s = options.horizon > 0 ? options.horizon : DefaultSubspaceHorizon(options.order, l);
  if (options.horizon == 0) {
    // Shorten the default horizon for short records, down to what the order needs.
    const Index needed = std::max<Index>((options.order + l - 1) / l + 1, 2);
    while (s > needed && n_samples < MinimumSubspaceSamples(s, m, l)) --s;
  }
  const Index max_n = l * (s - 1);
  if (options.order > max_n) {
    throw std::invalid_argument("subspace: order " + std::to_string(options.order) +
                                " is too large for horizon " + std::to_string(s) + " with " +
                                std::to_string(l) + " output(s) (at most " +
                                std::to_string(max_n) + ")");
  }
  if (s < 2) throw std::invalid_argument("subspace: horizon " + std::to_string(s) + " < 2");
  const Index min_samples = MinimumSubspaceSamples(s, m, l);
  if (n_samples < min_samples) {
    throw std::invalid_argument(
        "subspace: " + std::to_string(n_samples) + " samples are too few for order " +
        std::to_string(options.order) + " (horizon " + std::to_string(s) + ", " +
        std::to_string(m) + " input(s), " + std::to_string(l) + " output(s) need at least " +
        std::to_string(min_samples) + ")");
  }
  return s;
}

double PredictionLoss(const StateSpaceModel& model, const MatrixXd& u, const MatrixXd& y,
                      MatrixXd* covariance) {
  const MatrixXd e = model.Residuals(u, y);
  const MatrixXd lambda = (e.transpose() * e) / static_cast<double>(e.rows());
  if (covariance != nullptr) *covariance = lambda;
  return lambda.rows() == 1 ? lambda(0, 0) : lambda.determinant();
}

SubspaceResult EstimateSubspace(const MatrixXd& u, const MatrixXd& y,
                                const SubspaceOptions& options, double ts) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (u.rows() != y.rows()) {
    throw std::invalid_argument("subspace: input has " + std::to_string(u.rows()) +
                                " samples but output has " + std::to_string(y.rows()));
  }
  if (u.cols() < 1) throw std::invalid_argument("subspace: no input columns");
  if (y.cols() < 1) throw std::invalid_argument("subspace: no output columns");
  if (!u.allFinite() || !y.allFinite()) {
    throw std::invalid_argument("subspace: data contain NaN or inf");
  }
  const Index m = u.cols();
  const Index l = y.cols();
  const Index n_samples = u.rows();
  const Index s = ResolveSubspaceHorizon(options, n_samples, m, l);
  SubspaceResult result;
  result.horizon = s;
  const MatrixXd ut = u.transpose();
  const MatrixXd yt = y.transpose();
  const Index j = n_samples - 2 * s + 1;
  const Index ms = m * s;
  const Index ls = l * s;
  const Index ps = ms + ls;  // rows of Wp

  bool used_qr = false;
  ThrowIfStopped(options.stop);
  const MatrixXd lfac = CompressHankel(ut, yt, s, j, &used_qr);
  ThrowIfStopped(options.stop);
  // Blocks of L: rows/cols [Uf | Up | Yp | Yf].
  const MatrixXd l_pp = lfac.block(ms, ms, ps, ps);            // Wp on Q2, Q3
  const MatrixXd l_fp = lfac.block(2 * ms + ls, ms, ls, ps);   // Yf on Q2, Q3
  const MatrixXd l_p13 = lfac.block(ms, 0, ps, 2 * ms + ls);   // Wp on Q1..Q3
  const double cond_diag = l_pp.diagonal().cwiseAbs().minCoeff() /
                           std::max(l_pp.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  // Oblique projection O = Lw Wp with Lw = L_fp L_pp^-1.
  const MatrixXd lw = RightSolve(l_pp, l_fp);

  MatrixXd weighted;
  MatrixXd w1_inv = MatrixXd::Identity(ls, ls);
  switch (options.weighting) {
    case SubspaceWeighting::kN4sid:
      weighted = lw * l_p13;
      break;
    case SubspaceWeighting::kMoesp:
      weighted = l_fp;
      break;
    case SubspaceWeighting::kCva: {
      const MatrixXd yf_perp = lfac.block(2 * ms + ls, ms, ls, ps + ls);
      Eigen::LLT<MatrixXd> llt(yf_perp * yf_perp.transpose());
      if (llt.info() != Eigen::Success) {
        throw std::invalid_argument("subspace: CVA weighting is singular (an output is "
                                    "predicted exactly by the inputs)");
      }
      w1_inv = llt.matrixL();
      weighted = llt.matrixL().solve(l_fp);
      break;
    }
  }
  ThrowIfStopped(options.stop);
  Eigen::JacobiSVD<MatrixXd> svd(weighted, Eigen::ComputeThinU);
  ThrowIfStopped(options.stop);
  result.singular_values = svd.singularValues();

  Index n = options.order;
  if (n == 0) {
    Index cap = l * (s - 1);
    if (options.max_order > 0) cap = std::min(cap, options.max_order);
    n = OrderFromGap(result.singular_values, cap);
  }
  result.order = n;
  const VectorXd sqrt_sv = result.singular_values.head(n).cwiseSqrt();
  const MatrixXd gamma = w1_inv * svd.matrixU().leftCols(n) * sqrt_sv.asDiagonal();
  MatrixXd c = gamma.topRows(l);
  MatrixXd a = PseudoInverse(gamma.topRows(ls - l)) * gamma.bottomRows(ls - l);
  bool stabilised = false;
  if (options.enforce_stability && SpectralRadius(a) >= 1.0 - 1e-9) {
    // Reflect the eigenvalues on or outside the unit circle into it (lambda -> 1 / conj(lambda),
    // pulled 1e-6 inside if |lambda| = 1); the eigenvectors, and so C's view of each mode, stay.
    Eigen::EigenSolver<MatrixXd> es(a);
    Eigen::VectorXcd lambda = es.eigenvalues();
    for (Index i = 0; i < lambda.size(); ++i) {
      const double r = std::abs(lambda(i));
      if (r >= 1.0 - 1e-9) lambda(i) = std::polar(std::min(1.0 / r, 1.0 - 1e-6), std::arg(lambda(i)));
    }
    const Eigen::MatrixXcd v = es.eigenvectors();
    a = (v * lambda.asDiagonal() * v.inverse()).real();
    stabilised = true;
  }

  // State sequence Xh(t) = Gamma^+ O(:, t), at times s .. s + j - 1.
  const MatrixXd t_state = PseudoInverse(gamma) * lw;  // n x ps
  MatrixXd xh(n, j);
  {
    MatrixXd h;
    for (Index t0 = 0; t0 < j; t0 += kChunk) {
      ThrowIfStopped(options.stop);
      const Index cols = std::min(kChunk, j - t0);
      FillHankel(ut, yt, s, t0, cols, &h);
      xh.middleCols(t0, cols).noalias() = t_state * h.middleRows(ms, ps);
    }
  }
  // Next state sequence Xh+(t) = Gamma_{s-1}^+ (Yf- /_{Uf-} Wp+), with one more past block:
  // Wp+ = [Up; u(t+s); Yp; y(t+s)], Uf- and Yf- the future without their first block. The
  // projection comes from the Gram matrix H H' = L L' of the same rows.
  MatrixXd xh_next(n, j);
  {
    const MatrixXd gram = lfac * lfac.transpose();
    std::vector<Index> idx_z;
    for (Index r = m; r < ms; ++r) idx_z.push_back(r);                     // Uf-
    const Index n_ufm = ms - m;
    for (Index r = ms; r < 2 * ms; ++r) idx_z.push_back(r);                // Up
    for (Index r = 0; r < m; ++r) idx_z.push_back(r);                      // u(t+s)
    for (Index r = 2 * ms; r < 2 * ms + ls; ++r) idx_z.push_back(r);       // Yp
    for (Index r = 2 * ms + ls; r < 2 * ms + ls + l; ++r) idx_z.push_back(r);  // y(t+s)
    std::vector<Index> idx_y;
    for (Index r = 2 * ms + ls + l; r < 2 * ms + 2 * ls; ++r) idx_y.push_back(r);  // Yf-
    const MatrixXd g_zz = gram(idx_z, idx_z);
    const MatrixXd g_yz = gram(idx_y, idx_z);
    const MatrixXd theta =
        Eigen::CompleteOrthogonalDecomposition<MatrixXd>(g_zz).solve(g_yz.transpose()).transpose();
    const MatrixXd t_next =
        PseudoInverse(gamma.topRows(ls - l)) * theta.rightCols(theta.cols() - n_ufm);
    MatrixXd h;
    for (Index t0 = 0; t0 < j; t0 += kChunk) {
      ThrowIfStopped(options.stop);
      const Index cols = std::min(kChunk, j - t0);
      FillHankel(ut, yt, s, t0, cols, &h);
      auto out = xh_next.middleCols(t0, cols);
      out.noalias() = t_next.leftCols(ms) * h.middleRows(ms, ms);
      out.noalias() += t_next.middleCols(ms, m) * h.topRows(m);
      out.noalias() += t_next.middleCols(ms + m, ls) * h.middleRows(2 * ms, ls);
      out.noalias() += t_next.middleCols(ms + m + ls, l) * h.middleRows(2 * ms + ls, l);
    }
  }
  const MatrixXd u_s = ut.middleCols(s, j);
  const MatrixXd y_s = yt.middleCols(s, j);

  MatrixXd b, d;
  VectorXd x0 = VectorXd::Zero(n);
  const bool stable = SpectralRadius(a) < 1.0 - 1e-9;
  if (stable) {
    LeastSquaresBdx0(a, c, ut, yt, options.feedthrough, options.estimate_x0, &b, &d, &x0,
                     options.stop);
  } else {
    // State-sequence regression: [Xh+ - A Xh; y - C Xh] = [B; D] u.
    MatrixXd lhs(n + l, j);
    lhs.topRows(n) = xh_next - a * xh;
    lhs.bottomRows(l) = y_s - c * xh;
    const MatrixXd& us = u_s;
    const MatrixXd bd = us.transpose().colPivHouseholderQr().solve(lhs.transpose()).transpose();
    b = bd.topRows(n);
    d = options.feedthrough ? MatrixXd(bd.bottomRows(l)) : MatrixXd::Zero(l, m);
    if (options.estimate_x0) {
      // Back-propagate the first estimated state is unsafe for unstable A; use Xh(s) as the
      // state at time s and fit x0 on the first s samples only.
      const Index w = std::min<Index>(n_samples, 4 * s);
      MatrixXd phi(w * l, n);
      VectorXd target(w * l);
      MatrixXd obs = c;
      VectorXd xf = VectorXd::Zero(n);
      for (Index t = 0; t < w; ++t) {
        phi.middleRows(t * l, l) = obs;
        target.segment(t * l, l) = yt.col(t) - c * xf - d * ut.col(t);
        xf = a * xf + b * ut.col(t);
        obs = obs * a;
      }
      x0 = phi.colPivHouseholderQr().solve(target);
    }
  }

  // Noise model from the state-sequence residuals.
  MatrixXd wv(n + l, j);
  wv.topRows(n) = xh_next - a * xh - b * u_s;
  wv.bottomRows(l) = y_s - c * xh - d * u_s;
  MatrixXd cov = (wv * wv.transpose()) / static_cast<double>(j);
  MatrixXd r = cov.bottomRightCorner(l, l);
  r.diagonal().array() += 1e-12 * std::max(r.trace(), 1e-300);
  MatrixXd k = MatrixXd::Zero(n, l);
  std::string k_message;
  try {
    const KalmanGainResult kg =
        SteadyStateKalmanGain(a, c, cov.topLeftCorner(n, n), r, cov.topRightCorner(n, l));
    k = kg.k;
    if (!kg.converged) {
      result.status = SubspaceStatus::kNoKalmanGain;
      k_message = kg.message;
    }
  } catch (const std::invalid_argument& e) {
    result.status = SubspaceStatus::kNoKalmanGain;
    k_message = e.what();
  }

  result.model = StateSpaceModel(a, b, c, d, k, x0, ts);
  result.loss = PredictionLoss(result.model, u, y, &result.residual_covariance);
  result.model.set_noise_covariance(result.residual_covariance);

  std::ostringstream msg;
  msg << ToString(options.weighting) << ", " << (used_qr ? "QR" : "Cholesky")
      << " compression, j = " << j;
  if (stabilised) msg << ", unstable eigenvalues of A reflected into the unit circle";
  if (!stable) msg << ", A not stable (B, D from the state regression)";
  if (cond_diag < 1e-10) {
    if (result.status == SubspaceStatus::kSuccess) result.status = SubspaceStatus::kIllConditioned;
    msg << ", past data nearly rank deficient (input not persistently exciting?)";
  }
  if (!k_message.empty()) msg << ", " << k_message;
  result.message = msg.str();
  return result;
}

}  // namespace rigloop::core
