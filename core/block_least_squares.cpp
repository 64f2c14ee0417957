#include "core/block_least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <Eigen/Cholesky>
#include <Eigen/QR>

namespace rigloop::core {

void FillLaggedBlock(const std::vector<LaggedColumn>& columns, Eigen::Index t0,
                     Eigen::Index rows, Eigen::MatrixXd& out) {
  for (std::size_t j = 0; j < columns.size(); ++j) {
    const LaggedColumn& c = columns[j];
    double* dst = out.col(static_cast<Eigen::Index>(j)).data();
    const Eigen::Index start = t0 - c.lag;
    Eigen::Index r = 0;
    for (; r < rows && start + r < 0; ++r) dst[r] = 0.0;
    const double* src = c.signal + start;
    if (c.scale == 1.0) {
      for (; r < rows; ++r) dst[r] = src[r];
    } else {
      for (; r < rows; ++r) dst[r] = c.scale * src[r];
    }
  }
}

QrLeastSquares::QrLeastSquares(Eigen::Index parameters, Eigen::Index block_rows)
    : p_(parameters),
      block_rows_(block_rows),
      work_(Eigen::MatrixXd::Zero(parameters + 1 + block_rows, parameters + 1)) {}

void QrLeastSquares::Add(const Eigen::Ref<const Eigen::MatrixXd>& phi,
                         const Eigen::Ref<const Eigen::VectorXd>& y) {
  const Eigen::Index m = p_ + 1;
  Eigen::Index done = 0;
  while (done < phi.rows()) {
    const Eigen::Index take = std::min(phi.rows() - done, block_rows_ - filled_);
    work_.block(m + filled_, 0, take, p_) = phi.middleRows(done, take);
    work_.block(m + filled_, p_, take, 1) = y.segment(done, take);
    filled_ += take;
    done += take;
    if (filled_ == block_rows_) Flush();
  }
  total_rows_ += phi.rows();
}

void QrLeastSquares::Flush() {
  if (filled_ == 0) return;
  const Eigen::Index m = p_ + 1;
  Eigen::Ref<Eigen::MatrixXd> stacked = work_.topRows(m + filled_);
  Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(stacked);
  // The factor R sits in the upper triangle of the top m rows; clear what lies below it.
  for (Eigen::Index j = 0; j < m; ++j) work_.col(j).segment(j + 1, m - 1 - j).setZero();
  filled_ = 0;
}

QrLeastSquares::Solution QrLeastSquares::Solve() {
  Flush();
  Solution s;
  s.rows = total_rows_;
  const Eigen::MatrixXd r = work_.topLeftCorner(p_, p_).triangularView<Eigen::Upper>();
  const Eigen::VectorXd z = work_.col(p_).head(p_);
  s.residual_sum_squares = work_(p_, p_) * work_(p_, p_);
  const double max_pivot = p_ > 0 ? r.diagonal().cwiseAbs().maxCoeff() : 0.0;
  for (Eigen::Index i = 0; i < p_; ++i) {
    if (!(std::abs(r(i, i)) > 1e-11 * max_pivot)) s.rank_deficient = true;
  }
  if (p_ == 0) {
    s.theta.resize(0);
    s.unscaled_covariance.resize(0, 0);
    return s;
  }
  if (!s.rank_deficient) {
    s.theta = r.triangularView<Eigen::Upper>().solve(z);
    const Eigen::MatrixXd rinv =
        r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p_, p_));
    s.unscaled_covariance = rinv * rinv.transpose();
  } else {
    // Minimum-norm solution; the covariance is then only a pseudo-inverse.
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(r);
    s.theta = cod.solve(z);
    const Eigen::MatrixXd pinv = cod.pseudoInverse();
    s.unscaled_covariance = pinv * pinv.transpose();
    s.residual_sum_squares += (r * s.theta - z).squaredNorm();
  }
  return s;
}

