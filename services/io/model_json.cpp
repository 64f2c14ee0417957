#include "services/io/model_json.hpp"

#include <sstream>

namespace rigloop::services::io {

void JsonModelWriter::Integer(std::string_view key, std::int64_t value) { json_.Field(key, value); }
void JsonModelWriter::Number(std::string_view key, double value) { json_.Field(key, value); }
void JsonModelWriter::Text(std::string_view key, std::string_view value) {
  json_.Key(key).Value(value);
}
void JsonModelWriter::Vector(std::string_view key, const Eigen::VectorXd& value) {
  json_.Key(key).Value(value);
}
void JsonModelWriter::Matrix(std::string_view key, const Eigen::MatrixXd& value) {
  json_.Key(key).Matrix(value);
}
void JsonModelWriter::Integers(std::string_view key, const std::vector<int>& values) {
  json_.Key(key).BeginArray();
  for (int v : values) json_.Value(v);
  json_.EndArray();
}
void JsonModelWriter::Vectors(std::string_view key, const std::vector<Eigen::VectorXd>& values) {
  json_.Key(key).BeginArray();
  for (const Eigen::VectorXd& v : values) json_.Value(v);
  json_.EndArray();
}
void JsonModelWriter::BeginGroup(std::string_view key) { json_.Key(key).BeginObject(); }
void JsonModelWriter::EndGroup() { json_.EndObject(); }

namespace {

void WriteScores(JsonWriter& json, const char* key, const core::FitScores& s) {
  json.Key(key).BeginObject();
  if (s.simulation_per_output.size() > 1) {
    json.Field("simulation", s.simulation_per_output);
    json.Field("prediction1", s.prediction1_per_output);
  } else {
    json.Field("simulation", s.simulation);
    json.Field("prediction1", s.prediction1);
  }
  json.EndObject();
}

}  // namespace

void WriteCandidateJson(JsonWriter& json, const core::CandidateFit& c) {
  json.BeginObject();
  json.Field("spec", c.spec.text);
  if (c.model) {
    json.Field("structure", c.model->Structure());
    JsonModelWriter fields(json);
    c.model->Write(fields);
    json.Field("noise_variance", c.model->NoiseVariance());
  } else {
    json.Key("structure").Null();
  }
  json.Field("loss", c.summary.loss);
  json.Field("iterations", c.summary.iterations);
  json.Field("status", c.StatusText());
  if (c.failed) json.Field("message", c.failure);
  json.Key("fit").BeginObject();
  WriteScores(json, "estimation", c.estimation);
  WriteScores(json, "validation", c.validation);
  json.EndObject();
  json.Key("r2_percent").BeginObject();
  if (c.estimation.r2_per_output.size() > 1) {
    json.Field("estimation", c.estimation.r2_per_output);
    json.Field("validation", c.validation.r2_per_output);
  } else {
    json.Field("estimation", c.estimation.r2_percent);
    json.Field("validation", c.validation.r2_percent);
  }
  json.EndObject();
  json.Field("aic", c.criteria.aic);
  json.Field("aicc", c.criteria.aicc);
  json.Field("bic", c.criteria.bic);
  json.Field("fpe", c.criteria.fpe);
  json.Field("wall_s", c.summary.wall_s);
  json.Field("cpu_s", c.summary.cpu_s);
  json.EndObject();
}

std::string CandidateJson(const core::CandidateFit& candidate) {
  std::ostringstream text;
  JsonWriter json(text, 0);
  WriteCandidateJson(json, candidate);
  return text.str();
}

}  // namespace rigloop::services::io
