// The general polynomial (transfer-function) model of MATLAB's System Identification Toolbox,
// multi-input single-output:
//
//   A(q) y(t) = sum_i B_i(q) / F_i(q) u_i(t - nk_i) + C(q) / D(q) e(t),
//
// e white with variance lambda (noise_variance). A, C, D, F_i are monic polynomials in q^-1
// (stored with their leading 1: a = [1, a1, .., a_na]); B_i = [b0, .., b_{nb-1}] multiplies
// q^-nk .. q^-(nk+nb-1). ARX, ARMAX, ARARX, OE and BJ are special cases (a missing polynomial
// is [1]). The input-to-output part is G_i = q^-nk_i B_i / (A F_i), the noise part H = C / (A D).
//
// Shapes: input signals are N x nu matrices (column i is u_i), outputs N-vectors. Every
// time-domain method starts from rest (zero initial conditions). Frequencies are normalised,
// in rad/sample (w = 2 pi f Ts for f in Hz).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

// Standard deviations of the free coefficients, shaped like the polynomials (leading 0 for the
// fixed monic 1 of A, C, D, F). Empty vectors when no covariance is known.
struct PolynomialStd {
  Eigen::VectorXd a, c, d;
  std::vector<Eigen::VectorXd> b, f;
};

// How the time-domain methods start. kZero: from rest. kEstimate: the unknown past (the
// initial state of every filter) is chosen to fit the measured output best in least squares,
// as MATLAB's `compare` does by default; that removes the start-up transient when a record
// starts mid-signal (a validation segment).
enum class InitialState { kZero, kEstimate };

class PolynomialModel {
 public:
  // Horizon value meaning "simulation" (prediction infinitely far ahead).
  static constexpr int kInfiniteHorizon = std::numeric_limits<int>::max();

  // @pre a, c, d, every f[i] non-empty with leading coefficient 1; b.size() == f.size() ==
  //      nk.size() == nu (nu may be 0: a time series); nk[i] >= 0; ts > 0.
  // @throws std::invalid_argument naming the offending polynomial otherwise.
  PolynomialModel(Eigen::VectorXd a, std::vector<Eigen::VectorXd> b, Eigen::VectorXd c,
                  Eigen::VectorXd d, std::vector<Eigen::VectorXd> f, std::vector<int> nk,
                  double ts = 1.0);

  // SISO convenience.
  static PolynomialModel Siso(Eigen::VectorXd a, Eigen::VectorXd b, Eigen::VectorXd c,
                              Eigen::VectorXd d, Eigen::VectorXd f, int nk, double ts = 1.0);

  int nu() const { return static_cast<int>(b_.size()); }
  int na() const { return static_cast<int>(a_.size()) - 1; }
  int nb(int input = 0) const { return static_cast<int>(b_.at(input).size()); }
  int nc() const { return static_cast<int>(c_.size()) - 1; }
  int nd() const { return static_cast<int>(d_.size()) - 1; }
  int nf(int input = 0) const { return static_cast<int>(f_.at(input).size()) - 1; }
  int nk(int input = 0) const { return nk_.at(input); }

  const Eigen::VectorXd& a() const { return a_; }
  const Eigen::VectorXd& b(int input = 0) const { return b_.at(input); }
  const Eigen::VectorXd& c() const { return c_; }
  const Eigen::VectorXd& d() const { return d_; }
  const Eigen::VectorXd& f(int input = 0) const { return f_.at(input); }
  double ts() const { return ts_; }

  // lambda, the variance of e. 0 until an estimator sets it.
  double noise_variance() const { return noise_variance_; }
  void set_noise_variance(double lambda);

  // Covariance of Parameters(), NumParameters() square, or empty when unknown.
  const Eigen::MatrixXd& parameter_covariance() const { return covariance_; }
  // @throws std::invalid_argument if not square of size NumParameters() (or empty).
  void set_parameter_covariance(Eigen::MatrixXd covariance);
  PolynomialStd ParameterStd() const;

