// Polynomials in the backward shift q^-1 and the rational filters built from them: the
// arithmetic every polynomial model (ARX .. Box-Jenkins) and its estimators run on.
//
// A polynomial p = [p0, p1, .., pn] means p(q) = p0 + p1 q^-1 + .. + pn q^-n. Its roots are
// those of p0 z^n + p1 z^(n-1) + .. + pn in the complex z plane; "stable" means every root
// has |z| < 1. Filters start from rest (zero initial conditions).
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

// y = q^-delay (num / den) x, zero initial conditions:
//   den0 y(t) = sum_k num_k x(t - delay - k) - sum_{k>=1} den_k y(t - k).
// Tight loops over raw arrays; `x` and `y` must not overlap, n >= 0. @pre den0 != 0.
void FilterRaw(const double* num, int num_len, const double* den, int den_len, int delay,
               const double* x, double* y, Eigen::Index n);

// Two signals through the same filter in one pass: y1 = q^-delay (num / den) x1 and y2 the
// same of x2, bit for bit those of two FilterRaw calls, the two recursions interleaved (each
// hides the other's latency from sample to sample). No array may overlap another.
void FilterRaw2(const double* num, int num_len, const double* den, int den_len, int delay,
                const double* x1, double* y1, const double* x2, double* y2, Eigen::Index n);

// One filter q^-delay num / den (den0 != 0, delay >= 0) run over a signal in consecutive
// pieces, with its state carried from one piece to the next: the outputs are those of one
// FilterRaw call over the whole signal, bit for bit, in O(piece) memory. Two signals can go
// through it side by side (Run2, each with its own state, as FilterRaw2); use either Run or Run2
// on one object, not both.
class FilterStream {
 public:
  FilterStream(const double* num, int num_len, const double* den, int den_len, int delay);
  // y[0, len) = the next len outputs, x[0, len) the inputs at the same samples; x[-1], ..,
  // x[-available] are the inputs before them and earlier ones count as 0 (before t = 0), so
  // available must be min(samples so far, what the caller keeps) with at least delay +
  // num_len - 1 kept. x and y must not overlap.
  void Run(const double* x, Eigen::Index available, double* y, Eigen::Index len);
  void Run2(const double* x1, Eigen::Index available1, double* y1, const double* x2,
            Eigen::Index available2, double* y2, Eigen::Index len);

 private:
  // Moving average and recursion in one pass (one signal: orders 1-6, 1-8 taps; two: orders
  // 1-3, taps + order <= 5): the same arithmetic per sample, the taps overlapping the
  // recursion's latency.
  bool Fusable(bool pair) const;

  int num_len_;
  int na_;
  int delay_;
  std::vector<double> nb_, da_;  // num / den0 and den / den0
  std::vector<double> history_;  // the last na outputs (newest first), per signal
};

// The same on vectors. @throws std::invalid_argument if den is empty or den(0) == 0, or if
// delay < 0.
Eigen::VectorXd Filter(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                       const Eigen::VectorXd& x, int delay = 0);

// The first n samples of the impulse response of q^-delay num / den.
Eigen::VectorXd ImpulseResponse(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                                Eigen::Index n, int delay = 0);

// Product of two polynomials (discrete convolution); the empty polynomial acts as 0.
Eigen::VectorXd PolyMultiply(const Eigen::VectorXd& p, const Eigen::VectorXd& q);

// Roots of p in z, leading zero coefficients p0 = p1 = .. = 0 dropped first and trailing zero
// coefficients giving roots at z = 0. Companion-matrix eigenvalues. A constant has no roots.
Eigen::VectorXcd PolyRoots(const Eigen::VectorXd& p);

// The monic real polynomial [1, p1, .., pn] with the given roots (complex roots must come in
// conjugate pairs; the imaginary part of the product is dropped).
Eigen::VectorXd PolyFromRoots(const Eigen::VectorXcd& roots);

// Largest root modulus of p (0 for a constant).
double MaxRootModulus(const Eigen::VectorXd& p);

// Reflects every root with |z| >= 1 - margin to 1 / conj(z) (moved inside to radius
// 1 - margin if it lies on the circle) and returns the monic polynomial with the new roots.
// A polynomial that is already stable is returned unchanged.
Eigen::VectorXd ReflectIntoUnitCircle(const Eigen::VectorXd& p, double margin = 1e-8);

// p(e^{i w}) = sum_k p_k e^{-i w k} for each normalised frequency w (rad/sample).
Eigen::VectorXcd PolyOnUnitCircle(const Eigen::VectorXd& p, const Eigen::VectorXd& omega);

}  // namespace rigloop::core
