// Model selection: fit each candidate structure on the estimation data, score it on the
// estimation and validation data, and rank the candidates by validation simulation fit (MATLAB
// `compare` with k = inf), best first. `rigloop identify` and a campaign's identification (in
// process and in the identifier node) both select through SelectModel.
//
// Scores, per output column j (the scalars are their means over the outputs):
//   fit_j = 100 (1 - |y_j - yhat_j| / |y_j - mean(y_j)|)  (simulation, k = inf; and 1-step)
//   R^2_j = 100 (1 - sum (y_j - yhat_j)^2 / sum y_j^2)     (simulation; the seed paper's R^2)
// Information criteria from the estimation loss, N estimation samples and the model's d.
// A candidate whose estimator throws, or whose simulated validation output is not finite (an
// unstable model), is failed: it keeps its message, ranks last and is never chosen.
// A stop request (ModelSelectionOptions::stop) ends the candidate being fitted with status
// kStopped (failed, no model) and fits none after it: the selection is `stopped`.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/fit_metrics.hpp"
#include "core/io_data.hpp"
#include "core/model_family.hpp"

namespace rigloop::core {

struct FitScores {
  double simulation = 0.0;   // fit %, free run
  double prediction1 = 0.0;  // fit %, one step ahead
  double r2_percent = 0.0;   // R^2 of the free run, %
  // One entry per output (size ny); the scalars above are their means.
  Eigen::VectorXd simulation_per_output, prediction1_per_output, r2_per_output;
};

// Scores `model` on `data`, from rest or from the initial state fitted to the segment.
FitScores ScoreModel(const FittedModel& model, const IoData& data, InitialState initial);

struct CandidateFit;

struct ModelSelectionOptions {
  // The initial state of the scores: kEstimate (MATLAB compare's default) removes the start-up
  // transient of a validation segment that starts mid-record; kZero scores from rest, as a
  // drive played from rest meets the model.
  InitialState scoring = InitialState::kEstimate;
  // Called after each candidate is fitted and scored (progress reports); may be empty.
  std::function<void(const CandidateFit&)> on_fitted;
  // Passed to every family's fit (model_family.hpp), read inside the estimators' long loops;
  // null: never stopped.
  const StopFlag* stop = nullptr;
};

struct CandidateFit {
  ModelSpec spec;
  const ModelFamily* family = nullptr;
  std::unique_ptr<FittedModel> model;  // null when failed before a model existed
  EstimationSummary summary;           // wall_s: the fit alone, not the scoring
  bool failed = false;
  std::string failure;                 // why, when failed
  FitScores estimation, validation;
  InformationCriteria criteria;

  // "failed" (stopped ones too) or the estimator's status ("converged", "max_iterations", ...).
  std::string StatusText() const;
};

struct ModelSelection {
  std::vector<CandidateFit> candidates;  // in the order of the specs
  std::vector<std::size_t> ranking;      // indices, best validation simulation fit first
  int chosen = -1;                       // the best candidate that did not fail; -1: none
  // A stop request ended it: the last candidate has status kStopped, the later specs have no
  // entry, and chosen is -1 (a partial selection is no choice).
  bool stopped = false;
};

// Every spec parsed and checked against data of `shape`, in order.
// @throws std::invalid_argument naming the first bad spec (nothing is fitted).
std::vector<ModelSpec> CheckModelSpecs(const std::vector<std::string>& specs,
                                       const DataShape& shape);

// @pre estimation and validation have the same inputs and outputs. Passing the same object as
// both (no separate validation data) scores each model once and copies the scores.
// @throws std::invalid_argument if `specs` is empty or a spec does not pass CheckModelSpecs on
//         `estimation` (before anything is fitted). Estimator failures are results (failed),
//         and so is a stop request (stopped).
ModelSelection SelectModel(const std::vector<std::string>& specs, const IoData& estimation,
                           const IoData& validation, const ModelSelectionOptions& options = {});

}  // namespace rigloop::core
