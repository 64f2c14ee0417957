#include "services/campaign/local_identifier.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "core/fit_metrics.hpp"
#include "core/io_data.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/state_space_pem.hpp"
#include "services/io/json_writer.hpp"

namespace rigloop::services {
namespace {

struct Spec {
  std::string family;
  std::vector<int> orders;
};

Spec ParseSpec(const std::string& text) {
  const auto colon = text.find(':');
  if (colon == std::string::npos || colon == 0) {
    throw std::invalid_argument("malformed model spec '" + text + "' (expected family:n1,n2,...)");
  }
  Spec spec;
  spec.family = text.substr(0, colon);
  std::istringstream in(text.substr(colon + 1));
  std::string cell;
  while (std::getline(in, cell, ',')) {
    char* end = nullptr;
    const long v = std::strtol(cell.c_str(), &end, 10);
    if (cell.empty() || *end != '\0' || v < 0) {
      throw std::invalid_argument("malformed model spec '" + text + "' (orders must be integers >= 0)");
    }
    spec.orders.push_back(static_cast<int>(v));
  }
  const std::vector<std::pair<std::string, std::size_t>> counts = {
      {"arx", 3}, {"armax", 4}, {"ararx", 4}, {"oe", 3}, {"bj", 5}, {"pem", 6}, {"ssest", 1}};
  const auto it = std::find_if(counts.begin(), counts.end(),
                               [&](const auto& c) { return c.first == spec.family; });
  if (it == counts.end()) {
    throw std::invalid_argument("unknown model family '" + spec.family + "' in '" + text +
                                "' (known: arx, armax, ararx, oe, bj, pem, ssest)");
  }
  if (spec.orders.size() != it->second) {
    throw std::invalid_argument("model spec '" + text + "' needs " + std::to_string(it->second) +
                                " orders");
  }
  return spec;
}

core::PolynomialOrders OrdersOf(const Spec& s) {
  const auto& o = s.orders;
  if (s.family == "arx") return core::PolynomialOrders::Arx(o[0], o[1], o[2]);
  if (s.family == "armax") return core::PolynomialOrders::Armax(o[0], o[1], o[2], o[3]);
  if (s.family == "ararx") return core::PolynomialOrders::Ararx(o[0], o[1], o[2], o[3]);
  if (s.family == "oe") return core::PolynomialOrders::Oe(o[0], o[1], o[2]);
  if (s.family == "bj") return core::PolynomialOrders::Bj(o[0], o[1], o[2], o[3], o[4]);
  return core::PolynomialOrders::Pem(o[0], o[1], o[2], o[3], o[4], o[5]);
}

void WriteVector(io::JsonWriter& json, const char* key, const Eigen::VectorXd& v) {
  json.Key(key);
  json.Value(v);
}

}  // namespace

void RequireValidCandidateSpecs(const std::vector<std::string>& specs) {
  for (const std::string& text : specs) {
    const Spec spec = ParseSpec(text);
    if (spec.family != "ssest") (void)OrdersOf(spec);  // the orders' own constraints
  }
}

IdentificationOutcome LocalIdentifier::Identify(const IdentificationJob& job) {
  if (!(job.sample_period_s > 0)) throw std::invalid_argument("identification: sample period must be > 0");
  if (job.input.size() != job.output.size() || job.input.size() < 16) {
    throw std::invalid_argument("identification: input and output must have equal length >= 16");
  }
  if (job.candidates.empty()) throw std::invalid_argument("identification: no candidate structures");
  std::vector<Spec> specs;
  for (const std::string& text : job.candidates) specs.push_back(ParseSpec(text));
  const Eigen::Index n = job.input.size();
  const Eigen::Index est_end = job.estimation_end > 0 ? job.estimation_end : n;
  const Eigen::Index val_end = job.validation_end > 0 ? job.validation_end : n;
  const core::Detrend detrend = core::DetrendFromString(job.detrend);
  const core::IoData all =
      core::IoData::Siso(job.input, job.output, job.sample_period_s).Detrended(detrend);
  const core::IoData est = all.Range(job.estimation_begin, est_end);
  const core::IoData val = all.Range(job.validation_begin, val_end);
  const Eigen::VectorXd y_est = est.output(0), y_val = val.output(0);

  IdentificationOutcome outcome;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const Spec& spec = specs[i];
    CandidateResult r;
    r.spec = job.candidates[i];
    r.structure = spec.family;
    r.orders = spec.orders;
    const auto start = std::chrono::steady_clock::now();
    try {
      Eigen::VectorXd sim_est, sim_val, p1_est, p1_val;
      std::ostringstream json_text;
      io::JsonWriter json(json_text, 0);
      json.BeginObject().Field("spec", r.spec).Field("structure", r.structure);
      Eigen::Index parameters = 0;
      if (spec.family == "ssest") {
        core::SubspaceOptions sub;
        sub.order = spec.orders[0];
        core::StateSpacePemOptions pem;
        const core::StateSpacePemResult fit =
            core::EstimateStateSpacePem(est.inputs(), est.outputs(), sub, pem, job.sample_period_s);
        r.status = core::ToString(fit.summary.status);
        r.iterations = fit.summary.iterations;
        r.loss = fit.summary.loss;
        parameters = fit.free_parameters;
        const core::StateSpaceModel& m = fit.model;
        core::StateSpaceModel from_rest = m;  // the validation range starts elsewhere
        from_rest.set_x0(Eigen::VectorXd::Zero(m.order()));
        sim_est = m.Simulate(est.inputs()).col(0);
        sim_val = from_rest.Simulate(val.inputs()).col(0);
        p1_est = m.Predict(est.inputs(), est.outputs(), 1).col(0);
        p1_val = from_rest.Predict(val.inputs(), val.outputs(), 1).col(0);
        r.coefficients.kind = ModelCoefficients::Kind::kStateSpace;
        r.coefficients.ts = job.sample_period_s;
        r.coefficients.ss_a = m.a();
        r.coefficients.ss_b = m.b();
        r.coefficients.ss_c = m.c();
        r.coefficients.ss_d = m.d();
        r.coefficients.ss_k = m.k();
        r.coefficients.x0 = m.x0();
        json.Key("A").Matrix(m.a()).Key("B").Matrix(m.b()).Key("C").Matrix(m.c());
        json.Key("D").Matrix(m.d()).Key("K").Matrix(m.k());
      } else {
        const core::PolynomialOrders orders = OrdersOf(spec);
        orders.Validate(1, est.samples());
        const core::PolynomialEstimate fit = spec.family == "arx"
                                                 ? core::EstimateArx(est, orders)
                                                 : core::EstimatePem(est, orders);
        r.status = core::ToString(fit.summary.status);
        r.message = fit.summary.BriefReport();
        r.iterations = fit.summary.iterations;
        r.loss = fit.summary.loss;
        r.noise_variance = fit.model.noise_variance();
        parameters = fit.model.NumParameters();
        const core::PolynomialModel& m = fit.model;
        sim_est = m.Simulate(est.inputs());
        sim_val = m.Simulate(val.inputs());
        p1_est = m.Predict(y_est, est.inputs(), 1);
        p1_val = m.Predict(y_val, val.inputs(), 1);
        r.coefficients.kind = ModelCoefficients::Kind::kPolynomial;
        r.coefficients.ts = job.sample_period_s;
        r.coefficients.a = m.a();
        r.coefficients.b = m.b();
        r.coefficients.c = m.c();
        r.coefficients.d = m.d();
        r.coefficients.f = m.f();
        r.coefficients.nk = m.nk();
        json.Field("nk", m.nk());
        WriteVector(json, "A", m.a());
        WriteVector(json, "B", m.b());
        WriteVector(json, "C", m.c());
        WriteVector(json, "D", m.d());
        WriteVector(json, "F", m.f());
      }
      r.fit_simulation_estimation = core::FitPercent(y_est, sim_est);
      r.fit_simulation_validation = core::FitPercent(y_val, sim_val);
      r.fit_prediction1_estimation = core::FitPercent(y_est, p1_est);
      r.fit_prediction1_validation = core::FitPercent(y_val, p1_val);
      r.r2_validation = core::PaperRSquared(y_val, sim_val);
      const core::InformationCriteria ic =
          core::ComputeInformationCriteria(r.loss, est.samples(), parameters);
      r.aic = ic.aic;
      r.aicc = ic.aicc;
      r.bic = ic.bic;
      r.fpe = ic.fpe;
      json.Field("status", r.status)
          .Field("fit_simulation_validation_percent", r.fit_simulation_validation)
          .Field("fit_prediction1_validation_percent", r.fit_prediction1_validation)
          .Field("r2_validation", r.r2_validation)
          .Field("loss", r.loss)
          .Field("ts", job.sample_period_s)
          .EndObject();
      r.json = json_text.str();
      if (!std::isfinite(r.fit_simulation_validation)) {
        r.status = "failed";
        r.message = "the simulated validation output is not finite (unstable model)";
      }
    } catch (const std::exception& e) {
      r.status = "failed";
      r.message = e.what();
      r.coefficients = {};
    }
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    outcome.models.push_back(std::move(r));
  }
  std::vector<int> order(outcome.models.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const auto& ma = outcome.models[static_cast<std::size_t>(a)];
    const auto& mb = outcome.models[static_cast<std::size_t>(b)];
    const bool ua = ma.status != "failed", ub = mb.status != "failed";
    if (ua != ub) return ua;
    return ma.fit_simulation_validation > mb.fit_simulation_validation;
  });
  for (int i : order) {
    outcome.ranking.push_back(outcome.models[static_cast<std::size_t>(i)].spec);
  }
  if (!order.empty() && outcome.models[static_cast<std::size_t>(order[0])].status != "failed") {
    outcome.chosen = order[0];
  } else {
    outcome.error = "no candidate structure could be fitted";
  }
  return outcome;
}

}  // namespace rigloop::services
