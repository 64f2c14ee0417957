// The polynomial model families of `rigloop identify`: arx, iv4, armax, ararx, oe, bj, pem, with
// orders in MATLAB's order (docs/identification.md, "Model and conventions").
#include <stdexcept>

#include "core/polynomial_estimation.hpp"
#include "services/cli/model_spec.hpp"

namespace rigloop::services::cli {
namespace {

// Single-output polynomial model with every input sharing the spec's nb, nf and nk.
class FittedPolynomial final : public FittedModel {
 public:
  explicit FittedPolynomial(core::PolynomialModel model) : model_(std::move(model)) {}

  std::string Structure() const override { return model_.StructureName(); }
  Eigen::Index NumParameters() const override { return model_.NumParameters(); }
  double NoiseVariance() const override { return model_.noise_variance(); }
  Eigen::VectorXd Simulate(const core::IoData& data, bool estimate) const override {
    return model_.Predict(data.outputs().col(0), data.inputs(),
                          core::PolynomialModel::kInfiniteHorizon, State(estimate));
  }
  Eigen::VectorXd PredictOneStep(const core::IoData& data, bool estimate) const override {
    return model_.Predict(data.outputs().col(0), data.inputs(), 1, State(estimate));
  }

  void WriteJson(io::JsonWriter& json) const override {
    const int nu = model_.nu();
    // One input: scalars and plain arrays, as in the contract. Several: one entry each.
    json.Key("nk");
    if (nu == 1) {
      json.Value(model_.nk());
    } else {
      json.BeginArray();
      for (int i = 0; i < nu; ++i) json.Value(model_.nk(i));
      json.EndArray();
    }
    auto per_input = [&](const char* key, auto get) {
      json.Key(key);
      if (nu == 1) {
        json.Value(get(0));
        return;
      }
      json.BeginArray();
      for (int i = 0; i < nu; ++i) json.Value(get(i));
      json.EndArray();
    };
    json.Key("A").Value(model_.a());
    per_input("B", [&](int i) { return model_.b(i); });
    json.Key("C").Value(model_.c());
    json.Key("D").Value(model_.d());
    per_input("F", [&](int i) { return model_.f(i); });
    json.Key("parameter_std").BeginObject();
    const core::PolynomialStd sd = model_.ParameterStd();
    if (!sd.a.size()) {
      json.EndObject();
      return;
    }
    json.Key("A").Value(sd.a);
    per_input("B", [&](int i) { return sd.b[i]; });
    json.Key("C").Value(sd.c);
    json.Key("D").Value(sd.d);
    per_input("F", [&](int i) { return sd.f[i]; });
    json.EndObject();
  }

 private:
  static core::InitialState State(bool estimate) {
    return estimate ? core::InitialState::kEstimate : core::InitialState::kZero;
  }
  core::PolynomialModel model_;
};

// The orders of spec `s` for data with `nu` inputs (nb, nf, nk repeated for every input).
using OrdersFromSpec = core::PolynomialOrders (*)(const std::vector<int>&);

core::PolynomialOrders Repeat(core::PolynomialOrders o, int nu) {
  o.nb.assign(nu, o.nb.at(0));
  o.nf.assign(nu, o.nf.at(0));
  o.nk.assign(nu, o.nk.at(0));
  return o;
}

ModelFamily Family(std::string name, std::string usage, std::size_t count, OrdersFromSpec orders,
                   bool iv4 = false) {
  ModelFamily f;
  f.name = std::move(name);
  f.usage = std::move(usage);
  f.order_count = count;
  f.check = [orders, usage = f.usage](const ModelSpec& spec, const core::IoData& est) {
    const core::PolynomialOrders o = Repeat(orders(spec.orders), static_cast<int>(est.nu()));
    try {
      o.Validate(static_cast<int>(est.nu()), est.samples());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("model '" + spec.text + "': " + e.what());
    }
  };
  f.fit = [orders, iv4](const ModelSpec& spec, const core::IoData& est) {
    const core::PolynomialOrders o = Repeat(orders(spec.orders), static_cast<int>(est.nu()));
    core::PolynomialEstimate e = iv4 ? core::EstimateIv4(est, o) : core::EstimatePem(est, o);
    return FitResult{std::make_unique<FittedPolynomial>(std::move(e.model)), e.summary};
  };
  return f;
}

}  // namespace

std::vector<ModelFamily> PolynomialModelFamilies() {
  using core::PolynomialOrders;
  return {
      Family("arx", "arx:na,nb,nk", 3,
             [](const std::vector<int>& v) { return PolynomialOrders::Arx(v[0], v[1], v[2]); }),
      Family("iv4", "iv4:na,nb,nk", 3,
             [](const std::vector<int>& v) { return PolynomialOrders::Arx(v[0], v[1], v[2]); },
             /*iv4=*/true),
      Family("armax", "armax:na,nb,nc,nk", 4,
             [](const std::vector<int>& v) {
               return PolynomialOrders::Armax(v[0], v[1], v[2], v[3]);
             }),
      Family("ararx", "ararx:na,nb,nd,nk", 4,
             [](const std::vector<int>& v) {
               return PolynomialOrders::Ararx(v[0], v[1], v[2], v[3]);
             }),
      Family("oe", "oe:nb,nf,nk", 3,
             [](const std::vector<int>& v) { return PolynomialOrders::Oe(v[0], v[1], v[2]); }),
      Family("bj", "bj:nb,nc,nd,nf,nk", 5,
             [](const std::vector<int>& v) {
               return PolynomialOrders::Bj(v[0], v[1], v[2], v[3], v[4]);
             }),
      Family("pem", "pem:na,nb,nc,nd,nf,nk", 6,
             [](const std::vector<int>& v) {
               return PolynomialOrders::Pem(v[0], v[1], v[2], v[3], v[4], v[5]);
             }),
  };
}

}  // namespace rigloop::services::cli
