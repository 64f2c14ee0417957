// The polynomial model families of the registry: arx, iv4, armax, ararx, oe, bj, pem, with orders
// in MATLAB's order (arx [na nb nk], bj [nb nc nd nf nk], ...); every input shares the spec's nb,
// nf and nk.
#include <stdexcept>

#include "core/model_family.hpp"
#include "core/polynomial_estimation.hpp"

namespace rigloop::core {
namespace {

class FittedPolynomial final : public FittedModel {
 public:
  explicit FittedPolynomial(PolynomialModel model) : model_(std::move(model)) {}

  std::string Structure() const override { return model_.StructureName(); }
  Eigen::Index NumParameters() const override { return model_.NumParameters(); }
  double NoiseVariance() const override { return model_.noise_variance(); }
  Eigen::MatrixXd SimulateOutputs(const IoData& data, InitialState initial) const override {
    return model_.Predict(data.outputs().col(0), data.inputs(), PolynomialModel::kInfiniteHorizon,
                          initial);
  }
  Eigen::MatrixXd PredictOutputs(const IoData& data, InitialState initial) const override {
    return model_.Predict(data.outputs().col(0), data.inputs(), 1, initial);
  }

  void Write(ModelWriter& out) const override {
    const int nu = model_.nu();
    // One input: scalars and plain arrays (the identify contract); several: one entry each.
    const auto per_input = [&](std::string_view key, const std::vector<Eigen::VectorXd>& v) {
      if (nu == 1) {
        out.Vector(key, v[0]);
      } else {
        out.Vectors(key, v);
      }
    };
    std::vector<int> nk(static_cast<std::size_t>(nu));
    std::vector<Eigen::VectorXd> b, f;
    for (int i = 0; i < nu; ++i) {
      nk[static_cast<std::size_t>(i)] = model_.nk(i);
      b.push_back(model_.b(i));
      f.push_back(model_.f(i));
    }
    if (nu == 1) {
      out.Integer("nk", nk[0]);
    } else {
      out.Integers("nk", nk);
    }
    out.Vector("A", model_.a());
    per_input("B", b);
    out.Vector("C", model_.c());
    out.Vector("D", model_.d());
    per_input("F", f);
    out.BeginGroup("parameter_std");
    const PolynomialStd sd = model_.ParameterStd();
    if (sd.a.size() != 0) {
      out.Vector("A", sd.a);
      per_input("B", sd.b);
      out.Vector("C", sd.c);
      out.Vector("D", sd.d);
      per_input("F", sd.f);
    }
    out.EndGroup();
  }

  LinearDynamics Dynamics() const override {
    if (model_.nu() != 1) {
      throw std::invalid_argument("the model has " + std::to_string(model_.nu()) +
                                  " inputs; a drive correction needs one");
    }
    return {model_, std::nullopt};
  }

 private:
  PolynomialModel model_;
};

using OrdersFromSpec = PolynomialOrders (*)(const std::vector<int>&);

// The spec's orders for data with `nu` inputs (nb, nf and nk repeated for every input).
PolynomialOrders Repeat(PolynomialOrders o, int nu) {
  o.nb.assign(static_cast<std::size_t>(nu), o.nb.at(0));
  o.nf.assign(static_cast<std::size_t>(nu), o.nf.at(0));
  o.nk.assign(static_cast<std::size_t>(nu), o.nk.at(0));
  return o;
}

int Inputs(Eigen::Index nu) { return static_cast<int>(nu); }

ModelFamily Family(std::string name, std::string usage, std::size_t count, OrdersFromSpec orders,
                   bool iv4 = false) {
  ModelFamily f;
  f.name = std::move(name);
  f.usage = std::move(usage);
  f.order_count = count;
  f.check = [orders](const ModelSpec& spec, const DataShape& shape) {
    const int nu = Inputs(shape.inputs);
    try {
      Repeat(orders(spec.orders), nu).Validate(nu, shape.samples);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("model '" + spec.text + "': " + e.what());
    }
  };
  f.fit = [orders, iv4](const ModelSpec& spec, const IoData& est, const StopFlag* stop) {
    const PolynomialOrders o = Repeat(orders(spec.orders), Inputs(est.nu()));
    PemOptions pem;
    pem.stop = stop;
    PolynomialEstimate e = iv4 ? EstimateIv4(est, o, stop) : EstimatePem(est, o, pem);
    return FitResult{std::make_unique<FittedPolynomial>(std::move(e.model)), e.summary};
  };
  return f;
}

}  // namespace

std::vector<ModelFamily> PolynomialModelFamilies() {
  using O = PolynomialOrders;
  using V = const std::vector<int>&;
  return {
      Family("arx", "arx:na,nb,nk", 3, [](V v) { return O::Arx(v[0], v[1], v[2]); }),
      Family("iv4", "iv4:na,nb,nk", 3, [](V v) { return O::Arx(v[0], v[1], v[2]); },
             /*iv4=*/true),
      Family("armax", "armax:na,nb,nc,nk", 4,
             [](V v) { return O::Armax(v[0], v[1], v[2], v[3]); }),
      Family("ararx", "ararx:na,nb,nd,nk", 4,
             [](V v) { return O::Ararx(v[0], v[1], v[2], v[3]); }),
      Family("oe", "oe:nb,nf,nk", 3, [](V v) { return O::Oe(v[0], v[1], v[2]); }),
      Family("bj", "bj:nb,nc,nd,nf,nk", 5,
             [](V v) { return O::Bj(v[0], v[1], v[2], v[3], v[4]); }),
      Family("pem", "pem:na,nb,nc,nd,nf,nk", 6,
             [](V v) { return O::Pem(v[0], v[1], v[2], v[3], v[4], v[5]); }),
  };
}

}  // namespace rigloop::core
