#include "core/polynomial_filter.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Eigenvalues>

namespace rigloop::core {

namespace {

constexpr Eigen::Index kFilterBlock = 512;

// One sample of the autoregressive part, K >= 1: s -= c[k] r[k - 1] for k = K down to 1 (so
// c[1] r[0], the only term on the critical path from one sample to the next, last), then the
// history r (r[0] the previous output) shifts and r[0] = s. Every loop of this file that runs the
// recursion takes it from here, so their arithmetic is the same bit for bit.
template <int K>
[[gnu::always_inline]] inline void RecursionStep(const double* c, double* r, double& s) {
  for (int k = K - 1; k >= 1; --k) s -= c[k + 1] * r[k];
  s -= c[1] * r[0];
  for (int k = K - 1; k >= 1; --k) r[k] = r[k - 1];
  r[0] = s;
}

// y[t] -= sum_{k=1..K} a[k] y[t-k] for t in [t0, t1), history h (h[0] = y[t0-1], ...) carried
// in registers. The a[1] y[t-1] term is subtracted last: it is the only one on the critical
// path from one sample to the next.
template <int K>
void Recursion(const double* a, double* y, Eigen::Index t0, Eigen::Index t1, double* h) {
  double r[K > 0 ? K : 1];
  double c[K + 1];
  for (int k = 0; k < K; ++k) r[k] = h[k];
  for (int k = 1; k <= K; ++k) c[k] = a[k];
  for (Eigen::Index t = t0; t < t1; ++t) {
    double s = y[t];
    if constexpr (K > 0) RecursionStep<K>(c, r, s);
    y[t] = s;
  }
  for (int k = 0; k < K; ++k) h[k] = r[k];
}

// Recursion on two signals with the same coefficients, interleaved: the arithmetic of each is
// that of Recursion<K> (bit for bit), and each one's chain from sample to sample runs while the
// other's waits on its latency.
template <int K>
void Recursion2(const double* a, double* y1, double* y2, Eigen::Index t0, Eigen::Index t1,
                double* h1, double* h2) {
  double r1[K > 0 ? K : 1];
  double r2[K > 0 ? K : 1];
  double c[K + 1];
  for (int k = 0; k < K; ++k) {
    r1[k] = h1[k];
    r2[k] = h2[k];
  }
  for (int k = 1; k <= K; ++k) c[k] = a[k];
  for (Eigen::Index t = t0; t < t1; ++t) {
    double s1 = y1[t];
    double s2 = y2[t];
    if constexpr (K > 0) {
      RecursionStep<K>(c, r1, s1);
      RecursionStep<K>(c, r2, s2);
    }
    y1[t] = s1;
    y2[t] = s2;
  }
  for (int k = 0; k < K; ++k) {
    h1[k] = r1[k];
    h2[k] = r2[k];
  }
}

void RecursionAny(const double* a, int na, double* y, Eigen::Index t0, Eigen::Index t1,
                  double* h) {
  for (Eigen::Index t = t0; t < t1; ++t) {
    double s = y[t];
    for (int k = na; k >= 1; --k) s -= a[k] * h[k - 1];
    for (int k = na - 1; k >= 1; --k) h[k] = h[k - 1];
    h[0] = s;
    y[t] = s;
  }
}

// Moving-average part on [j0, j1), tap by tap: y[j] = sum_k nb[k] x[j - delay - k], where
// x[-1], .., x[-avail] exist and earlier inputs count as 0 (before t = 0): their terms are left
// out (vectorisable).
void MovingAverageTaps(const double* nb, int num_len, int delay, const double* __restrict x,
                       Eigen::Index avail, double* __restrict y, Eigen::Index j0, Eigen::Index j1) {
  if (num_len == 0) {
    for (Eigen::Index j = j0; j < j1; ++j) y[j] = 0.0;
    return;
  }
  // First tap assigns (no separate zeroing pass).
  const Eigen::Index first = std::min(j1, std::max<Eigen::Index>(j0, delay - avail));
  for (Eigen::Index j = j0; j < first; ++j) y[j] = 0.0;
  const double c = nb[0];
  for (Eigen::Index j = first; j < j1; ++j) y[j] = c * x[j - delay];
  for (int k = 1; k < num_len; ++k) {
    const double ck = nb[k];
    const Eigen::Index shift_k = delay + k;
    const Eigen::Index first_k = std::max<Eigen::Index>(j0, shift_k - avail);
    for (Eigen::Index j = first_k; j < j1; ++j) y[j] += ck * x[j - shift_k];
  }
}

// The same where every tap reads an existing input (j - delay - L + 1 >= -avail), all L taps in
// one pass: the sum is formed in the order of the tap-by-tap loop (tap 0, then + tap 1, ...),
// so the result is the same bit for bit, with one store per sample instead of one per tap.
template <int L>
void MovingAverageFused(const double* nb, int delay, const double* __restrict x,
                        double* __restrict y, Eigen::Index j0, Eigen::Index j1) {
  double c[L];
  for (int k = 0; k < L; ++k) c[k] = nb[k];
  for (Eigen::Index j = j0; j < j1; ++j) {
    const Eigen::Index i = j - delay;
    double s = c[0] * x[i];
    for (int k = 1; k < L; ++k) s += c[k] * x[i - k];
    y[j] = s;
  }
}

void MovingAverage(const double* nb, int num_len, int delay, const double* x, Eigen::Index avail,
                   double* y, Eigen::Index j0, Eigen::Index j1) {
  if (num_len == 1 && nb[0] == 1.0 && delay == 0) {  // 1 * x is x
    std::copy(x + j0, x + j1, y + j0);
    return;
  }
  const Eigen::Index inside =
      std::min(j1, std::max<Eigen::Index>(j0, delay + num_len - 1 - avail));
  if (num_len == 0 || num_len > 8) {
    MovingAverageTaps(nb, num_len, delay, x, avail, y, j0, j1);
    return;
  }
  if (j0 < inside) MovingAverageTaps(nb, num_len, delay, x, avail, y, j0, inside);
  switch (num_len) {
    case 1:
      MovingAverageFused<1>(nb, delay, x, y, inside, j1);
      break;
    case 2:
      MovingAverageFused<2>(nb, delay, x, y, inside, j1);
      break;
    case 3:
      MovingAverageFused<3>(nb, delay, x, y, inside, j1);
      break;
    case 4:
      MovingAverageFused<4>(nb, delay, x, y, inside, j1);
      break;
    case 5:
      MovingAverageFused<5>(nb, delay, x, y, inside, j1);
      break;
    case 6:
      MovingAverageFused<6>(nb, delay, x, y, inside, j1);
      break;
    case 7:
      MovingAverageFused<7>(nb, delay, x, y, inside, j1);
      break;
    default:
      MovingAverageFused<8>(nb, delay, x, y, inside, j1);
      break;
  }
}

// The autoregressive part on y[t0, t1) with the history h, the order's specialisation.
void RecursionOf(const double* da, int na, double* y, Eigen::Index t0, Eigen::Index t1,
                 double* h) {
  switch (na) {
    case 0:
      break;
    case 1:
      Recursion<1>(da, y, t0, t1, h);
      break;
    case 2:
      Recursion<2>(da, y, t0, t1, h);
      break;
    case 3:
      Recursion<3>(da, y, t0, t1, h);
      break;
    case 4:
      Recursion<4>(da, y, t0, t1, h);
      break;
    case 5:
      Recursion<5>(da, y, t0, t1, h);
      break;
    case 6:
      Recursion<6>(da, y, t0, t1, h);
      break;
    case 7:
      Recursion<7>(da, y, t0, t1, h);
      break;
    case 8:
      Recursion<8>(da, y, t0, t1, h);
      break;
    case 9:
      Recursion<9>(da, y, t0, t1, h);
      break;
    case 10:
      Recursion<10>(da, y, t0, t1, h);
      break;
    default:
      RecursionAny(da, na, y, t0, t1, h);
  }
}

void Recursion2Of(const double* da, int na, double* y1, double* y2, Eigen::Index t0,
                  Eigen::Index t1, double* h1, double* h2) {
  switch (na) {
    case 0:
      break;
    case 1:
      Recursion2<1>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 2:
      Recursion2<2>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 3:
      Recursion2<3>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 4:
      Recursion2<4>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 5:
      Recursion2<5>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 6:
      Recursion2<6>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 7:
      Recursion2<7>(da, y1, y2, t0, t1, h1, h2);
      break;
    case 8:
      Recursion2<8>(da, y1, y2, t0, t1, h1, h2);
      break;
    default:
      RecursionAny(da, na, y1, t0, t1, h1);
      RecursionAny(da, na, y2, t0, t1, h2);
  }
}

// The moving-average and autoregressive parts in one pass over y[t0, t1), where every tap
// reads an existing input: per sample the arithmetic of MovingAverageFused (tap 0, then + tap 1,
// ...) and then of Recursion<K> on its result, bit for bit, but the taps' products and sums,
// which do not depend on the previous output, run while the recursion's chain from y[t-1] to
// y[t] waits on its latency (and y is written once). 1 <= num_len <= kMaxFusedTaps.
constexpr int kMaxFusedTaps = 8;

template <int K>
void FilterFused(const double* nb, int num_len, int delay, const double* __restrict x,
                 const double* a, double* __restrict y, Eigen::Index t0, Eigen::Index t1,
                 double* h) {
  double b[kMaxFusedTaps];
  double r[K];
  double c[K + 1];
  for (int k = 0; k < num_len; ++k) b[k] = nb[k];
  for (int k = 0; k < K; ++k) r[k] = h[k];
  for (int k = 1; k <= K; ++k) c[k] = a[k];
  for (Eigen::Index t = t0; t < t1; ++t) {
    const double* xi = x + (t - delay);
    double s = b[0] * xi[0];
    for (int k = 1; k < num_len; ++k) s += b[k] * xi[-k];
    RecursionStep<K>(c, r, s);
    y[t] = s;
  }
  for (int k = 0; k < K; ++k) h[k] = r[k];
}

// FilterFused on two signals with the same filter, interleaved as Recursion2.
template <int K>
void FilterFused2(const double* nb, int num_len, int delay, const double* __restrict x1,
                  const double* __restrict x2, const double* a, double* __restrict y1,
                  double* __restrict y2, Eigen::Index t0, Eigen::Index t1, double* h1,
                  double* h2) {
  double b[kMaxFusedTaps];
  double r1[K];
  double r2[K];
  double c[K + 1];
  for (int k = 0; k < num_len; ++k) b[k] = nb[k];
  for (int k = 0; k < K; ++k) {
    r1[k] = h1[k];
    r2[k] = h2[k];
  }
  for (int k = 1; k <= K; ++k) c[k] = a[k];
  for (Eigen::Index t = t0; t < t1; ++t) {
    const double* xi1 = x1 + (t - delay);
    const double* xi2 = x2 + (t - delay);
    double s1 = b[0] * xi1[0];
    double s2 = b[0] * xi2[0];
    for (int k = 1; k < num_len; ++k) {
      s1 += b[k] * xi1[-k];
      s2 += b[k] * xi2[-k];
    }
    RecursionStep<K>(c, r1, s1);
    RecursionStep<K>(c, r2, s2);
    y1[t] = s1;
    y2[t] = s2;
  }
  for (int k = 0; k < K; ++k) {
    h1[k] = r1[k];
    h2[k] = r2[k];
  }
}

// The fused pass for denominators of order 1 .. kMaxFusedOrder (a pair: 1 .. 3); false
// (nothing done) otherwise.
constexpr int kMaxFusedOrder = 6;

bool FilterFusedOf(const double* nb, int num_len, int delay, const double* x, const double* da,
                   int na, double* y, Eigen::Index t0, Eigen::Index t1, double* h) {
  switch (na) {
    case 1:
      FilterFused<1>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    case 2:
      FilterFused<2>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    case 3:
      FilterFused<3>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    case 4:
      FilterFused<4>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    case 5:
      FilterFused<5>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    case 6:
      FilterFused<6>(nb, num_len, delay, x, da, y, t0, t1, h);
      return true;
    default:
      return false;
  }
}

bool FilterFused2Of(const double* nb, int num_len, int delay, const double* x1, const double* x2,
                    const double* da, int na, double* y1, double* y2, Eigen::Index t0,
                    Eigen::Index t1, double* h1, double* h2) {
  switch (na) {
    case 1:
      FilterFused2<1>(nb, num_len, delay, x1, x2, da, y1, y2, t0, t1, h1, h2);
      return true;
    case 2:
      FilterFused2<2>(nb, num_len, delay, x1, x2, da, y1, y2, t0, t1, h1, h2);
      return true;
    case 3:
      FilterFused2<3>(nb, num_len, delay, x1, x2, da, y1, y2, t0, t1, h1, h2);
      return true;
    default:
      return false;
  }
}

// The first output of [0, len) whose taps all read existing inputs (x[-available] is the
// earliest), or len if there is none.
Eigen::Index FirstInside(int num_len, int delay, Eigen::Index available, Eigen::Index len) {
  return std::min(len, std::max<Eigen::Index>(0, delay + num_len - 1 - available));
}

}  // namespace

FilterStream::FilterStream(const double* num, int num_len, const double* den, int den_len,
                           int delay)
    : num_len_(num_len),
      na_(den_len - 1),
      delay_(delay),
      nb_(static_cast<std::size_t>(std::max(num_len, 1))),
      da_(static_cast<std::size_t>(den_len)),
      history_(static_cast<std::size_t>(2 * std::max(den_len - 1, 1)), 0.0) {
  // The coefficients normalised to a monic denominator once, so the inner loops have no
  // division.
  const double d0 = den[0];
  for (int k = 0; k < num_len; ++k) nb_[k] = num[k] / d0;
  for (int k = 1; k <= na_; ++k) da_[k] = den[k] / d0;
}

bool FilterStream::Fusable(bool pair) const {
  if (num_len_ < 1 || na_ < 1) return false;
  // Two fused recursions run out of arithmetic units before latency beyond order 3 or taps +
  // order 5 (2e4 samples, scalar taps against the separate two-wide moving average: 1 tap and
  // order 3 35-37 against 38 us, 3 taps and order 2 37-38 against 47 us, but 1 and 4 40-45
  // against 39 us, 3 and 3 47-49 against 48 us, 3 and 4 59 against 47 us; docs/performance.md,
  // fourth pass).
  if (pair) return na_ <= 3 && num_len_ + na_ <= 5;
  return num_len_ <= kMaxFusedTaps && na_ <= kMaxFusedOrder;
}

void FilterStream::Run(const double* x, Eigen::Index available, double* y, Eigen::Index len) {
  double* h = history_.data();
  // Samples whose taps reach before the kept inputs in blocks (moving average, then the
  // recursion on the block while it is in cache), the rest fused.
  const Eigen::Index fused = Fusable(false) ? FirstInside(num_len_, delay_, available, len) : len;
  for (Eigen::Index j0 = 0; j0 < fused; j0 += kFilterBlock) {
    const Eigen::Index j1 = std::min(fused, j0 + kFilterBlock);
    MovingAverage(nb_.data(), num_len_, delay_, x, available, y, j0, j1);
    RecursionOf(da_.data(), na_, y, j0, j1, h);
  }
  if (fused < len) {
    const bool done =
        FilterFusedOf(nb_.data(), num_len_, delay_, x, da_.data(), na_, y, fused, len, h);
    assert(done);  // Fusable(false) admits only orders it has
    (void)done;
  }
}

void FilterStream::Run2(const double* x1, Eigen::Index available1, double* y1, const double* x2,
                        Eigen::Index available2, double* y2, Eigen::Index len) {
  double* h1 = history_.data();
  double* h2 = history_.data() + std::max(na_, 1);
  const Eigen::Index fused =
      Fusable(true) ? std::max(FirstInside(num_len_, delay_, available1, len),
                           FirstInside(num_len_, delay_, available2, len))
                : len;
  for (Eigen::Index j0 = 0; j0 < fused; j0 += kFilterBlock) {
    const Eigen::Index j1 = std::min(fused, j0 + kFilterBlock);
    MovingAverage(nb_.data(), num_len_, delay_, x1, available1, y1, j0, j1);
    MovingAverage(nb_.data(), num_len_, delay_, x2, available2, y2, j0, j1);
    Recursion2Of(da_.data(), na_, y1, y2, j0, j1, h1, h2);
  }
  if (fused < len) {
    const bool done = FilterFused2Of(nb_.data(), num_len_, delay_, x1, x2, da_.data(), na_, y1,
                                     y2, fused, len, h1, h2);
    assert(done);  // Fusable(true) admits only orders it has
    (void)done;
  }
}

void FilterRaw(const double* num, int num_len, const double* den, int den_len, int delay,
               const double* x, double* y, Eigen::Index n) {
  FilterStream(num, num_len, den, den_len, delay).Run(x, 0, y, n);
}

void FilterRaw2(const double* num, int num_len, const double* den, int den_len, int delay,
                const double* x1, double* y1, const double* x2, double* y2, Eigen::Index n) {
  FilterStream(num, num_len, den, den_len, delay).Run2(x1, 0, y1, x2, 0, y2, n);
}

Eigen::VectorXd Filter(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                       const Eigen::VectorXd& x, int delay) {
  if (den.size() == 0 || den(0) == 0.0) {
    throw std::invalid_argument("filter denominator must have a non-zero leading coefficient");
  }
  if (delay < 0) throw std::invalid_argument("filter delay must be >= 0");
  Eigen::VectorXd y(x.size());
  FilterRaw(num.data(), static_cast<int>(num.size()), den.data(), static_cast<int>(den.size()),
            delay, x.data(), y.data(), x.size());
  return y;
}

Eigen::VectorXd ImpulseResponse(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                                Eigen::Index n, int delay) {
  Eigen::VectorXd impulse = Eigen::VectorXd::Zero(n);
  if (n > 0) impulse(0) = 1.0;
  return Filter(num, den, impulse, delay);
}

Eigen::VectorXd PolyMultiply(const Eigen::VectorXd& p, const Eigen::VectorXd& q) {
  if (p.size() == 0 || q.size() == 0) return Eigen::VectorXd();
  Eigen::VectorXd r = Eigen::VectorXd::Zero(p.size() + q.size() - 1);
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    for (Eigen::Index j = 0; j < q.size(); ++j) r(i + j) += p(i) * q(j);
  }
  return r;
}

