// Static (memoryless) scalar nonlinearities for Hammerstein-Wiener models, with the
// derivatives a Levenberg-Marquardt fit needs.
//
// Kinds and parameters theta (x is the scalar input, s(z) = 1 / (1 + exp(-z))):
//   none      f = x                                                     theta = []
//   sat       f = min(max(x, lo), hi)                                   theta = [lo, hi]
//   deadzone  f = x - lo (x < lo), 0 (lo <= x <= hi), x - hi (x > hi)   theta = [lo, hi]
//   pwl:K     f = a0 + a1 x + sum_k c_k max(0, x - beta_k)              theta = [a0, a1, c_1..K,
//                                                                                beta_1..K]
//   poly:K    f = sum_{j=0..K} p_j (x / scale)^j  (scale fixed)         theta = [p_0..p_K]
//   sigmoid:K f = a0 + a1 x + sum_k c_k s(w_k x + b_k)                  theta = [a0, a1,
//                                                                        (c_k, w_k, b_k)..]
// Saturation and dead zone have slope 1 where they are linear, so their levels are
// identifiable next to a free linear gain.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

enum class NonlinearityKind { kNone, kSaturation, kDeadZone, kPiecewiseLinear, kPolynomial,
                              kSigmoid };

struct NonlinearitySpec {
  NonlinearityKind kind = NonlinearityKind::kNone;
  int units = 0;  // K of pwl:K, poly:K, sigmoid:K
};

// "none", "sat", "deadzone", "pwl:K", "poly:K", "sigmoid:K" (1 <= K <= 50).
// @throws std::invalid_argument naming `text` when it is none of these.
NonlinearitySpec ParseNonlinearity(std::string_view text);
std::string ToString(const NonlinearitySpec& spec);

class StaticNonlinearity {
 public:
  StaticNonlinearity() = default;
  // @throws std::invalid_argument if theta has the wrong length for the spec or scale <= 0.
  StaticNonlinearity(NonlinearitySpec spec, Eigen::VectorXd theta, double scale = 1.0);

  // A starting point on signal x: identity-like for pwl/poly/sigmoid (breakpoints and units
  // spread over the range of x), the given levels for sat and deadzone.
  static StaticNonlinearity Initial(NonlinearitySpec spec, const Eigen::VectorXd& x,
                                    double lo = 0.0, double hi = 0.0);

  const NonlinearitySpec& spec() const { return spec_; }
  const Eigen::VectorXd& theta() const { return theta_; }
  double scale() const { return scale_; }
  Eigen::Index parameters() const { return theta_.size(); }
  void set_theta(const Eigen::VectorXd& theta);
  // The names of theta's entries, e.g. "lower", "upper", "c1", "w1" (for reports and JSON).
  std::vector<std::string> ParameterNames() const;

  Eigen::VectorXd Evaluate(const Eigen::VectorXd& x) const;
  // df/dx at each x.
  Eigen::VectorXd Slope(const Eigen::VectorXd& x) const;
  // N x parameters(): column i is df/dtheta_i at each x.
  Eigen::MatrixXd ParameterJacobian(const Eigen::VectorXd& x) const;

  // Basis-function form for the output nonlinearity's least-squares start: f = Phi(x) theta_lin
  // for the kinds that are linear in some parameters (pwl: a0, a1, c; poly: p; sigmoid: a0,
  // a1, c) with the others held. Returns false for none/sat/deadzone.
  bool FitLinearParameters(const Eigen::VectorXd& x, const Eigen::VectorXd& target);

 private:
  NonlinearitySpec spec_;
  Eigen::VectorXd theta_;
  double scale_ = 1.0;
};

}  // namespace rigloop::core
