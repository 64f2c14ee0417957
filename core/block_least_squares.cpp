#include "core/block_least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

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

// sum over tau in [a, b) of s1(tau) s2(tau + m), with s(negative index) = 0; s[i] holds sample
// origin + i.
double EdgeSum(const double* s1, const double* s2, Eigen::Index a, Eigen::Index b,
               Eigen::Index m, Eigen::Index origin = 0) {
  double acc = 0.0;
  for (Eigen::Index tau = std::max<Eigen::Index>({a, 0, -m}); tau < b; ++tau) {
    acc += s1[tau - origin] * s2[tau + m - origin];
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

#if defined(__x86_64__) || defined(__i386__)
#define RIGLOOP_LAGGED_DOTS_AVX 1
// Four doubles as one AVX value, only inside functions compiled for AVX (below).
using Quad = double __attribute__((vector_size(32)));

// LaggedDots on a processor with AVX (checked at run time: the build's baseline is SSE2), the
// same sums bit for bit: lanes 0-1 of each product's one four-wide sum are LaggedDots' first
// two-wide sum (samples t, t+1 of every 4) and lanes 2-3 its second (t+2, t+3), reduced at the
// end in its order, (l0 + l2) + (l1 + l3). AVX alone has no FMA, so every x * b + acc stays a
// rounded product and a rounded sum. Half the loads, multiplications and additions.
template <int K>
__attribute__((target("avx"))) void LaggedDotsAvx(const double* a, const LaggedProduct* products,
                                                   Eigen::Index t0, Eigen::Index len) {
  const double* __restrict x = a + t0;
  const double* b[K];
  for (int k = 0; k < K; ++k) b[k] = products[k].b + t0;
  Quad acc[K] = {};
  Eigen::Index t = 0;
  for (; t + 4 <= len; t += 4) {
    Quad x4;
    std::memcpy(&x4, x + t, sizeof x4);  // unaligned loads
    for (int k = 0; k < K; ++k) {
      Quad b4;
      std::memcpy(&b4, b[k] + t, sizeof b4);
      acc[k] += x4 * b4;
    }
  }
  for (int k = 0; k < K; ++k) {
    const double s0 = acc[k][0] + acc[k][2];
    const double s1 = acc[k][1] + acc[k][3];
    double tail = 0.0;
    for (Eigen::Index r = t; r < len; ++r) tail += x[r] * b[k][r];
    *products[k].out += (s0 + s1) + tail;
  }
}

bool HasAvx() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx") != 0;
  }();
  return has;
}
#endif

// All the products of a, four at a time (Dots<K>(a, products, t0, len) runs K of them).
template <template <int> class Dots>
void LaggedDotsAllWith(const double* a, const std::vector<LaggedProduct>& products,
                       Eigen::Index t0, Eigen::Index len) {
  const int count = static_cast<int>(products.size());
  const LaggedProduct* p = products.data();
  int k = 0;
  for (; k + 4 <= count; k += 4) Dots<4>::Run(a, p + k, t0, len);
  switch (count - k) {
    case 3:
      Dots<3>::Run(a, p + k, t0, len);
      break;
    case 2:
      Dots<2>::Run(a, p + k, t0, len);
      break;
    case 1:
      Dots<1>::Run(a, p + k, t0, len);
      break;
    default:
      break;
  }
}

template <int K>
struct Sse2Dots {
  static void Run(const double* a, const LaggedProduct* p, Eigen::Index t0, Eigen::Index len) {
    LaggedDots<K>(a, p, t0, len);
  }
};

#ifdef RIGLOOP_LAGGED_DOTS_AVX
template <int K>
struct AvxDots {
  static void Run(const double* a, const LaggedProduct* p, Eigen::Index t0, Eigen::Index len) {
    LaggedDotsAvx<K>(a, p, t0, len);
  }
};
#endif

