// Estimators for polynomial models (see polynomial_model.hpp for the model equation):
//   - ARX by least squares through a QR factorisation of the regressor matrix;
//   - IV4, Ljung's four-stage instrumental-variable method (Ljung 1999, sec. 15.3);
//   - ARMAX, ARARX, OE, BJ and the general PEM(na,nb,nc,nd,nf,nk) by prediction-error
//     minimisation: V(theta) = (1/N) sum_t eps(t, theta)^2 with
//     eps = (D/C)(A y - sum_i (B_i/F_i) u_i), minimised by Levenberg-Marquardt on the exact
//     Jacobian, whose columns are filtered signals (w_i = (B_i/F_i) u_i, v = A y - sum_i w_i):
//       d eps/d a_k = (D/C) y(t-k)              d eps/d b_ik = -(D/(C F_i)) u_i(t-nk_i-k)
//       d eps/d f_ik = (D/(C F_i)) w_i(t-k)     d eps/d c_k = -(1/C) eps(t-k)
//       d eps/d d_k = (1/C) v(t-k).
//     C, D and every F_i are kept stable by reflecting roots outside the unit circle into it.
//     Minimiser (levenberg_marquardt.hpp) on F = sum eps^2: gain-ratio damping from mu = 1e-4,
//     every damped solve an iteration, stopped by the Gauss-Newton decrement
//     (PemOptions::function_tolerance), the step (step_tolerance), damping above 1e16
//     (no_progress) or the limit; J^T J rank deficient at the end gives ill_conditioned.
//   - ARX order selection over a grid (MATLAB arxstruc / selstruc).
//
// All estimators take one output channel (data.ny() == 1) and data.nu() inputs; orders follow
// polynomial_orders.hpp. Caller mistakes (orders too large for the data, wrong input count,
// constant input) throw std::invalid_argument; numerical outcomes are reported in the summary.
//
// Reported numbers: loss V = (1/N) sum eps^2 over the samples used; noise variance
// lambda = sum eps^2 / (N - d) (d free parameters); parameter covariance lambda (J^T J)^-1
// (J the Jacobian of eps, for ARX the regressor matrix).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/estimation_result.hpp"
#include "core/io_data.hpp"
#include "core/polynomial_model.hpp"
#include "core/polynomial_orders.hpp"

namespace rigloop::core {

struct PolynomialEstimate {
  PolynomialModel model;
  EstimationSummary summary;
};

// How the filters in the predictor start. kZero: from rest, every sample counts in V. kSkip:
// from rest, but the first MaxLag() samples are left out of V. kEstimate: the start-up
// transient X(q)/(C prod F_i) (applied to an impulse; deg X < PredictorTransientOrder()) is
// estimated jointly with the model: its coefficients are extra Levenberg-Marquardt parameters
// with exact Jacobian columns (-q^-j/(C prod F) impulse; the C and F_i columns gain the
// transient's own derivative), so the estimate is the optimum over model and initial state.
enum class InitialCondition { kZero, kSkip, kEstimate };
std::string ToString(InitialCondition ic);
// @throws std::invalid_argument unless text is "zero", "skip" or "estimate".
InitialCondition InitialConditionFromString(std::string_view text);

struct PemOptions {
  int max_iterations = 300;
  // Converged when the Gauss-Newton decrement g^T (J^T J)^-1 g, relative to sum eps^2, falls
  // below this: the quadratic model predicts no further relative decrease of V beyond it.
  double function_tolerance = 1e-10;
  // Converged when an accepted step is below this relative to |theta| + tolerance and it
  // lowered sum eps^2 by less than 1e-8 of itself.
  double step_tolerance = 1e-10;
  InitialCondition initial_condition = InitialCondition::kZero;
  // Try a second, different start (Steiglitz-McBride for F, plain ARX for A) when the first
  // run ends without converging; with always_second_start, always, keeping the lower loss.
  bool second_start = true;
  bool always_second_start = false;
  // Above this many samples, the start is computed on the first max_start_samples samples and
  // refined there first (coarse-to-fine); the final iterations always use all samples.
  Eigen::Index max_start_samples = 50000;
  // Roots of C, D and F are kept at modulus <= 1 - stability_margin.
  double stability_margin = 1e-6;
  // Read before every minimiser iteration and once per block of samples in the starts' least
  // squares and the Jacobian sums; when set the fit throws EstimationStopped
  // (estimation_result.hpp). Null: never stopped.
  const StopFlag* stop = nullptr;

