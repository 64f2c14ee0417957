// The registry of model families: for each family of ModelSpec (arx, iv4, armax, ararx, oe, bj,
// pem, ss, ssest, hw), how its spec is checked before anything is fitted, how it is fitted and
// what the fitted model offers (simulation, prediction, its coefficients field by field, and the
// input-to-output dynamics G that a drive correction inverts). `rigloop identify`, a campaign's
// identification (in process and in the identifier node) all go through it, so every family one
// accepts the others accept.
//
// Families by group (the files that implement them):
//   polynomial_families.cpp   arx:na,nb,nk  iv4:na,nb,nk  armax:na,nb,nc,nk  ararx:na,nb,nd,nk
//                             oe:nb,nf,nk  bj:nb,nc,nd,nf,nk  pem:na,nb,nc,nd,nf,nk
//                             (nb, nf, nk shared by every input)
//   state_space_families.cpp  ss:n[,horizon=i][,weighting=n4sid|moesp|cva][,feedthrough=0|1]
//                             ssest:n[, the same options]  (subspace start, then state-space PEM)
//                             hw:nb,nf,nk[,in=NL][,out=NL]  NL = none|sat|deadzone|pwl:K|poly:K|
//                             sigmoid:K (Hammerstein-Wiener)
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/estimation_result.hpp"
#include "core/io_data.hpp"
#include "core/model_spec.hpp"
#include "core/polynomial_model.hpp"
#include "core/state_space_model.hpp"

namespace rigloop::core {

// Receives a fitted model's coefficients field by field, for a format core does not know (the
// JSON model object of services/io/model_json.hpp).
class ModelWriter {
 public:
  virtual ~ModelWriter() = default;
  virtual void Integer(std::string_view key, std::int64_t value) = 0;
  virtual void Number(std::string_view key, double value) = 0;
  virtual void Text(std::string_view key, std::string_view value) = 0;
  virtual void Vector(std::string_view key, const Eigen::VectorXd& value) = 0;
  virtual void Matrix(std::string_view key, const Eigen::MatrixXd& value) = 0;  // rows
  virtual void Integers(std::string_view key, const std::vector<int>& values) = 0;
  virtual void Vectors(std::string_view key, const std::vector<Eigen::VectorXd>& values) = 0;
  // Fields between BeginGroup(key) and EndGroup() belong to a named sub-object.
  virtual void BeginGroup(std::string_view key) = 0;
  virtual void EndGroup() = 0;
};

// The input-to-output part G of a fitted single-input single-output model: either a
// polynomial model (G = B / (A F) q^-nk) or a state-space model (G = C (zI - A)^-1 B + D).
// Of a Hammerstein-Wiener model, its linear block B/F q^-nk without the static nonlinearities.
struct LinearDynamics {
  std::optional<PolynomialModel> polynomial;
  std::optional<StateSpaceModel> state_space;
};

// A fitted model of any family.
class FittedModel {
 public:
  virtual ~FittedModel() = default;
  virtual std::string Structure() const = 0;  // "ARX", "BJ", "SS(4)", "Hammerstein-Wiener"
  virtual Eigen::Index NumParameters() const = 0;
  virtual double NoiseVariance() const = 0;
  // Free-run simulation and one-step-ahead prediction of every output (N x ny) on `data`, from
  // rest (kZero) or from the initial state that fits data's output best (kEstimate, MATLAB
  // compare's default).
  virtual Eigen::MatrixXd SimulateOutputs(const IoData& data, InitialState initial) const = 0;
  virtual Eigen::MatrixXd PredictOutputs(const IoData& data, InitialState initial) const = 0;
  // The family's own fields (polynomial models: nk, A, B, C, D, F, parameter_std).
  virtual void Write(ModelWriter& writer) const = 0;
  // G for a drive correction. @pre a single-input single-output model.
  virtual LinearDynamics Dynamics() const = 0;
};

struct FitResult {
  std::unique_ptr<FittedModel> model;
  EstimationSummary summary;
};

// What a family's check needs to know of the estimation data, known before it is measured (a
// campaign checks its candidates against the excitation it is about to play).
struct DataShape {
  Eigen::Index samples = 0;  // 0: not known yet; only the spec's own constraints are checked
  Eigen::Index inputs = 1;
  Eigen::Index outputs = 1;
  static DataShape Of(const IoData& data) { return {data.samples(), data.nu(), data.ny()}; }
};

struct ModelFamily {
  std::string name;            // "arx"
  std::string usage;           // "arx:na,nb,nk"
  std::size_t order_count = 0; // integers after ':' (0: the family checks its own fields)
  bool multi_output = false;   // fits data with several output columns (ss:, ssest:)
  // Throws std::invalid_argument if the spec alone is wrong (its orders' own constraints, its
  // options) or cannot be fitted on data of this shape (too few samples for the orders, an
  // order above the subspace horizon, several outputs for a single-output family).
  std::function<void(const ModelSpec&, const DataShape&)> check;
  // @pre check passed for data of this shape. Throws what the estimator throws; with `stop`
  // (may be null) set during the fit, EstimationStopped (estimation_result.hpp) from the
  // estimator's long loops.
  std::function<FitResult(const ModelSpec&, const IoData& estimation, const StopFlag* stop)> fit;
};

// Every family (the dispatch point: add a group's list here).
const std::vector<ModelFamily>& ModelFamilies();

// The family of `spec`, with its order count and options checked.
// @throws std::invalid_argument "unknown model family 'x' in 'x:1' (known: arx:na,nb,nk, ...)",
//         "model spec 'arx:1,2' needs 3 orders (arx:na,nb,nk)" or "model spec 'arx:2,2,1,x=1'
//         takes no key=value options (arx:na,nb,nk)".
const ModelFamily& FindModelFamily(const ModelSpec& spec);

// ParseModelSpec, FindModelFamily and the family's check against `shape`, in one step.
// @throws std::invalid_argument naming the spec and what is wrong with it.
ModelSpec CheckModelSpec(std::string_view text, const DataShape& shape);

// "arx:na,nb,nk | armax:na,nb,nc,nk | ..." for --help texts and error messages.
std::string ModelFamilyUsages(std::string_view separator = ", ");

// The groups (polynomial_families.cpp, state_space_families.cpp).
std::vector<ModelFamily> PolynomialModelFamilies();
std::vector<ModelFamily> StateSpaceModelFamilies();

}  // namespace rigloop::core