void LaggedDotsAll(const double* a, const std::vector<LaggedProduct>& products, Eigen::Index t0,
                   Eigen::Index len) {
#ifdef RIGLOOP_LAGGED_DOTS_AVX
  if (HasAvx()) {
    LaggedDotsAllWith<AvxDots>(a, products, t0, len);
    return;
  }
#endif
  LaggedDotsAllWith<Sse2Dots>(a, products, t0, len);
}

void DenseGram(const std::vector<LaggedColumn>& columns, const double* target,
               Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
               Eigen::VectorXd& cross, const StopFlag* stop) {
  constexpr Eigen::Index kRows = 256;
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  Eigen::MatrixXd block(kRows, p);
  for (Eigen::Index t = t_begin; t < t_end; t += kRows) {
    ThrowIfStopped(stop);
    const Eigen::Index rows = std::min(kRows, t_end - t);
    FillLaggedBlock(columns, t, rows, block);
    const auto jb = block.topRows(rows);
    gram.noalias() += jb.transpose() * jb;
    cross.noalias() += jb.transpose() * Eigen::Map<const Eigen::VectorXd>(target + t, rows);
  }
}

}  // namespace

// The bulk and edge sums of LaggedGram, planned once for a column list: columns grouped by their
// signal (key), one bulk sum B(gi, gj, m) = sum_{tau in [lo, hi)} s_i(tau) s_j(tau + m) per
// group pair gi <= gj and lag difference m = k - l (k a lag of gi, l of gj; the target is the
// last group), over chunks of kChunk samples from lo.
struct GramPlan {
  static constexpr Eigen::Index kChunk = 2048;
  struct Group {
    int key = 0;
    std::vector<int> columns;  // indices into the column list; -1 is the target
    std::vector<int> lags;
  };
  struct PairSums {
    int gi, gj;
    int m_min, m_max;
    std::vector<double> sums;
  };
  std::vector<Group> groups;
  std::vector<PairSums> pairs;
  std::vector<double> scales;
  int max_lag = 0;
  Eigen::Index t_begin = 0, t_end = 0, lo = 0, hi = 0;
  bool dense = false;  // too short for the bulk sums: DenseGram
  std::vector<LaggedProduct> scratch;  // the products of one signal in AddChunk

  // keys[j], lags[j], scales[j] of column j; the target is its own group.
  GramPlan(const std::vector<int>& keys, const std::vector<int>& lags, std::vector<double> scale,
           int target_key, Eigen::Index begin, Eigen::Index end)
      : scales(std::move(scale)), t_begin(begin), t_end(end) {
    for (int lag : lags) max_lag = std::max(max_lag, lag);
    lo = std::max<Eigen::Index>(t_begin, max_lag);
    hi = t_end - max_lag;
    dense = hi - lo < 64 * (max_lag + 1);
    if (dense) return;
    for (int j = 0; j < static_cast<int>(keys.size()); ++j) {
      auto it = std::find_if(groups.begin(), groups.end(),
                             [&](const Group& g) { return g.key == keys[j]; });
      if (it == groups.end()) {
        groups.push_back({keys[j], {}, {}});
        it = groups.end() - 1;
      }
      it->columns.push_back(j);
      it->lags.push_back(lags[j]);
    }
    groups.push_back({target_key, {-1}, {0}});
    const int ng = static_cast<int>(groups.size());
    for (int gi = 0; gi < ng - 1; ++gi) {
      for (int gj = gi; gj < ng; ++gj) {
        const auto k = std::minmax_element(groups[gi].lags.begin(), groups[gi].lags.end());
        const auto l = std::minmax_element(groups[gj].lags.begin(), groups[gj].lags.end());
        PairSums ps{gi, gj, *k.first - *l.second, *k.second - *l.first, {}};
        if (gi == gj) ps.m_min = 0;  // self pairs are symmetric: order so that k >= l
        ps.sums.assign(static_cast<std::size_t>(ps.m_max - ps.m_min + 1), 0.0);
        pairs.push_back(std::move(ps));
      }
    }
  }