namespace {

struct SignalGroup {
  const double* signal = nullptr;
  std::vector<int> columns;  // indices into the column list; -1 is the target
  std::vector<int> lags;
};

// sum over tau in [a, b) of s1(tau) s2(tau + m), with s(negative index) = 0.
double EdgeSum(const double* s1, const double* s2, Eigen::Index a, Eigen::Index b,
               Eigen::Index m) {
  double acc = 0.0;
  for (Eigen::Index tau = std::max<Eigen::Index>({a, 0, -m}); tau < b; ++tau) {
    acc += s1[tau] * s2[tau + m];
  }
  return acc;
}

// Two doubles as one SIMD value (GCC and clang vector extension: SSE2 on the build's x86-64
// baseline, two scalar operations on a target without it).
using Pair = double __attribute__((vector_size(16)));

Pair LoadPair(const double* p) {
  Pair v;
  std::memcpy(&v, p, sizeof v);  // an unaligned load
  return v;
}

// One lagged dot product of the bulk sums: *out += sum_t a(t) b(t), b a signal shifted by the
// lag difference.
struct LaggedProduct {
  const double* b = nullptr;
  double* out = nullptr;
};

// K lagged dot products of one signal a over [t0, t0 + len) in one pass, so a is read once for
// all K, with two two-wide partial sums per product.
template <int K>
void LaggedDots(const double* a, const LaggedProduct* products, Eigen::Index t0, Eigen::Index len) {
  const double* __restrict x = a + t0;
  const double* b[K];
  for (int k = 0; k < K; ++k) b[k] = products[k].b + t0;
  Pair acc[K][2] = {};
  Eigen::Index t = 0;
  for (; t + 4 <= len; t += 4) {
    const Pair x0 = LoadPair(x + t);
    const Pair x1 = LoadPair(x + t + 2);
    for (int k = 0; k < K; ++k) {
      acc[k][0] += x0 * LoadPair(b[k] + t);
      acc[k][1] += x1 * LoadPair(b[k] + t + 2);
    }
  }
  for (int k = 0; k < K; ++k) {
    const Pair s = acc[k][0] + acc[k][1];
    double tail = 0.0;
    for (Eigen::Index r = t; r < len; ++r) tail += x[r] * b[k][r];
    *products[k].out += (s[0] + s[1]) + tail;
  }
}

// All the products of a, four at a time.
void LaggedDotsAll(const double* a, const std::vector<LaggedProduct>& products, Eigen::Index t0,
                   Eigen::Index len) {
  const int count = static_cast<int>(products.size());
  const LaggedProduct* p = products.data();
  int k = 0;
  for (; k + 4 <= count; k += 4) LaggedDots<4>(a, p + k, t0, len);
  switch (count - k) {
    case 3:
      LaggedDots<3>(a, p + k, t0, len);
      break;
    case 2:
      LaggedDots<2>(a, p + k, t0, len);
      break;
    case 1:
      LaggedDots<1>(a, p + k, t0, len);
      break;
    default:
      break;
  }
}

void DenseGram(const std::vector<LaggedColumn>& columns, const double* target,
               Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
               Eigen::VectorXd& cross) {
  constexpr Eigen::Index kRows = 256;
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  Eigen::MatrixXd block(kRows, p);
  for (Eigen::Index t = t_begin; t < t_end; t += kRows) {
    const Eigen::Index rows = std::min(kRows, t_end - t);
    FillLaggedBlock(columns, t, rows, block);
    const auto jb = block.topRows(rows);
    gram.noalias() += jb.transpose() * jb;
    cross.noalias() += jb.transpose() * Eigen::Map<const Eigen::VectorXd>(target + t, rows);
  }
}

}  // namespace

