// Hammerstein-Wiener models: a static input nonlinearity f, a linear output-error block
// B(q)/F(q) q^-nk and a static output nonlinearity g (SISO), estimated jointly by
// Levenberg-Marquardt from the linear fit, as MATLAB's nlhw.
//
//   v(t) = f(u(t)),   w(t) = B(q)/F(q) v(t - nk),   y(t) = g(w(t)) + e(t)
//   B = b_0 + b_1 q^-1 + ... + b_{nb-1} q^-(nb-1),  F = 1 + f_1 q^-1 + ... + f_nf q^-nf
//
// The criterion is the simulation (output) error V = (1/N) sum (y - g(w))^2 with zero initial
// conditions of the filter. Jacobian columns are filtered signals:
//   de/db_k = -g'(w) (1/F) v(t-nk-k),   de/df_k = g'(w) (1/F) w(t-k),
//   de/d(input theta) = -g'(w) (B/F) [df/dtheta](t-nk),  de/d(output theta) = -dg/dtheta(w).
// Steps that make F unstable are rejected. Minimiser (levenberg_marquardt.hpp): damping from
// mu = 1e-3, times 10 on a rejected step (at most 12 in a row, then status no_progress), divided
// by 10 (>= 1e-10) on an accepted one; converged when two accepted steps in a row lower V by less
// than `tolerance` relative to V. An iteration is one Gauss-Newton model with its damped retries.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/estimation_result.hpp"
#include "core/static_nonlinearity.hpp"

namespace rigloop::core {

class HammersteinWienerModel {
 public:
  HammersteinWienerModel() = default;
  // b has nb >= 1 entries; f holds f_1..f_nf (without the leading 1); nk >= 0.
  // @throws std::invalid_argument for an empty b, negative nk or non-finite coefficients.
  HammersteinWienerModel(StaticNonlinearity input, Eigen::VectorXd b, Eigen::VectorXd f,
                         int nk, StaticNonlinearity output, double ts = 1.0);

  const StaticNonlinearity& input() const { return input_; }
  const StaticNonlinearity& output() const { return output_; }
  const Eigen::VectorXd& b() const { return b_; }
  const Eigen::VectorXd& f() const { return f_; }  // f_1..f_nf
  int nk() const { return nk_; }
  double ts() const { return ts_; }
  // Free parameters: nb + nf + those of both nonlinearities.
  Eigen::Index parameters() const;

  // y(t) = g(B/F f(u)(t - nk)), zero initial conditions.
  Eigen::VectorXd Simulate(const Eigen::VectorXd& u) const;
  // The linear block's intermediate signal w.
  Eigen::VectorXd LinearOutput(const Eigen::VectorXd& u) const;
  // Frequency response of the linear block B(z)/F(z) z^-nk at z = exp(i omega).
  Eigen::VectorXcd FrequencyResponseG(const Eigen::VectorXd& omega) const;

 private:
  StaticNonlinearity input_, output_;
  Eigen::VectorXd b_, f_;
  int nk_ = 1;
  double ts_ = 1.0;
};

struct HammersteinWienerOptions {
  int nb = 2, nf = 2, nk = 1;
  NonlinearitySpec input;
  NonlinearitySpec output;
  int max_iterations = 100;  // Gauss-Newton models (linearisations) of the joint fit
  double tolerance = 1e-8;   // relative decrease of V that counts as converged (twice in a row)
  // Read before every minimiser iteration (the start's linear fits and the joint one): when
  // set, the fit throws EstimationStopped (estimation_result.hpp). Null: never stopped.
  const StopFlag* stop = nullptr;
  bool Validate(std::string* error) const;
};

// summary.initial_loss: V of the linear OE(nb, nf, nk) fit the estimation starts from;
// summary.loss: V of the result (<= initial_loss when the linear fit is in the family).
struct HammersteinWienerResult {
  EstimationSummary summary;
  HammersteinWienerModel model;
};

// @throws std::invalid_argument if u and y differ in length, hold NaN/inf, the options are
//         invalid, or N <= nb + nf + nk + nonlinearity parameters (named in the message).
HammersteinWienerResult EstimateHammersteinWiener(const Eigen::VectorXd& u,
                                                  const Eigen::VectorXd& y,
                                                  const HammersteinWienerOptions& options,
                                                  double ts = 1.0);

}  // namespace rigloop::core
