// The JSON model object of "rigloop.identify/1": one fitted candidate with its family's fields,
// scores and information criteria. `rigloop identify` writes one per candidate; a campaign
// writes its chosen model's as DIR/model.json, so both read alike.
#pragma once

#include <string>

#include "core/model_family.hpp"
#include "core/model_selection.hpp"
#include "services/io/json_writer.hpp"

namespace rigloop::services::io {

// core::ModelWriter onto a JsonWriter positioned inside an object.
class JsonModelWriter final : public core::ModelWriter {
 public:
  explicit JsonModelWriter(JsonWriter& json) : json_(json) {}
  void Integer(std::string_view key, std::int64_t value) override;
  void Number(std::string_view key, double value) override;
  void Text(std::string_view key, std::string_view value) override;
  void Vector(std::string_view key, const Eigen::VectorXd& value) override;
  void Matrix(std::string_view key, const Eigen::MatrixXd& value) override;
  void Integers(std::string_view key, const std::vector<int>& values) override;
  void Vectors(std::string_view key, const std::vector<Eigen::VectorXd>& values) override;
  void BeginGroup(std::string_view key) override;
  void EndGroup() override;

 private:
  JsonWriter& json_;
};

// {"spec", "structure", <family fields>, "noise_variance", "loss", "iterations", "status",
//  ["message" when failed], "fit": {"estimation": {"simulation", "prediction1"}, "validation":
//  {...}}, "r2_percent": {"estimation", "validation"}, "aic", "aicc", "bic", "fpe", "wall_s",
//  "cpu_s"}.
// With several outputs the scores are arrays, one entry per output.
void WriteCandidateJson(JsonWriter& json, const core::CandidateFit& candidate);

// The same object as one line of text.
std::string CandidateJson(const core::CandidateFit& candidate);

}  // namespace rigloop::services::io
