#include "services/messages/identification_codec.hpp"

#include <span>

#include "core/checksum.hpp"

namespace rigloop::services {
namespace {

std::vector<double> ToStd(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

Eigen::VectorXd FromStd(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> RowMajor(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  out.reserve(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  }
  return out;
}

Eigen::MatrixXd FromRowMajor(const std::vector<double>& v, std::size_t rows, std::size_t cols,
                             const char* name) {
  if (v.size() != rows * cols) {
    throw MessageRejected(std::string("model matrix ") + name + " has " +
                          std::to_string(v.size()) + " entries for " + std::to_string(rows) +
                          "x" + std::to_string(cols));
  }
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < cols; ++c) m(r, c) = v[r * cols + c];
  }
  return m;
}

std::uint64_t JobChecksum(const std::vector<double>& input, const std::vector<double>& output) {
  std::vector<double> both(input);
  both.insert(both.end(), output.begin(), output.end());
  return core::SampleChecksum(std::span<const double>(both.data(), both.size()));
}

}  // namespace

msg::IdentificationRequest ToMessage(const IdentificationJob& job) {
  msg::IdentificationRequest message;
  message.rig_id(job.rig_id);
  message.campaign_id(job.campaign_id);
  message.request_id(job.request_id);
  message.sample_period_s(job.sample_period_s);
  message.samples(static_cast<std::uint64_t>(job.input.size()));
  message.input(ToStd(job.input));
  message.output(ToStd(job.output));
  message.checksum(JobChecksum(message.input(), message.output()));
  message.candidates(job.candidates);
  message.estimation_begin(static_cast<std::uint64_t>(job.estimation_begin));
  message.estimation_end(static_cast<std::uint64_t>(job.estimation_end));
  message.validation_begin(static_cast<std::uint64_t>(job.validation_begin));
  message.validation_end(static_cast<std::uint64_t>(job.validation_end));
  message.detrend(job.detrend);
  return message;
}

IdentificationJob FromMessage(const msg::IdentificationRequest& message) {
  const std::string id = "identification request " + std::to_string(message.request_id()) +
                         " (campaign " + message.campaign_id() + ")";
  if (message.input().size() != message.samples() ||
      message.output().size() != message.samples()) {
    throw MessageRejected(id + " length mismatch: " + std::to_string(message.input().size()) +
                          " inputs, " + std::to_string(message.output().size()) +
                          " outputs for " + std::to_string(message.samples()) + " samples");
  }
  if (JobChecksum(message.input(), message.output()) != message.checksum()) {
    throw MessageRejected(id + " checksum mismatch");
  }
  IdentificationJob job;
  job.rig_id = message.rig_id();
  job.campaign_id = message.campaign_id();
  job.request_id = message.request_id();
  job.sample_period_s = message.sample_period_s();
  job.input = FromStd(message.input());
  job.output = FromStd(message.output());
  job.candidates = message.candidates();
  job.estimation_begin = static_cast<Eigen::Index>(message.estimation_begin());
  job.estimation_end = static_cast<Eigen::Index>(message.estimation_end());
  job.validation_begin = static_cast<Eigen::Index>(message.validation_begin());
  job.validation_end = static_cast<Eigen::Index>(message.validation_end());
  job.detrend = message.detrend();
  return job;
}

msg::ModelUpdate ToMessage(const IdentificationOutcome& outcome, const std::string& rig_id,
                           const std::string& campaign_id, std::uint32_t request_id) {
  msg::ModelUpdate message;
  message.rig_id(rig_id);
  message.campaign_id(campaign_id);
  message.request_id(request_id);
  message.ranking(outcome.ranking);
  message.chosen(outcome.chosen);
  message.error(outcome.error);
  for (const CandidateResult& model : outcome.models) {
    msg::ModelEntry entry;
    entry.spec(model.spec);
    entry.structure(model.structure);
    entry.orders(std::vector<int32_t>(model.orders.begin(), model.orders.end()));
    const ModelCoefficients& k = model.coefficients;
    entry.nk(k.nk);
    if (k.kind == ModelCoefficients::Kind::kPolynomial) {
      entry.a(ToStd(k.a));
      entry.b(ToStd(k.b));
      entry.c(ToStd(k.c));
      entry.d(ToStd(k.d));
      entry.f(ToStd(k.f));
    } else if (k.kind == ModelCoefficients::Kind::kStateSpace) {
      entry.nx(static_cast<uint32_t>(k.ss_a.rows()));
      entry.nu(static_cast<uint32_t>(k.ss_b.cols()));
      entry.ny(static_cast<uint32_t>(k.ss_c.rows()));
      entry.ss_a(RowMajor(k.ss_a));
      entry.ss_b(RowMajor(k.ss_b));
      entry.ss_c(RowMajor(k.ss_c));
      entry.ss_d(RowMajor(k.ss_d));
      entry.ss_k(RowMajor(k.ss_k));
      entry.x0(ToStd(k.x0));
    }
    entry.json(model.json);
    msg::ModelMetrics& m = entry.metrics();
    m.fit_simulation_estimation(model.fit_simulation_estimation);
    m.fit_prediction1_estimation(model.fit_prediction1_estimation);
    m.fit_simulation_validation(model.fit_simulation_validation);
    m.fit_prediction1_validation(model.fit_prediction1_validation);
    m.r2_validation(model.r2_validation);
    m.loss(model.loss);
    m.noise_variance(model.noise_variance);
    m.aic(model.aic);
    m.aicc(model.aicc);
    m.bic(model.bic);
    m.fpe(model.fpe);
    m.iterations(static_cast<uint32_t>(model.iterations));
    m.status(model.status + (model.message.empty() ? "" : ": " + model.message));
    m.wall_s(model.wall_s);
    message.models().push_back(std::move(entry));
  }
  return message;
}

IdentificationOutcome FromMessage(const msg::ModelUpdate& message) {
  IdentificationOutcome outcome;
  outcome.ranking = message.ranking();
  outcome.chosen = message.chosen();
  outcome.error = message.error();
  if (outcome.chosen >= static_cast<int>(message.models().size())) {
    throw MessageRejected("model update chooses model " + std::to_string(outcome.chosen) +
                          " of " + std::to_string(message.models().size()));
  }
  for (const msg::ModelEntry& entry : message.models()) {
    CandidateResult model;
    model.spec = entry.spec();
    model.structure = entry.structure();
    model.orders.assign(entry.orders().begin(), entry.orders().end());
    ModelCoefficients& k = model.coefficients;
    k.nk = entry.nk();
    if (!entry.a().empty()) {
      k.kind = ModelCoefficients::Kind::kPolynomial;
      k.a = FromStd(entry.a());
      k.b = FromStd(entry.b());
      k.c = FromStd(entry.c());
      k.d = FromStd(entry.d());
      k.f = FromStd(entry.f());
    } else if (entry.nx() > 0) {
      k.kind = ModelCoefficients::Kind::kStateSpace;
      k.ss_a = FromRowMajor(entry.ss_a(), entry.nx(), entry.nx(), "A");
      k.ss_b = FromRowMajor(entry.ss_b(), entry.nx(), entry.nu(), "B");
      k.ss_c = FromRowMajor(entry.ss_c(), entry.ny(), entry.nx(), "C");
      k.ss_d = FromRowMajor(entry.ss_d(), entry.ny(), entry.nu(), "D");
      if (!entry.ss_k().empty()) k.ss_k = FromRowMajor(entry.ss_k(), entry.nx(), entry.ny(), "K");
      k.x0 = FromStd(entry.x0());
    }
    model.json = entry.json();
    const msg::ModelMetrics& m = entry.metrics();
    model.fit_simulation_estimation = m.fit_simulation_estimation();
    model.fit_prediction1_estimation = m.fit_prediction1_estimation();
    model.fit_simulation_validation = m.fit_simulation_validation();
    model.fit_prediction1_validation = m.fit_prediction1_validation();
    model.r2_validation = m.r2_validation();
    model.loss = m.loss();
    model.noise_variance = m.noise_variance();
    model.aic = m.aic();
    model.aicc = m.aicc();
    model.bic = m.bic();
    model.fpe = m.fpe();
    model.iterations = static_cast<int>(m.iterations());
    // The wire carries "status" or "status: message" (see ToMessage).
    const std::string& status = m.status();
    const auto colon = status.find(": ");
    model.status = status.substr(0, colon);
    if (colon != std::string::npos) model.message = status.substr(colon + 2);
    model.wall_s = m.wall_s();
    outcome.models.push_back(std::move(model));
  }
  return outcome;
}

}  // namespace rigloop::services