Eigen::VectorXcd PolyRoots(const Eigen::VectorXd& p) {
  Eigen::Index first = 0;
  while (first < p.size() && p(first) == 0.0) ++first;
  Eigen::Index last = p.size() - 1;
  while (last > first && p(last) == 0.0) --last;
  if (first >= p.size()) return Eigen::VectorXcd();
  const Eigen::Index zeros_at_origin = p.size() - 1 - last;
  const Eigen::Index degree = last - first;
  Eigen::VectorXcd roots(degree + zeros_at_origin);
  roots.tail(zeros_at_origin).setZero();
  if (degree == 0) return roots;
  if (degree == 1) {
    roots(0) = -p(last) / p(first);
    return roots;
  }
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(degree, degree);
  for (Eigen::Index k = 0; k < degree; ++k) companion(0, k) = -p(first + 1 + k) / p(first);
  for (Eigen::Index k = 1; k < degree; ++k) companion(k, k - 1) = 1.0;
  Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, /*computeEigenvectors=*/false);
  roots.head(degree) = solver.eigenvalues();
  return roots;
}

Eigen::VectorXd PolyFromRoots(const Eigen::VectorXcd& roots) {
  Eigen::VectorXcd c = Eigen::VectorXcd::Zero(roots.size() + 1);
  c(0) = 1.0;
  for (Eigen::Index k = 0; k < roots.size(); ++k) {
    for (Eigen::Index j = k + 1; j >= 1; --j) c(j) -= roots(k) * c(j - 1);
  }
  return c.real();
}

