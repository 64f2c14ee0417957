#include "services/cli/identify_state_space.hpp"

#include <charconv>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/hammerstein_wiener.hpp"
#include "core/state_space_model.hpp"
#include "core/state_space_pem.hpp"
#include "core/state_space_subspace.hpp"

namespace rigloop::services::cli {
namespace {

// "family:a,b,key=value,..." split into integers (before any key) and key=value options.
struct RawSpec {
  std::vector<int> orders;
  std::vector<std::pair<std::string, std::string>> options;
};

RawSpec Split(const ModelSpec& spec, const std::string& usage) {
  const auto bad = [&](const std::string& why) {
    return std::invalid_argument("model spec '" + spec.text + "': " + why + " (" + usage + ")");
  };
  RawSpec raw;
  const std::size_t colon = spec.text.find(':');
  std::string_view rest = std::string_view(spec.text).substr(colon + 1);
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view field = rest.substr(0, comma);
    const std::size_t eq = field.find('=');
    if (eq != std::string_view::npos) {
      raw.options.emplace_back(std::string(field.substr(0, eq)), std::string(field.substr(eq + 1)));
    } else {
      if (!raw.options.empty()) throw bad("orders must come before options");
      int v = 0;
      const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
      if (field.empty() || ec != std::errc() || ptr != field.data() + field.size() || v < 0) {
        throw bad("'" + std::string(field) + "' is not a non-negative integer");
      }
      raw.orders.push_back(v);
    }
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return raw;
}

int ParseInt(const ModelSpec& spec, const std::string& key, const std::string& text) {
  int v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || v < 0) {
    throw std::invalid_argument("model spec '" + spec.text + "': " + key + "=" + text +
                                " is not a non-negative integer");
  }
  return v;
}

constexpr const char* kSsUsage = "ss:n[,horizon=i][,weighting=n4sid|moesp|cva][,feedthrough=0|1]";
constexpr const char* kSsestUsage = "ssest:n[,horizon=i][,weighting=...][,feedthrough=0|1]";
constexpr const char* kHwUsage =
    "hw:nb,nf,nk[,in=NL][,out=NL], NL = none|sat|deadzone|pwl:K|poly:K|sigmoid:K";

core::SubspaceOptions SubspaceFromSpec(const ModelSpec& spec, const char* usage) {
  const RawSpec raw = Split(spec, usage);
  if (raw.orders.size() != 1) {
    throw std::invalid_argument("model spec '" + spec.text + "' needs 1 order (" + usage + ")");
  }
  core::SubspaceOptions o;
  o.order = raw.orders[0];
  if (o.order < 1) {
    throw std::invalid_argument("model spec '" + spec.text + "': order must be >= 1");
  }
  for (const auto& [key, value] : raw.options) {
    if (key == "horizon") {
      o.horizon = ParseInt(spec, key, value);
    } else if (key == "weighting") {
      try {
        o.weighting = core::SubspaceWeightingFromString(value);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("model spec '" + spec.text + "': " + e.what());
      }
    } else if (key == "feedthrough") {
      o.feedthrough = ParseInt(spec, key, value) != 0;
    } else {
      throw std::invalid_argument("model spec '" + spec.text + "': unknown option '" + key +
                                  "' (" + usage + ")");
    }
  }
  return o;
}

core::HammersteinWienerOptions HwFromSpec(const ModelSpec& spec) {
  const RawSpec raw = Split(spec, kHwUsage);
  if (raw.orders.size() != 3) {
    throw std::invalid_argument("model spec '" + spec.text + "' needs 3 orders (" + kHwUsage + ")");
  }
  core::HammersteinWienerOptions o;
  o.nb = raw.orders[0];
  o.nf = raw.orders[1];
  o.nk = raw.orders[2];
  for (const auto& [key, value] : raw.options) {
    try {
      if (key == "in") {
        o.input = core::ParseNonlinearity(value);
      } else if (key == "out") {
        o.output = core::ParseNonlinearity(value);
      } else {
        throw std::invalid_argument("unknown option '" + key + "' (" + kHwUsage + ")");
      }
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("model spec '" + spec.text + "': " + e.what());
    }
  }
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument("model spec '" + spec.text + "': " + error);
  return o;
}

core::EstimationSummary Summary(const std::string& method, core::EstimationStatus status,
                                const std::string& message, int iterations, double initial_loss,
                                double loss) {
  core::EstimationSummary s;
  s.method = method;
  s.status = status;
  s.message = message;
  s.iterations = iterations;
  s.initial_loss = initial_loss;
  s.loss = loss;
  return s;
}

class FittedStateSpace final : public FittedModel {
 public:
  FittedStateSpace(core::StateSpaceModel model, std::string structure, bool with_d,
                   Eigen::VectorXd singular_values)
      : model_(std::move(model)), structure_(std::move(structure)), with_d_(with_d),
        singular_values_(std::move(singular_values)) {}

