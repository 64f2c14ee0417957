// Small dense kernels of the state-space recursions (state_space_model, _subspace, _pem): the
// per-sample products there are a few states by a few states, too small for Eigen's
// dynamic-size products, whose call, dispatch and packing cost more than the arithmetic.
//
// All matrices are column-major raw arrays (Eigen's default storage), sizes in elements.
#pragma once

#include <Eigen/Core>

namespace rigloop::core::kernels {

// out += a b for a (rows x inner), b (inner x cols), out (rows x cols). Each column of out is
// kept in registers when the row count is a compile-time constant (up to 16) and gets one
// axpy per column of a, in order: out(i, j) += a(i, 0) b(0, j), then a(i, 1) b(1, j), ...
// The axpys are fixed-size Eigen vectors, so they run on whole SIMD registers (a plain loop
// was vectorised across k by GCC, a shuffle per multiply); for up to 8 rows two columns of out
// share each load of a column of a. The order of the operations on each element is the same
// either way, so the result is too.
template <int kRows>
void AddProductFixed(const double* a, Eigen::Index inner, const double* b, Eigen::Index cols,
                     double* out) {
  using Vec = Eigen::Matrix<double, kRows, 1>;
  Eigen::Index j = 0;
  if constexpr (kRows <= 8) {
    for (; j + 1 < cols; j += 2) {
      double* o0 = out + j * kRows;
      double* o1 = o0 + kRows;
      Vec acc0 = Eigen::Map<const Vec>(o0);
      Vec acc1 = Eigen::Map<const Vec>(o1);
      const double* b0 = b + j * inner;
      const double* b1 = b0 + inner;
      for (Eigen::Index k = 0; k < inner; ++k) {
        const Eigen::Map<const Vec> ak(a + k * kRows);
        acc0.noalias() += ak * b0[k];
        acc1.noalias() += ak * b1[k];
      }
      Eigen::Map<Vec>{o0} = acc0;
      Eigen::Map<Vec>{o1} = acc1;
    }
  }
  for (; j < cols; ++j) {
    double* o = out + j * kRows;
    Vec acc = Eigen::Map<const Vec>(o);
    const double* bj = b + j * inner;
    for (Eigen::Index k = 0; k < inner; ++k) {
      acc.noalias() += Eigen::Map<const Vec>(a + k * kRows) * bj[k];
    }
    Eigen::Map<Vec>{o} = acc;
  }
}

template <int kMax>
void AddProductUpTo(const double* a, Eigen::Index rows, Eigen::Index inner, const double* b,
                    Eigen::Index cols, double* out) {
  if constexpr (kMax > 0) {
    if (rows == kMax) return AddProductFixed<kMax>(a, inner, b, cols, out);
    return AddProductUpTo<kMax - 1>(a, rows, inner, b, cols, out);
  }
}

inline void AddProduct(const double* a, Eigen::Index rows, Eigen::Index inner, const double* b,
                       Eigen::Index cols, double* out) {
  if (rows <= 16) return AddProductUpTo<16>(a, rows, inner, b, cols, out);
  for (Eigen::Index j = 0; j < cols; ++j) {
    double* o = out + j * rows;
    const double* bj = b + j * inner;
    for (Eigen::Index k = 0; k < inner; ++k) {
      const double c = bj[k];
      const double* ak = a + k * rows;
      for (Eigen::Index i = 0; i < rows; ++i) o[i] += ak[i] * c;
    }
  }
}

// out = a x (out is overwritten; a is rows x inner, x has inner entries).
inline void Product(const double* a, Eigen::Index rows, Eigen::Index inner, const double* x,
                    double* out) {
  for (Eigen::Index i = 0; i < rows; ++i) out[i] = 0.0;
  AddProduct(a, rows, inner, x, 1, out);
}

}  // namespace rigloop::core::kernels