  // The free coefficients, in this order: a1..a_na, then B_1 .. B_nu (all nb_i coefficients
  // each), c1..c_nc, d1..d_nd, then F_1 .. F_nu (f1..f_nf each).
  Eigen::Index NumParameters() const;
  Eigen::VectorXd Parameters() const;
  // The same structure with other coefficients; covariance and noise variance are dropped.
  // @throws std::invalid_argument if theta.size() != NumParameters().
  PolynomialModel WithParameters(const Eigen::VectorXd& theta) const;

  // "ARX", "ARMAX", "ARARX", "OE", "BJ", "FIR", "AR", "ARMA" or "PEM" (the general case), from
  // which polynomials are present.
  std::string StructureName() const;

  // Free-run simulation y_s(t) = sum_i G_i(q) u_i(t). @throws std::invalid_argument if
  // u.cols() != nu.
  Eigen::VectorXd Simulate(const Eigen::Ref<const Eigen::MatrixXd>& u) const;

  // Prediction errors (innovations) e(t) = (D/C) (A y - sum_i (B_i/F_i) u_i(t - nk_i)).
  Eigen::VectorXd Residuals(const Eigen::Ref<const Eigen::VectorXd>& y,
                            const Eigen::Ref<const Eigen::MatrixXd>& u) const;

  // k-step-ahead prediction yhat(t | t-k), k >= 1, from y up to t-k and u up to t:
  //   yhat(t|t-k) = y(t) - sum_{j=0}^{k-1} h_j e(t-j),
  // h_j the impulse response of H = C/(A D) (h_0 = 1) and e the innovations above. k = 1 gives
  // y - e; k = kInfiniteHorizon (or any k >= N) gives Simulate(u).
  // @throws std::invalid_argument if horizon < 1 or the lengths disagree.
  //
  // With InitialState::kEstimate: for simulation, yhat = G u + sum_j x_j psi_j where psi_j are
  // the free responses q^-j / (A F_i) (j below the filter order) and x minimises ||y - yhat||;
  // for finite horizons the innovations e get the same treatment with the free responses of
  // the predictor filter q^-j / (C prod F_i), x minimising ||e||.
  Eigen::VectorXd Predict(const Eigen::Ref<const Eigen::VectorXd>& y,
                          const Eigen::Ref<const Eigen::MatrixXd>& u, int horizon,
                          InitialState initial_state = InitialState::kZero) const;

  // Number of free-response coefficients that describe the unknown initial state of the
  // predictor eps = (D/C)(A y - sum B_i/F_i u_i): the start-up transient is X(q)/(C prod F_i)
  // applied to an impulse, deg X below this.
  int PredictorTransientOrder() const;

  // G_i(e^{iw}) = e^{-iw nk} B_i(e^{iw}) / (A(e^{iw}) F_i(e^{iw})) for each w in omega
  // (rad/sample). Used by the drive correction to build a model inverse.
  // @throws std::invalid_argument if input is not in [0, nu).
  Eigen::VectorXcd FrequencyResponseG(const Eigen::VectorXd& omega, int input = 0) const;
  // H(e^{iw}) = C(e^{iw}) / (A(e^{iw}) D(e^{iw})). The noise spectrum is lambda |H|^2.
  Eigen::VectorXcd FrequencyResponseH(const Eigen::VectorXd& omega) const;

  // First n samples of the impulse response of G_i (including the delay nk_i).
  Eigen::VectorXd ImpulseResponseG(Eigen::Index n, int input = 0) const;

  // Poles of G_i: roots of A F_i. Zeros of G_i: roots of B_i (the nk delays not included).
  Eigen::VectorXcd Poles(int input = 0) const;
  Eigen::VectorXcd Zeros(int input = 0) const;
  // Poles (roots of A D) and zeros (roots of C) of H.
  Eigen::VectorXcd NoisePoles() const;
  Eigen::VectorXcd NoiseZeros() const;
  // Every pole of G (all inputs) and of H strictly inside the unit circle.
  bool IsStable() const;

 private:
  void RequireInputs(Eigen::Index cols) const;

  Eigen::VectorXd a_, c_, d_;
  std::vector<Eigen::VectorXd> b_, f_;
  std::vector<int> nk_;
  double ts_ = 1.0;
  double noise_variance_ = 0.0;
  Eigen::MatrixXd covariance_;
};

}  // namespace rigloop::core