void LaggedGram(const std::vector<LaggedColumn>& columns, const double* target,
                Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
                Eigen::VectorXd& cross) {
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  gram.setZero(p, p);
  cross.setZero(p);
  int max_lag = 0;
  for (const auto& c : columns) max_lag = std::max(max_lag, c.lag);
  const Eigen::Index lo = std::max<Eigen::Index>(t_begin, max_lag);
  const Eigen::Index hi = t_end - max_lag;
  if (hi - lo < 64 * (max_lag + 1)) {
    DenseGram(columns, target, t_begin, t_end, gram, cross);
    return;
  }
  std::vector<SignalGroup> groups;
  for (int j = 0; j < static_cast<int>(p); ++j) {
    auto it = std::find_if(groups.begin(), groups.end(),
                           [&](const SignalGroup& g) { return g.signal == columns[j].signal; });
    if (it == groups.end()) {
      groups.push_back({columns[j].signal, {}, {}});
      it = groups.end() - 1;
    }
    it->columns.push_back(j);
    it->lags.push_back(columns[j].lag);
  }
  groups.push_back({target, {-1}, {0}});
  const int ng = static_cast<int>(groups.size());

  // Bulk sums B(gi, gj, m) = sum_{tau in [lo, hi)} s_i(tau) s_j(tau + m) for m = k - l,
  // k a lag of group gi and l of group gj (gi <= gj; the target is the last group).
  struct PairSums {
    int gi, gj;
    int m_min, m_max;
    std::vector<double> sums;
  };
  std::vector<PairSums> pairs;
  for (int gi = 0; gi < ng - 1; ++gi) {
    for (int gj = gi; gj < ng; ++gj) {
      const auto [kmin, kmax] = std::minmax_element(groups[gi].lags.begin(), groups[gi].lags.end());
      const auto [lmin, lmax] = std::minmax_element(groups[gj].lags.begin(), groups[gj].lags.end());
      PairSums ps{gi, gj, *kmin - *lmax, *kmax - *lmin, {}};
      if (gi == gj) ps.m_min = 0;  // self pairs are symmetric: order so that k >= l
      ps.sums.assign(static_cast<std::size_t>(ps.m_max - ps.m_min + 1), 0.0);
      pairs.push_back(std::move(ps));
    }
  }
  // Every bulk sum of signal gi in one pass per chunk (LaggedDots).
  std::vector<std::vector<LaggedProduct>> products(static_cast<std::size_t>(ng - 1));
  for (PairSums& ps : pairs) {
    for (int m = ps.m_min; m <= ps.m_max; ++m) {
      products[static_cast<std::size_t>(ps.gi)].push_back(
          {groups[ps.gj].signal + m, &ps.sums[static_cast<std::size_t>(m - ps.m_min)]});
    }
  }
  constexpr Eigen::Index kChunk = 2048;
  for (Eigen::Index b0 = lo; b0 < hi; b0 += kChunk) {
    const Eigen::Index len = std::min(kChunk, hi - b0);
    for (int gi = 0; gi < ng - 1; ++gi) {
      LaggedDotsAll(groups[gi].signal, products[static_cast<std::size_t>(gi)], b0, len);
    }
  }
  // Entries: bulk sum plus the edges [t_begin - k, lo) and [hi, t_end - k) of tau = t - k.
  auto entry = [&](const PairSums& ps, int k, int l) {
    const Eigen::Index m = k - l;
    const double* s1 = groups[ps.gi].signal;
    const double* s2 = groups[ps.gj].signal;
    return ps.sums[m - ps.m_min] + EdgeSum(s1, s2, t_begin - k, lo, m) +
           EdgeSum(s1, s2, hi, t_end - k, m);
  };
  for (const PairSums& ps : pairs) {
    const SignalGroup& g1 = groups[ps.gi];
    const SignalGroup& g2 = groups[ps.gj];
    for (std::size_t a = 0; a < g1.columns.size(); ++a) {
      for (std::size_t b = 0; b < g2.columns.size(); ++b) {
        const int c1 = g1.columns[a];
        const int c2 = g2.columns[b];
        int k = g1.lags[a];
        int l = g2.lags[b];
        if (c2 < 0) {
          cross(c1) = columns[c1].scale * entry(ps, k, 0);
          continue;
        }
        if (ps.gi == ps.gj && k < l) continue;  // the (l, k) ordering covers it
        const double v = columns[c1].scale * columns[c2].scale * entry(ps, k, l);
        gram(c1, c2) = v;
        gram(c2, c1) = v;
      }
    }
  }
}

QrLeastSquares::Solution LaggedLeastSquares(const std::vector<LaggedColumn>& columns,
                                            const double* y, Eigen::Index t_begin,
                                            Eigen::Index t_end) {
  constexpr Eigen::Index kBlock = 1024;
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  QrLeastSquares ls(p, kBlock);
  Eigen::MatrixXd block(kBlock, std::max<Eigen::Index>(p, 1));
  for (Eigen::Index t = t_begin; t < t_end; t += kBlock) {
    const Eigen::Index rows = std::min(kBlock, t_end - t);
    FillLaggedBlock(columns, t, rows, block);
    ls.Add(block.topLeftCorner(rows, p), Eigen::Map<const Eigen::VectorXd>(y + t, rows));
  }
  return ls.Solve();
}

Eigen::VectorXd StartLeastSquares(const std::vector<LaggedColumn>& columns, const double* y,
                                  Eigen::Index t_begin, Eigen::Index t_end) {
  Eigen::MatrixXd gram;
  Eigen::VectorXd cross;
  LaggedGram(columns, y, t_begin, t_end, gram, cross);
  const Eigen::LLT<Eigen::MatrixXd> llt(gram);
  if (llt.info() == Eigen::Success && llt.rcond() > 1e-10) {
    Eigen::VectorXd theta = llt.solve(cross);
    if (theta.allFinite()) return theta;
  }
  return LaggedLeastSquares(columns, y, t_begin, t_end).theta;
}

}  // namespace rigloop::core
