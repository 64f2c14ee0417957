#include "core/model_selection.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace rigloop::core {

FitScores ScoreModel(const FittedModel& model, const IoData& data, InitialState initial) {
  const Eigen::MatrixXd sim = model.SimulateOutputs(data, initial);
  const Eigen::MatrixXd pred = model.PredictOutputs(data, initial);
  const Eigen::Index ny = data.ny();
  FitScores s;
  s.simulation_per_output.resize(ny);
  s.prediction1_per_output.resize(ny);
  s.r2_per_output.resize(ny);
  for (Eigen::Index j = 0; j < ny; ++j) {
    const Eigen::VectorXd y = data.outputs().col(j);
    s.simulation_per_output(j) = FitPercent(y, sim.col(j));
    s.prediction1_per_output(j) = FitPercent(y, pred.col(j));
    s.r2_per_output(j) = 100.0 * PaperRSquared(y, sim.col(j));
  }
  s.simulation = s.simulation_per_output.mean();
  s.prediction1 = s.prediction1_per_output.mean();
  s.r2_percent = s.r2_per_output.mean();
  return s;
}

std::string CandidateFit::StatusText() const {
  return failed ? std::string("failed") : ToString(summary.status);
}

std::vector<ModelSpec> CheckModelSpecs(const std::vector<std::string>& specs,
                                       const DataShape& shape) {
  std::vector<ModelSpec> out;
  out.reserve(specs.size());
  for (const std::string& text : specs) out.push_back(CheckModelSpec(text, shape));
  return out;
}

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Processor time since `start` (std::clock: the whole process, every thread), so that a fit's
// cost compares across machines and loads where its wall time does not.
double CpuSecondsSince(std::clock_t start) {
  return static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
}

FitScores NotScored(Eigen::Index ny) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  FitScores s{nan, nan, nan, Eigen::VectorXd::Constant(ny, nan), Eigen::VectorXd::Constant(ny, nan),
              Eigen::VectorXd::Constant(ny, nan)};
  return s;
}

}  // namespace

ModelSelection SelectModel(const std::vector<std::string>& specs, const IoData& estimation,
                           const IoData& validation, const ModelSelectionOptions& options) {
  if (specs.empty()) throw std::invalid_argument("model selection: no candidate structures");
  if (estimation.nu() != validation.nu() || estimation.ny() != validation.ny()) {
    throw std::invalid_argument("model selection: estimation and validation data differ in "
                                "their inputs or outputs");
  }
  // Every spec is checked before anything is fitted.
  std::vector<ModelSpec> parsed = CheckModelSpecs(specs, DataShape::Of(estimation));
  ModelSelection selection;
  for (ModelSpec& spec : parsed) {
    CandidateFit c;
    c.family = &FindModelFamily(spec);
    c.spec = std::move(spec);
    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpu_start = std::clock();
    try {
      FitResult fit = c.family->fit(c.spec, estimation, options.stop);
      c.model = std::move(fit.model);
      c.summary = fit.summary;
      c.summary.wall_s = SecondsSince(start);
      c.summary.cpu_s = CpuSecondsSince(cpu_start);
      c.estimation = ScoreModel(*c.model, estimation, options.scoring);
      c.validation = &validation == &estimation ? c.estimation
                                                : ScoreModel(*c.model, validation, options.scoring);
      c.criteria = ComputeInformationCriteria(c.summary.loss, estimation.samples(),
                                              c.model->NumParameters());
      if (!std::isfinite(c.validation.simulation)) {
        c.failed = true;
        c.failure = "the simulated validation output is not finite (unstable model)";
      }
    } catch (const EstimationStopped& e) {
      c.failed = true;
      c.failure = e.what();
      c.model.reset();
      c.summary.status = EstimationStatus::kStopped;
      c.summary.message = e.what();
      c.summary.wall_s = SecondsSince(start);
      c.summary.cpu_s = CpuSecondsSince(cpu_start);
      c.estimation = NotScored(estimation.ny());
      c.validation = NotScored(estimation.ny());
      selection.stopped = true;
    } catch (const std::exception& e) {
      c.failed = true;
      c.failure = e.what();
      if (!c.model) {
        c.estimation = NotScored(estimation.ny());
        c.validation = NotScored(estimation.ny());
        c.summary.wall_s = SecondsSince(start);
        c.summary.cpu_s = CpuSecondsSince(cpu_start);
      }
    }
    // Scoring is not interrupted from inside: a request during it is seen here.
    if (!selection.stopped && options.stop != nullptr && options.stop->load()) {
      selection.stopped = true;
    }
    if (options.on_fitted) options.on_fitted(c);
    selection.candidates.push_back(std::move(c));
    if (selection.stopped) break;
  }
  const auto& all = selection.candidates;
  selection.ranking.resize(all.size());
  std::iota(selection.ranking.begin(), selection.ranking.end(), std::size_t{0});
  const auto key = [&all](std::size_t i) {
    const double f = all[i].validation.simulation;
    return all[i].failed || !std::isfinite(f) ? -std::numeric_limits<double>::infinity() : f;
  };
  std::stable_sort(selection.ranking.begin(), selection.ranking.end(),
                   [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
  if (!selection.stopped && !all[selection.ranking[0]].failed) {
    selection.chosen = static_cast<int>(selection.ranking[0]);
  }
  return selection;
}

}  // namespace rigloop::core
