// The outcome of an estimator: a model (or none), how the optimisation ended and a one-paragraph
// report. A numerical outcome, not an exception: a fit that stops at the iteration limit still
// returns its best model with status kMaxIterations.
#pragma once

#include <atomic>
#include <stdexcept>
#include <string>

namespace rigloop::core {

enum class EstimationStatus {
  kConverged,        // a tolerance was met
  kMaxIterations,    // stopped at the iteration limit; the model is the best one found
  kNoProgress,       // no step reduces the loss any more (numerically at a minimum or stuck)
  kIllConditioned,   // the normal matrix is singular: the parameters are not identifiable
  kStopped,          // a stop request ended the fit (StopFlag below); there is no model
};

std::string ToString(EstimationStatus status);

// A cooperative stop request for a long fit: the caller owns the flag (a command's SIGINT/SIGTERM
// handler sets it), an estimator's options hold a pointer to it, null by default (never asked).
// The estimators read it between blocks of their long loops (the regression and Gram sums, each
// minimiser iteration, each subspace pass), so a fit of any size stops within one block's work;
// nothing else changes, so a fit that is never stopped gives the same numbers bit for bit.
using StopFlag = std::atomic<bool>;

// Thrown out of an estimator's loops when *stop became true, through whatever starts and passes
// it was in (a minimiser inside a second start inside a coarse-to-fine pass has no status of its
// own to end with); model selection (core/model_selection.hpp) turns it into kStopped.
class EstimationStopped : public std::runtime_error {
 public:
  EstimationStopped() : std::runtime_error("stopped by request") {}
};

// @throws EstimationStopped if stop is not null and set.
inline void ThrowIfStopped(const StopFlag* stop) {
  if (stop != nullptr && stop->load(std::memory_order_relaxed)) throw EstimationStopped();
}

// Common fields of every estimator's result; the model-specific result holds one of these.
struct EstimationSummary {
  EstimationStatus status = EstimationStatus::kConverged;
  std::string method;          // "ARX (QR least squares)", "PEM (Levenberg-Marquardt)", ...
  std::string message;         // why it stopped, in words
  int iterations = 0;          // optimiser iterations (0 for a direct method)
  int starts = 1;              // initial points tried
  double initial_loss = 0.0;   // V at the start, (1/N) sum e^2
  double loss = 0.0;           // V at the end
  double wall_s = 0.0;         // wall-clock time of the estimation
  double cpu_s = 0.0;          // processor time of the estimation (every thread of the process)

  // "PEM (Levenberg-Marquardt): converged after 12 iterations (1 start), loss 0.0123 (from
  // 0.0456): relative loss decrease below 1e-10".
  std::string BriefReport() const;
};

}  // namespace rigloop::core
