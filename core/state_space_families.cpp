// The state-space and Hammerstein-Wiener families of the registry:
//   ss:n[,horizon=i][,weighting=n4sid|moesp|cva][,feedthrough=0|1]   subspace (SSIF(n))
//   ssest:n[, the same options]                                       PEM started from ss:n
//   hw:nb,nf,nk[,in=NL][,out=NL]  NL = none|sat|deadzone|pwl:K|poly:K|sigmoid:K
#include <algorithm>
#include <charconv>
#include <stdexcept>
#include <string>

#include "core/hammerstein_wiener.hpp"
#include "core/model_family.hpp"
#include "core/state_space_pem.hpp"
#include "core/state_space_subspace.hpp"

namespace rigloop::core {
namespace {

constexpr const char* kSsUsage = "ss:n[,horizon=i][,weighting=n4sid|moesp|cva][,feedthrough=0|1]";
constexpr const char* kSsestUsage = "ssest:n[,horizon=i][,weighting=...][,feedthrough=0|1]";
constexpr const char* kHwUsage =
    "hw:nb,nf,nk[,in=NL][,out=NL], NL = none|sat|deadzone|pwl:K|poly:K|sigmoid:K";

std::invalid_argument SpecError(const ModelSpec& spec, const std::string& why) {
  return std::invalid_argument("model spec '" + spec.text + "': " + why);
}

int ParseOptionInt(const ModelSpec& spec, const std::string& key, const std::string& text) {
  int v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || v < 0) {
    throw SpecError(spec, key + "=" + text + " is not a non-negative integer");
  }
  return v;
}

SubspaceOptions SubspaceFromSpec(const ModelSpec& spec, const char* usage) {
  if (spec.orders.size() != 1) {
    throw std::invalid_argument("model spec '" + spec.text + "' needs 1 order (" + usage + ")");
  }
  SubspaceOptions o;
  o.order = spec.orders[0];
  if (o.order < 1) throw SpecError(spec, "order must be >= 1");
  for (const auto& [key, value] : spec.options) {
    if (key == "horizon") {
      o.horizon = ParseOptionInt(spec, key, value);
    } else if (key == "weighting") {
      try {
        o.weighting = SubspaceWeightingFromString(value);
      } catch (const std::invalid_argument& e) {
        throw SpecError(spec, e.what());
      }
    } else if (key == "feedthrough") {
      o.feedthrough = ParseOptionInt(spec, key, value) != 0;
    } else {
      throw SpecError(spec, "unknown option '" + key + "' (" + usage + ")");
    }
  }
  return o;
}

HammersteinWienerOptions HwFromSpec(const ModelSpec& spec) {
  if (spec.orders.size() != 3) {
    throw std::invalid_argument("model spec '" + spec.text + "' needs 3 orders (" + kHwUsage + ")");
  }
  HammersteinWienerOptions o;
  o.nb = spec.orders[0];
  o.nf = spec.orders[1];
  o.nk = spec.orders[2];
  for (const auto& [key, value] : spec.options) {
    try {
      if (key == "in") {
        o.input = ParseNonlinearity(value);
      } else if (key == "out") {
        o.output = ParseNonlinearity(value);
      } else {
        throw std::invalid_argument("unknown option '" + key + "' (" + kHwUsage + ")");
      }
    } catch (const std::invalid_argument& e) {
      throw SpecError(spec, e.what());
    }
  }
  std::string error;
  if (!o.Validate(&error)) throw SpecError(spec, error);
  return o;
}

EstimationSummary Summary(const std::string& method, EstimationStatus status,
                          const std::string& message, int iterations, double initial_loss,
                          double loss) {
  EstimationSummary s;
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
  FittedStateSpace(StateSpaceModel model, std::string structure, bool with_d,
                   Eigen::VectorXd singular_values)
      : model_(std::move(model)), structure_(std::move(structure)), with_d_(with_d),
        singular_values_(std::move(singular_values)) {}

  std::string Structure() const override { return structure_; }
  Eigen::Index NumParameters() const override {
    return model_.IdentifiableParameters(with_d_, /*with_x0=*/false);
  }
  double NoiseVariance() const override { return model_.noise_covariance()(0, 0); }
  Eigen::MatrixXd SimulateOutputs(const IoData& data, InitialState initial) const override {
    StateSpaceModel m = model_;
    m.set_x0(initial == InitialState::kEstimate
                 ? m.EstimateInitialState(data.inputs(), data.outputs(),
                                          StateSpaceModel::kSimulation)
                 : Eigen::VectorXd::Zero(m.order()));
    return m.Simulate(data.inputs());
  }
  Eigen::MatrixXd PredictOutputs(const IoData& data, InitialState initial) const override {
    StateSpaceModel m = model_;
    m.set_x0(initial == InitialState::kEstimate
                 ? m.EstimateInitialState(data.inputs(), data.outputs(), 1)
                 : Eigen::VectorXd::Zero(m.order()));
    return m.Predict(data.inputs(), data.outputs(), 1);
  }
  void Write(ModelWriter& out) const override {
    out.Integer("order", model_.order());
    out.Matrix("A", model_.a());
    out.Matrix("B", model_.b());
    out.Matrix("C", model_.c());
    out.Matrix("D", model_.d());
    out.Matrix("K", model_.k());
    out.Vector("x0", model_.x0());
    out.Vector("singular_values", singular_values_);
    out.Matrix("noise_covariance", model_.noise_covariance());
  }
  LinearDynamics Dynamics() const override {
    if (model_.b().cols() != 1 || model_.c().rows() != 1) {
      throw std::invalid_argument("the model has " + std::to_string(model_.b().cols()) +
                                  " inputs and " + std::to_string(model_.c().rows()) +
                                  " outputs; a drive correction needs one of each");
    }
    return {std::nullopt, model_};
  }

 private:
  StateSpaceModel model_;
  std::string structure_;
  bool with_d_;
  Eigen::VectorXd singular_values_;
};

void WriteNonlinearity(ModelWriter& out, std::string_view key, const StaticNonlinearity& nl) {
  out.BeginGroup(key);
  out.Text("type", ToString(nl.spec()));
  out.BeginGroup("parameters");
  const std::vector<std::string> names = nl.ParameterNames();
  for (std::size_t i = 0; i < names.size(); ++i) {
    out.Number(names[i], nl.theta()(static_cast<Eigen::Index>(i)));
  }
  out.EndGroup();
  if (nl.spec().kind == NonlinearityKind::kPolynomial) out.Number("scale", nl.scale());
  out.EndGroup();
}

class FittedHammersteinWiener final : public FittedModel {
 public:
  FittedHammersteinWiener(HammersteinWienerModel model, double loss)
      : model_(std::move(model)), loss_(loss) {}
  std::string Structure() const override { return "Hammerstein-Wiener"; }
  Eigen::Index NumParameters() const override { return model_.parameters(); }
  double NoiseVariance() const override { return loss_; }
  // No noise model: the one-step prediction is the simulation. The filter starts from rest
  // whatever `initial` says (a nonlinear model has no linear initial-state fit).
  Eigen::MatrixXd SimulateOutputs(const IoData& data, InitialState) const override {
    return model_.Simulate(data.inputs().col(0));
  }
  Eigen::MatrixXd PredictOutputs(const IoData& data, InitialState) const override {
    return model_.Simulate(data.inputs().col(0));
  }
  void Write(ModelWriter& out) const override {
    out.Integer("nk", model_.nk());
    out.Vector("B", model_.b());
    out.Vector("F", F());
    WriteNonlinearity(out, "input_nonlinearity", model_.input());
    WriteNonlinearity(out, "output_nonlinearity", model_.output());
  }
  LinearDynamics Dynamics() const override {
    const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
    return {PolynomialModel::Siso(one, model_.b(), one, one, F(), model_.nk(), model_.ts()),
            std::nullopt};
  }