  Eigen::Index chunks() const { return (hi - lo + kChunk - 1) / kChunk; }

  // The bulk sums of chunk c; signal(key) points at sample `origin` of that group's signal,
  // readable on [lo + kChunk c - max_lag, chunk end + max_lag).
  template <typename SignalOf>
  void AddChunk(Eigen::Index c, Eigen::Index origin, const SignalOf& signal) {
    const Eigen::Index b0 = lo + kChunk * c;
    const Eigen::Index len = std::min(kChunk, hi - b0);
    const int ng = static_cast<int>(groups.size());
    for (int gi = 0; gi < ng - 1; ++gi) {
      scratch.clear();
      const double* a = signal(groups[gi].key) + (b0 - origin);
      for (PairSums& ps : pairs) {
        if (ps.gi != gi) continue;
        const double* b = signal(groups[ps.gj].key) + (b0 - origin);
        for (int m = ps.m_min; m <= ps.m_max; ++m) {
          scratch.push_back({b + m, &ps.sums[static_cast<std::size_t>(m - ps.m_min)]});
        }
      }
      LaggedDotsAll(a, scratch, 0, len);
    }
  }

  // Entries: bulk sum plus the edges [t_begin - k, lo) and [hi, t_end - k) of tau = t - k, from
  // head(key) (samples from 0) and tail(key) (samples from tail_origin).
  template <typename HeadOf, typename TailOf>
  void Finish(const HeadOf& head, const TailOf& tail, Eigen::Index tail_origin,
              Eigen::MatrixXd& gram, Eigen::VectorXd& cross) const {
    auto entry = [&](const PairSums& ps, int k, int l) {
      const Eigen::Index m = k - l;
      const int key1 = groups[ps.gi].key;
      const int key2 = groups[ps.gj].key;
      return ps.sums[m - ps.m_min] + EdgeSum(head(key1), head(key2), t_begin - k, lo, m) +
             EdgeSum(tail(key1), tail(key2), hi, t_end - k, m, tail_origin);
    };
    for (const PairSums& ps : pairs) {
      const Group& g1 = groups[ps.gi];
      const Group& g2 = groups[ps.gj];
      for (std::size_t a = 0; a < g1.columns.size(); ++a) {
        for (std::size_t b = 0; b < g2.columns.size(); ++b) {
          const int c1 = g1.columns[a];
          const int c2 = g2.columns[b];
          const int k = g1.lags[a];
          const int l = g2.lags[b];
          if (c2 < 0) {
            cross(c1) = scales[c1] * entry(ps, k, 0);
            continue;
          }
          if (ps.gi == ps.gj && k < l) continue;  // the (l, k) ordering covers it
          const double v = scales[c1] * scales[c2] * entry(ps, k, l);
          gram(c1, c2) = v;
          gram(c2, c1) = v;
        }
      }
    }
  }
};

void LaggedGram(const std::vector<LaggedColumn>& columns, const double* target,
                Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
                Eigen::VectorXd& cross, const StopFlag* stop) {
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  gram.setZero(p, p);
  cross.setZero(p);
  // Columns sharing a signal pointer share a key: the signal's index in `signals`.
  std::vector<const double*> signals;
  std::vector<int> keys, lags;
  std::vector<double> scales;
  for (const LaggedColumn& c : columns) {
    const auto it = std::find(signals.begin(), signals.end(), c.signal);
    keys.push_back(static_cast<int>(it - signals.begin()));
    if (it == signals.end()) signals.push_back(c.signal);
    lags.push_back(c.lag);
    scales.push_back(c.scale);
  }
  const int target_key = static_cast<int>(signals.size());
  signals.push_back(target);
  GramPlan plan(keys, lags, std::move(scales), target_key, t_begin, t_end);
  if (plan.dense) {
    DenseGram(columns, target, t_begin, t_end, gram, cross, stop);
    return;
  }
  // Every bulk sum of one signal in one pass per chunk (LaggedDots).
  const auto signal = [&](int key) { return signals[static_cast<std::size_t>(key)]; };
  for (Eigen::Index c = 0; c < plan.chunks(); ++c) {
    ThrowIfStopped(stop);
    plan.AddChunk(c, 0, signal);
  }
  plan.Finish(signal, signal, 0, gram, cross);
}