  bool IsValid(std::string* error) const;
  // @throws std::invalid_argument with the first problem found.
  void Validate() const;
};

// ARX A y = sum_i B_i u_i(t - nk_i) + e by least squares (QR, block-updated so memory stays
// O(block x d)) on the samples t = MaxLag() .. N-1. @pre orders.nc == orders.nd == 0 and every
// nf == 0. @throws std::invalid_argument on bad orders, a constant input, or ny != 1;
// EstimationStopped when *stop is set (read once per block of 1024 rows).
PolynomialEstimate EstimateArx(const IoData& data, const PolynomialOrders& orders,
                               const StopFlag* stop = nullptr);

// IV4 for the ARX structure (same preconditions): consistent B/A under coloured noise. The
// covariance is the IV asymptotic one, lambda R_zp^-1 R_zz R_zp^-T. stop as for EstimateArx.
PolynomialEstimate EstimateIv4(const IoData& data, const PolynomialOrders& orders,
                               const StopFlag* stop = nullptr);

// Prediction-error estimate of any polynomial structure. An ARX structure is solved directly by
// EstimateArx. @throws std::invalid_argument on bad orders/options or a constant input;
// EstimationStopped when *options.stop is set.
PolynomialEstimate EstimatePem(const IoData& data, const PolynomialOrders& orders,
                               const PemOptions& options = {});

// Levenberg-Marquardt from a given model (its structure fixes the orders), no other start.
// Used to refine a model and to check that an estimate is a true optimum.
PolynomialEstimate RefinePem(const IoData& data, const PolynomialModel& start,
                             const PemOptions& options = {});

// The loss V = (1/N) sum eps^2 of `model` on `data` under the given initial condition rule
// (kEstimate: the best initial state for this model).
double PredictionErrorLoss(const PolynomialModel& model, const IoData& data,
                           InitialCondition initial_condition = InitialCondition::kZero);

// One ARX structure scored on validation data: V_val = mean square 1-step prediction error on
// the validation samples t >= max lag of the grid, d parameters.
struct ArxCandidate {
  int na = 0;
  int nb = 0;
  int nk = 0;
  Eigen::Index parameters = 0;
  double validation_loss = 0.0;
};

// MATLAB arxstruc for SISO data: every (na, nb, nk) with na in [na_min, na_max], nb in
// [nb_min, nb_max] (nb >= 1), nk in [nk_min, nk_max], fitted on `estimation` and scored on
// `validation` (which may be the same data). @throws std::invalid_argument on empty/negative
// ranges or data with nu != 1.
std::vector<ArxCandidate> ArxStructureSearch(const IoData& estimation, const IoData& validation,
                                             int na_min, int na_max, int nb_min, int nb_max,
                                             int nk_min, int nk_max);

// MATLAB selstruc: kValidationLoss picks the smallest V; kAic the smallest V (1 + 2 d / N);
// kMdl the smallest V (1 + d log(N) / N), with N the number of validation samples.
enum class OrderCriterion { kValidationLoss, kAic, kMdl };
// @throws std::invalid_argument if candidates is empty or validation_samples < 1.
ArxCandidate SelectArxStructure(const std::vector<ArxCandidate>& candidates,
                                Eigen::Index validation_samples, OrderCriterion criterion);

}  // namespace rigloop::core
