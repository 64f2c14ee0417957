// State-space prediction-error identification (the paper's PEM(n), MATLAB's pem(data, n) /
// ssest): refines an innovations-form model, usually the subspace estimate, by minimising
// the one-step prediction errors with Levenberg-Marquardt (core/levenberg_marquardt.hpp).
//
// Predictor: xh(t+1) = (A - K C) xh + (B - K D) u + K y,  yh = C xh + D u,  xh(0) = x0;
//   e(t) = y(t) - yh(t).
// Criterion: V(theta) = log det((1/N) sum e e') (for one output the same minimiser as the mean
// square); the reported loss is det((1/N) sum e e') (mean e^2 for SISO), as MATLAB's.
// Parameters: all entries of A, B, C, and optionally D, K, x0 ("free" parameterisation). A
// similarity transform x -> T x leaves the predictor unchanged, so each step is restricted to
// the orthogonal complement of the similarity directions at the current point (data-driven
// local coordinates, McKelvey 1995). The Jacobian is exact: J'J and J'e come from the
// predictor's sensitivity equations run for every local direction, or, when A - K C has a
// well-conditioned eigenvector basis, from one first-order filter per mode of A - K C and
// signal of [xh; u; y] (the same sums but for rounding, about 9x fewer operations for n = 8,
// 2x2). Steps that make A - K C unstable are rejected.
// Minimiser (levenberg_marquardt.hpp): the Gauss-Newton model of the whitened sum of squares
// sum e' Lambda^-1 e at the current Lambda; damping from mu = 1e-3, times 10 on a rejected step
// (at most 12 in a row, then status no_progress), divided by 10 (>= 1e-9) on an accepted one;
// converged when two accepted steps in a row lower V by less than `tolerance` relative to
// max(1, |V|). An iteration is one Gauss-Newton model with its damped retries.
//
// Shapes: u is N x nu, y is N x ny as for StateSpaceModel.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/estimation_result.hpp"
#include "core/state_space_model.hpp"
#include "core/state_space_subspace.hpp"

namespace rigloop::core {

struct StateSpacePemOptions {
  int max_iterations = 50;  // Gauss-Newton models (linearisations), each with its damped retries
  double tolerance = 1e-7;  // stop when the criterion improves by less than this (relative)
  bool estimate_d = false;  // else D stays as in the initial model
  bool estimate_k = true;   // false: output-error model, K stays as given (usually 0)
  bool estimate_x0 = true;  // else x0 stays as in the initial model
  // The Gauss-Newton model from the modal pass (first-order filters per mode of A - K C) where
  // the eigenvectors of A - K C are well conditioned, else from the direct pass (the
  // sensitivities of every local direction); false: always the direct pass. Both give the same
  // J'J and gradient but for rounding.
  bool modal_sensitivities = true;
  // Read before every minimiser iteration: when set, the fit throws EstimationStopped
  // (estimation_result.hpp). Null: never stopped.
  const StopFlag* stop = nullptr;
  bool Validate(std::string* error) const;
};

// summary.initial_loss / loss: det((1/N) sum e e') of the initial model / of the result (the
// latter never larger).
struct StateSpacePemResult {
  EstimationSummary summary;
  Eigen::Index free_parameters = 0;  // local dimension (parameters minus similarity)
  int modal_linearizations = 0;  // Gauss-Newton models from the modal pass (the rest: direct)
  StateSpaceModel model;
};

// @pre initial's predictor A - K C is stable (else K is reset to 0 first, and A must be).
// @throws std::invalid_argument if u, y do not fit the model's inputs and outputs, are shorter
//         than the number of parameters, hold NaN/inf, or the options are invalid.
StateSpacePemResult RefineStateSpacePem(const StateSpaceModel& initial, const Eigen::MatrixXd& u,
                                        const Eigen::MatrixXd& y,
                                        const StateSpacePemOptions& options = {});

// ssest: subspace estimate of order subspace.order (with subspace.feedthrough deciding D),
// then RefineStateSpacePem. The subspace result is returned through *start when not null.
// subspace.stop and options.stop are read by their own stages.
StateSpacePemResult EstimateStateSpacePem(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                          const SubspaceOptions& subspace,
                                          StateSpacePemOptions options = {}, double ts = 1.0,
                                          SubspaceResult* start = nullptr);

}  // namespace rigloop::core
