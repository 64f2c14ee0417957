#include "services/campaign/local_identifier.hpp"

#include <stdexcept>

#include "core/io_data.hpp"
#include "core/model_selection.hpp"
#include "services/io/model_json.hpp"

namespace rigloop::services {
namespace {

ModelCoefficients CoefficientsOf(const core::FittedModel& model, double ts) {
  const core::LinearDynamics g = model.Dynamics();
  ModelCoefficients k;
  k.ts = ts;
  if (g.polynomial) {
    const core::PolynomialModel& m = *g.polynomial;
    k.kind = ModelCoefficients::Kind::kPolynomial;
    k.a = m.a();
    k.b = m.b();
    k.c = m.c();
    k.d = m.d();
    k.f = m.f();
    k.nk = m.nk();
  } else if (g.state_space) {
    const core::StateSpaceModel& m = *g.state_space;
    k.kind = ModelCoefficients::Kind::kStateSpace;
    k.ss_a = m.a();
    k.ss_b = m.b();
    k.ss_c = m.c();
    k.ss_d = m.d();
    k.ss_k = m.k();
    k.x0 = m.x0();
  }
  return k;
}

CandidateResult ResultOf(const core::CandidateFit& c, double ts) {
  CandidateResult r;
  r.spec = c.spec.text;
  r.structure = c.spec.family;
  r.orders = c.spec.orders;
  r.status = c.StatusText();
  r.message = c.failed ? c.failure : c.summary.BriefReport();
  r.fit_simulation_estimation = c.estimation.simulation;
  r.fit_prediction1_estimation = c.estimation.prediction1;
  r.fit_simulation_validation = c.validation.simulation;
  r.fit_prediction1_validation = c.validation.prediction1;
  r.r2_validation = c.validation.r2_percent / 100.0;
  r.loss = c.summary.loss;
  r.aic = c.criteria.aic;
  r.aicc = c.criteria.aicc;
  r.bic = c.criteria.bic;
  r.fpe = c.criteria.fpe;
  r.iterations = c.summary.iterations;
  r.wall_s = c.summary.wall_s;
  r.json = io::CandidateJson(c);
  if (c.model) r.noise_variance = c.model->NoiseVariance();
  if (!c.failed) {
    try {
      r.coefficients = CoefficientsOf(*c.model, ts);
    } catch (const std::invalid_argument& e) {
      r.status = "failed";
      r.message = e.what();
    }
  }
  return r;
}

}  // namespace

IdentificationOutcome LocalIdentifier::Identify(const IdentificationJob& job) {
  if (!(job.sample_period_s > 0)) throw std::invalid_argument("identification: sample period must be > 0");
  if (job.input.size() != job.output.size() || job.input.size() < 16) {
    throw std::invalid_argument("identification: input and output must have equal length >= 16");
  }
  if (job.candidates.empty()) throw std::invalid_argument("identification: no candidate structures");
  const Eigen::Index n = job.input.size();
  const Eigen::Index est_end = job.estimation_end > 0 ? job.estimation_end : n;
  const Eigen::Index val_end = job.validation_end > 0 ? job.validation_end : n;
  const core::Detrend detrend = core::DetrendFromString(job.detrend);
  const core::IoData all =
      core::IoData::Siso(job.input, job.output, job.sample_period_s).Detrended(detrend);
  core::ModelSelectionOptions options;
  options.scoring = core::InitialState::kZero;
  options.stop = stop_;
  const core::ModelSelection selection =
      core::SelectModel(job.candidates, all.Range(job.estimation_begin, est_end),
                        all.Range(job.validation_begin, val_end), options);
  if (selection.stopped) {
    throw IdentificationStopped("while " + selection.candidates.back().spec.text +
                                " was fitted (candidate " +
                                std::to_string(selection.candidates.size()) + " of " +
                                std::to_string(job.candidates.size()) + ")");
  }

  IdentificationOutcome outcome;
  for (const core::CandidateFit& c : selection.candidates) {
    outcome.models.push_back(ResultOf(c, job.sample_period_s));
  }
  // A model whose G cannot be built (ResultOf) is as failed as one whose fit failed.
  for (std::size_t i : selection.ranking) {
    if (outcome.chosen < 0 && outcome.models[i].status != "failed") outcome.chosen = static_cast<int>(i);
  }
  std::vector<std::size_t> ranking = selection.ranking;
  std::stable_partition(ranking.begin(), ranking.end(),
                        [&](std::size_t i) { return outcome.models[i].status != "failed"; });
  for (std::size_t i : ranking) outcome.ranking.push_back(outcome.models[i].spec);
  if (outcome.chosen < 0) outcome.error = "no candidate structure could be fitted";
  return outcome;
}

}  // namespace rigloop::services
