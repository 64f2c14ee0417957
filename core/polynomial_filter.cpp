#include "core/polynomial_filter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <Eigen/Eigenvalues>

namespace rigloop::core {

namespace {

constexpr Eigen::Index kFilterBlock = 512;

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
    for (int k = K - 1; k >= 1; --k) s -= c[k + 1] * r[k];
    if constexpr (K > 0) {
      s -= c[1] * r[0];
      for (int k = K - 1; k >= 1; --k) r[k] = r[k - 1];
      r[0] = s;
    }
    y[t] = s;
  }
  for (int k = 0; k < K; ++k) h[k] = r[k];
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

}  // namespace

void FilterRaw(const double* num, int num_len, const double* den, int den_len, int delay,
               const double* x, double* y, Eigen::Index n) {
  // Normalise to a monic denominator once, so the inner loops have no division.
  const double d0 = den[0];
  const int na = den_len - 1;
  std::vector<double> nb(static_cast<std::size_t>(std::max(num_len, 1)));
  std::vector<double> da(static_cast<std::size_t>(na + 1));
  std::vector<double> hist(static_cast<std::size_t>(std::max(na, 1)), 0.0);
  for (int k = 0; k < num_len; ++k) nb[k] = num[k] / d0;
  for (int k = 1; k <= na; ++k) da[k] = den[k] / d0;
  double* __restrict yo = y;
  const double* __restrict xi = x;
  for (Eigen::Index t0 = 0; t0 < n; t0 += kFilterBlock) {
    const Eigen::Index t1 = std::min(n, t0 + kFilterBlock);
    // Moving-average part, tap by tap over the block (vectorisable, x is 0 before t = 0).
    if (num_len == 0) {
      for (Eigen::Index t = t0; t < t1; ++t) yo[t] = 0.0;
    } else {
      // First tap assigns (no separate zeroing pass).
      const Eigen::Index shift = delay;
      const Eigen::Index first = std::min(t1, std::max(t0, shift));
      for (Eigen::Index t = t0; t < first; ++t) yo[t] = 0.0;
      const double* src = xi - shift;
      const double c = nb[0];
      for (Eigen::Index t = first; t < t1; ++t) yo[t] = c * src[t];
    }
    for (int k = 1; k < num_len; ++k) {
      const double c = nb[k];
      const Eigen::Index shift = delay + k;
      const Eigen::Index first = std::max(t0, shift);
      const double* src = xi - shift;
      for (Eigen::Index t = first; t < t1; ++t) yo[t] += c * src[t];
    }
    // Autoregressive part on the block while it is in cache.
    switch (na) {
      case 0: break;
      case 1: Recursion<1>(da.data(), yo, t0, t1, hist.data()); break;
      case 2: Recursion<2>(da.data(), yo, t0, t1, hist.data()); break;
      case 3: Recursion<3>(da.data(), yo, t0, t1, hist.data()); break;
      case 4: Recursion<4>(da.data(), yo, t0, t1, hist.data()); break;
      case 5: Recursion<5>(da.data(), yo, t0, t1, hist.data()); break;
      case 6: Recursion<6>(da.data(), yo, t0, t1, hist.data()); break;
      case 7: Recursion<7>(da.data(), yo, t0, t1, hist.data()); break;
      case 8: Recursion<8>(da.data(), yo, t0, t1, hist.data()); break;
      case 9: Recursion<9>(da.data(), yo, t0, t1, hist.data()); break;
      case 10: Recursion<10>(da.data(), yo, t0, t1, hist.data()); break;
      default: RecursionAny(da.data(), na, yo, t0, t1, hist.data());
    }
  }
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