 private:
  Eigen::VectorXd F() const {
    Eigen::VectorXd f(model_.f().size() + 1);
    f << 1.0, model_.f();
    return f;
  }
  HammersteinWienerModel model_;
  double loss_;
};

EstimationStatus FromSubspace(SubspaceStatus s) {
  return s == SubspaceStatus::kIllConditioned ? EstimationStatus::kIllConditioned
                                              : EstimationStatus::kConverged;
}

ModelFamily SubspaceFamily(bool pem) {
  ModelFamily f;
  f.name = pem ? "ssest" : "ss";
  const char* usage = pem ? kSsestUsage : kSsUsage;
  f.usage = usage;
  f.order_count = 0;
  f.multi_output = true;
  f.check = [usage](const ModelSpec& spec, const DataShape& shape) {
    const SubspaceOptions o = SubspaceFromSpec(spec, usage);
    if (shape.samples == 0) return;
    try {
      ResolveSubspaceHorizon(o, shape.samples, shape.inputs, shape.outputs);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("model '" + spec.text + "': " + e.what());
    }
  };
  f.fit = [pem, usage](const ModelSpec& spec, const IoData& est, const StopFlag* stop) {
    SubspaceOptions o = SubspaceFromSpec(spec, usage);
    o.stop = stop;
    if (!pem) {
      SubspaceResult r = EstimateSubspace(est.inputs(), est.outputs(), o, est.ts());
      return FitResult{std::make_unique<FittedStateSpace>(r.model,
                                                          "SS(" + std::to_string(o.order) + ")",
                                                          o.feedthrough, r.singular_values),
                       Summary("subspace (" + ToString(o.weighting) + ")", FromSubspace(r.status),
                               r.message, 0, r.loss, r.loss)};
    }
    SubspaceResult start;
    StateSpacePemOptions refine;
    refine.stop = stop;
    StateSpacePemResult r = EstimateStateSpacePem(est.inputs(), est.outputs(), o, refine, est.ts(),
                                                  &start);
    return FitResult{std::make_unique<FittedStateSpace>(r.model,
                                                        "PEM(" + std::to_string(o.order) + ")",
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
  f.check = [](const ModelSpec& spec, const DataShape& shape) {
    const HammersteinWienerOptions o = HwFromSpec(spec);
    if (shape.inputs != 1 || shape.outputs != 1) {
      throw std::invalid_argument("model '" + spec.text +
                                  "': Hammerstein-Wiener is SISO, the data have " +
                                  std::to_string(shape.inputs) + " inputs and " +
                                  std::to_string(shape.outputs) + " outputs");
    }
    if (shape.samples == 0) return;
    // In Eigen::Index: orders up to INT_MAX each would overflow an int sum (found by
    // fuzz/model_spec_fuzz.cpp: "hw:1,1,01111111115").
    const auto wide = [](int v) { return static_cast<Eigen::Index>(v); };
    const Eigen::Index needed =
        2 * (wide(o.nb) + wide(o.nf) + wide(o.nk) + 3 * wide(std::max(o.input.units, 1)) +
             3 * wide(std::max(o.output.units, 1)) + 4);
    if (shape.samples <= needed) {
      throw std::invalid_argument("model '" + spec.text + "': " + std::to_string(shape.samples) +
                                  " samples are too few (need more than " +
                                  std::to_string(needed) + ")");
    }
  };
  f.fit = [](const ModelSpec& spec, const IoData& est, const StopFlag* stop) {
    HammersteinWienerOptions o = HwFromSpec(spec);
    o.stop = stop;
    HammersteinWienerResult r =
        EstimateHammersteinWiener(est.inputs().col(0), est.outputs().col(0), o, est.ts());
    return FitResult{std::make_unique<FittedHammersteinWiener>(r.model, r.summary.loss),
                     r.summary};
  };
  return f;
}

}  // namespace

std::vector<ModelFamily> StateSpaceModelFamilies() {
  return {SubspaceFamily(false), SubspaceFamily(true), HwFamily()};
}

}  // namespace rigloop::core