StreamedLaggedGram::StreamedLaggedGram(const std::vector<StreamColumn>& columns, int signals,
                                       int target, Eigen::Index t_begin, Eigen::Index t_end,
                                       const StopFlag* stop)
    : columns_(columns), target_(target), t_begin_(t_begin), t_end_(t_end), stop_(stop) {
  std::vector<int> keys, lags;
  std::vector<double> scales;
  for (const StreamColumn& c : columns) {
    keys.push_back(c.signal);
    lags.push_back(c.lag);
    scales.push_back(c.scale);
    max_lag_ = std::max(max_lag_, c.lag);
  }
  plan_ = std::make_unique<GramPlan>(keys, lags, std::move(scales), target, t_begin, t_end);
  history_ = 2 * static_cast<Eigen::Index>(max_lag_);
  used_.assign(static_cast<std::size_t>(signals), false);
  for (const StreamColumn& c : columns) used_[static_cast<std::size_t>(c.signal)] = true;
  used_[static_cast<std::size_t>(target)] = true;
  // One piece when the plan has at most one bulk chunk (or none: DenseGram): the signals are
  // then short and held whole.
  if (plan_->dense || plan_->chunks() <= 1) {
    begins_ = {0, t_end};
  } else {
    begins_.push_back(0);
    for (Eigen::Index c = 1; c < plan_->chunks(); ++c) {
      begins_.push_back(plan_->lo + max_lag_ + GramPlan::kChunk * c);
    }
    begins_.push_back(t_end);
  }
}

StreamedLaggedGram::~StreamedLaggedGram() = default;

Eigen::Index StreamedLaggedGram::longest_piece() const {
  Eigen::Index longest = 0;
  for (std::size_t c = 0; c + 1 < begins_.size(); ++c) {
    longest = std::max(longest, begins_[c + 1] - begins_[c]);
  }
  return longest;
}

void StreamedLaggedGram::Add(int c, const std::vector<const double*>& at) {
  ThrowIfStopped(stop_);
  const Eigen::Index begin = begins_[static_cast<std::size_t>(c)];
  const Eigen::Index end = begins_[static_cast<std::size_t>(c) + 1];
  const int last = pieces() - 1;
  if (pieces() == 1) {
    std::vector<LaggedColumn> cols;
    for (const StreamColumn& col : columns_) {
      cols.push_back({at[static_cast<std::size_t>(col.signal)], col.lag, col.scale});
    }
    LaggedGram(cols, at[static_cast<std::size_t>(target_)], t_begin_, t_end_, gram_, cross_, stop_);
    return;
  }
  const auto signal = [&](int key) { return at[static_cast<std::size_t>(key)]; };
  plan_->AddChunk(c, begin, signal);
  const std::size_t ns = used_.size();
  if (c == 0) {
    // The first edge reads samples [0, lo + max_lag).
    head_.assign(ns, {});
    const Eigen::Index keep = std::min(plan_->lo + max_lag_, end);
    for (std::size_t s = 0; s < ns; ++s) {
      if (used_[s]) head_[s].assign(at[s], at[s] + keep);
    }
  }
  if (c == last) {
    // The second edge reads samples [t_end - 2 max_lag, t_end).
    tail_.assign(ns, {});
    tail_origin_ = std::max<Eigen::Index>(0, t_end_ - history_);
    for (std::size_t s = 0; s < ns; ++s) {
      if (used_[s]) tail_[s].assign(at[s] + (tail_origin_ - begin), at[s] + (end - begin));
    }
  }
}