  std::string Structure() const override { return structure_; }
  Eigen::Index NumParameters() const override {
    return model_.IdentifiableParameters(with_d_, /*with_x0=*/false);
  }
  double NoiseVariance() const override { return model_.noise_covariance()(0, 0); }
  Eigen::VectorXd Simulate(const core::IoData& data, bool estimate) const override {
    return SimulateOutputs(data, estimate).col(0);
  }
  Eigen::VectorXd PredictOneStep(const core::IoData& data, bool estimate) const override {
    return PredictOutputs(data, estimate).col(0);
  }
  Eigen::MatrixXd SimulateOutputs(const core::IoData& data, bool estimate) const override {
    core::StateSpaceModel m = model_;
    m.set_x0(estimate ? m.EstimateInitialState(data.inputs(), data.outputs(),
                                               core::StateSpaceModel::kSimulation)
                      : Eigen::VectorXd::Zero(m.order()));
    return m.Simulate(data.inputs());
  }
  Eigen::MatrixXd PredictOutputs(const core::IoData& data, bool estimate) const override {
    core::StateSpaceModel m = model_;
    m.set_x0(estimate ? m.EstimateInitialState(data.inputs(), data.outputs(), 1)
                      : Eigen::VectorXd::Zero(m.order()));
    return m.Predict(data.inputs(), data.outputs(), 1);
  }
  void WriteJson(io::JsonWriter& json) const override {
    json.Key("order").Value(static_cast<std::int64_t>(model_.order()));
    json.Key("A").Matrix(model_.a());
    json.Key("B").Matrix(model_.b());
    json.Key("C").Matrix(model_.c());
    json.Key("D").Matrix(model_.d());
    json.Key("K").Matrix(model_.k());
    json.Key("x0").Value(model_.x0());
    json.Key("singular_values").Value(singular_values_);
    json.Key("noise_covariance").Matrix(model_.noise_covariance());
  }

 private:
  core::StateSpaceModel model_;
  std::string structure_;
  bool with_d_;
  Eigen::VectorXd singular_values_;
};

void WriteNonlinearity(io::JsonWriter& json, const char* key, const core::StaticNonlinearity& nl) {
  json.Key(key).BeginObject();
  json.Field("type", core::ToString(nl.spec()));
  json.Key("parameters").BeginObject();
  const std::vector<std::string> names = nl.ParameterNames();
  for (std::size_t i = 0; i < names.size(); ++i) {
    json.Field(names[i], nl.theta()(static_cast<Eigen::Index>(i)));
  }
  json.EndObject();
  if (nl.spec().kind == core::NonlinearityKind::kPolynomial) json.Field("scale", nl.scale());
  json.EndObject();
}

class FittedHammersteinWiener final : public FittedModel {
 public:
  FittedHammersteinWiener(core::HammersteinWienerModel model, double loss)
      : model_(std::move(model)), loss_(loss) {}
  std::string Structure() const override { return "Hammerstein-Wiener"; }
  Eigen::Index NumParameters() const override { return model_.parameters(); }
  double NoiseVariance() const override { return loss_; }
  // No noise model: the one-step prediction is the simulation. The filter starts from rest
  // (a nonlinear model has no linear initial-state fit).
  Eigen::VectorXd Simulate(const core::IoData& data, bool) const override {
    return model_.Simulate(data.inputs().col(0));
  }
  Eigen::VectorXd PredictOneStep(const core::IoData& data, bool) const override {
    return model_.Simulate(data.inputs().col(0));
  }
  void WriteJson(io::JsonWriter& json) const override {
    json.Key("nk").Value(model_.nk());
    json.Key("B").Value(model_.b());
    Eigen::VectorXd f(model_.f().size() + 1);
    f << 1.0, model_.f();
    json.Key("F").Value(f);
    WriteNonlinearity(json, "input_nonlinearity", model_.input());
    WriteNonlinearity(json, "output_nonlinearity", model_.output());
  }