double MaxRootModulus(const Eigen::VectorXd& p) {
  const Eigen::VectorXcd r = PolyRoots(p);
  return r.size() == 0 ? 0.0 : r.cwiseAbs().maxCoeff();
}

Eigen::VectorXd ReflectIntoUnitCircle(const Eigen::VectorXd& p, double margin) {
  Eigen::VectorXcd r = PolyRoots(p);
  bool changed = false;
  for (Eigen::Index k = 0; k < r.size(); ++k) {
    const double m = std::abs(r(k));
    if (m >= 1.0 - margin) {
      changed = true;
      r(k) = (m > 1.0 + margin) ? 1.0 / std::conj(r(k)) : r(k) * ((1.0 - 2.0 * margin) / m);
    }
  }
  if (!changed) return p;
  Eigen::VectorXd out = PolyFromRoots(r);
  // PolyRoots drops leading zeros; keep the original length for a fixed parameterisation.
  Eigen::VectorXd full = Eigen::VectorXd::Zero(p.size());
  full.head(std::min(full.size(), out.size())) = out.head(std::min(full.size(), out.size()));
  return full;
}

Eigen::VectorXcd PolyOnUnitCircle(const Eigen::VectorXd& p, const Eigen::VectorXd& omega) {
  Eigen::VectorXcd out(omega.size());
  for (Eigen::Index i = 0; i < omega.size(); ++i) {
    // Horner in z^-1 = e^{-i w}.
    const std::complex<double> zinv = std::polar(1.0, -omega(i));
    std::complex<double> acc = 0.0;
    for (Eigen::Index k = p.size() - 1; k >= 0; --k) acc = acc * zinv + p(k);
    out(i) = acc;
  }
  return out;
}

}  // namespace rigloop::core