void StreamedLaggedGram::Finish(Eigen::MatrixXd& gram, Eigen::VectorXd& cross) {
  if (pieces() == 1) {
    gram = gram_;
    cross = cross_;
    return;
  }
  const Eigen::Index p = static_cast<Eigen::Index>(columns_.size());
  gram.setZero(p, p);
  cross.setZero(p);
  const auto head = [&](int key) { return head_[static_cast<std::size_t>(key)].data(); };
  const auto tail = [&](int key) { return tail_[static_cast<std::size_t>(key)].data(); };
  plan_->Finish(head, tail, tail_origin_, gram, cross);
  for (GramPlan::PairSums& ps : plan_->pairs) std::fill(ps.sums.begin(), ps.sums.end(), 0.0);
}

PieceWindows::PieceWindows(int signals, Eigen::Index history, Eigen::Index longest_piece)
    : history_(history),
      size_(history + longest_piece),
      buffers_(static_cast<std::size_t>(signals)),
      whole_(static_cast<std::size_t>(signals), nullptr),
      at_(static_cast<std::size_t>(signals), nullptr),
      read_(static_cast<std::size_t>(signals), nullptr) {}

void PieceWindows::Allocate(int s) {
  auto& b = buffers_[static_cast<std::size_t>(s)];
  b.assign(static_cast<std::size_t>(size_), 0.0);
  at_[static_cast<std::size_t>(s)] = b.data() + history_;
  read_[static_cast<std::size_t>(s)] = b.data() + history_;
}

void PieceWindows::SetWhole(int s, const double* whole) {
  whole_[static_cast<std::size_t>(s)] = whole;
}

void PieceWindows::Begin(Eigen::Index t0) {
  for (std::size_t s = 0; s < whole_.size(); ++s) {
    if (whole_[s] != nullptr) read_[s] = whole_[s] + t0;
  }
}

void PieceWindows::Shift(Eigen::Index len) {
  for (std::size_t s = 0; s < buffers_.size(); ++s) {
    if (buffers_[s].empty()) continue;
    double* p = at_[s];
    std::copy(p + len - history_, p + len, p - history_);
  }
}

QrLeastSquares::Solution LaggedLeastSquares(const std::vector<LaggedColumn>& columns,
                                            const double* y, Eigen::Index t_begin,
                                            Eigen::Index t_end, const StopFlag* stop) {
  constexpr Eigen::Index kBlock = 1024;
  const Eigen::Index p = static_cast<Eigen::Index>(columns.size());
  QrLeastSquares ls(p, kBlock);
  Eigen::MatrixXd block(kBlock, std::max<Eigen::Index>(p, 1));
  for (Eigen::Index t = t_begin; t < t_end; t += kBlock) {
    ThrowIfStopped(stop);
    const Eigen::Index rows = std::min(kBlock, t_end - t);
    FillLaggedBlock(columns, t, rows, block);
    ls.Add(block.topLeftCorner(rows, p), Eigen::Map<const Eigen::VectorXd>(y + t, rows));
  }
  return ls.Solve();
}

Eigen::VectorXd StartLeastSquares(const std::vector<LaggedColumn>& columns, const double* y,
                                  Eigen::Index t_begin, Eigen::Index t_end,
                                  const StopFlag* stop) {
  Eigen::MatrixXd gram;
  Eigen::VectorXd cross;
  LaggedGram(columns, y, t_begin, t_end, gram, cross, stop);
  const Eigen::LLT<Eigen::MatrixXd> llt(gram);
  if (llt.info() == Eigen::Success && llt.rcond() > 1e-10) {
    Eigen::VectorXd theta = llt.solve(cross);
    if (theta.allFinite()) return theta;
  }
  ThrowIfStopped(stop);
  return LaggedLeastSquares(columns, y, t_begin, t_end, stop).theta;
}

}  // namespace rigloop::core