 private:
  core::HammersteinWienerModel model_;
  double loss_;
};

core::EstimationStatus FromSubspace(core::SubspaceStatus s) {
  return s == core::SubspaceStatus::kIllConditioned ? core::EstimationStatus::kIllConditioned
                                                    : core::EstimationStatus::kConverged;
}

ModelFamily SubspaceFamily(bool pem) {
  ModelFamily f;
  f.name = pem ? "ssest" : "ss";
  const char* usage = pem ? kSsestUsage : kSsUsage;
  f.usage = usage;
  f.order_count = 0;
  f.multi_output = true;
  f.check = [usage](const ModelSpec& spec, const core::IoData& est) {
    const core::SubspaceOptions o = SubspaceFromSpec(spec, usage);
    try {
      core::ResolveSubspaceHorizon(o, est.samples(), est.nu(), est.ny());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("model '" + spec.text + "': " + e.what());
    }
  };
  f.fit = [pem, usage](const ModelSpec& spec, const core::IoData& est) {
    const core::SubspaceOptions o = SubspaceFromSpec(spec, usage);
    const std::string structure = "SS(" + std::to_string(o.order) + ")";
    if (!pem) {
      core::SubspaceResult r = core::EstimateSubspace(est.inputs(), est.outputs(), o, est.ts());
      FitResult out{std::make_unique<FittedStateSpace>(r.model, structure, o.feedthrough,
                                                       r.singular_values),
                    Summary("subspace (" + core::ToString(o.weighting) + ")",
                            FromSubspace(r.status), r.message, 0, r.loss, r.loss)};
      return out;
    }
    core::SubspaceResult start;
    core::StateSpacePemResult r =
        core::EstimateStateSpacePem(est.inputs(), est.outputs(), o, {}, est.ts(), &start);
    return FitResult{std::make_unique<FittedStateSpace>(r.model, "PEM(" + std::to_string(o.order) + ")",
                                                        o.feedthrough, start.singular_values),
                     r.summary};
  };
  return f;
}

ModelFamily HwFamily() {
  ModelFamily f;
  f.name = "hw";
  f.usage = kHwUsage;
  f.order_count = 0;
  f.check = [](const ModelSpec& spec, const core::IoData& est) {
    const core::HammersteinWienerOptions o = HwFromSpec(spec);
    if (est.nu() != 1 || est.ny() != 1) {
      throw std::invalid_argument("model '" + spec.text + "': Hammerstein-Wiener is SISO, the data have " +
                                  std::to_string(est.nu()) + " inputs and " +
                                  std::to_string(est.ny()) + " outputs");
    }
    // In Eigen::Index: orders up to INT_MAX each would overflow an int sum (found by
    // fuzz/model_spec_fuzz.cpp: "hw:1,1,01111111115").
    const auto wide = [](int v) { return static_cast<Eigen::Index>(v); };
    const Eigen::Index needed =
        2 * (wide(o.nb) + wide(o.nf) + wide(o.nk) + 3 * wide(std::max(o.input.units, 1)) +
             3 * wide(std::max(o.output.units, 1)) + 4);
    if (est.samples() <= needed) {
      throw std::invalid_argument("model '" + spec.text + "': " + std::to_string(est.samples()) +
                                  " samples are too few (need more than " +
                                  std::to_string(needed) + ")");
    }
  };
  f.fit = [](const ModelSpec& spec, const core::IoData& est) {
    const core::HammersteinWienerOptions o = HwFromSpec(spec);
    core::HammersteinWienerResult r =
        core::EstimateHammersteinWiener(est.inputs().col(0), est.outputs().col(0), o, est.ts());
    return FitResult{std::make_unique<FittedHammersteinWiener>(r.model, r.summary.loss),
                     r.summary};
  };
  return f;
}

}  // namespace

std::vector<ModelFamily> StateSpaceModelFamilies() {
  return {SubspaceFamily(false), SubspaceFamily(true), HwFamily()};
}

}  // namespace rigloop::services::cli
