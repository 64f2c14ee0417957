// The --model SPEC of `rigloop identify`: "family:n1,n2,..." and the registry of model families
// that can fit one. Each family knows its usage, checks its orders against the estimation data
// before anything is fitted (so a bad spec fails fast, with nothing written), fits, and
// writes its own JSON fields.
//
// Dispatch point for other model families: ModelFamilies() in model_spec.cpp concatenates
// PolynomialModelFamilies() (arx, armax, ararx, oe, bj, pem, iv4) with any other list, e.g. a
// StateSpaceModelFamilies() for ss:/ssest: and a HammersteinWienerModelFamilies() for hw:.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/estimation_result.hpp"
#include "core/io_data.hpp"
#include "services/io/json_writer.hpp"

namespace rigloop::services::cli {

struct ModelSpec {
  std::string text;         // as given on the command line, e.g. "bj:3,3,4,4,1"
  std::string family;       // "bj"
  std::vector<int> orders;  // {3, 3, 4, 4, 1}
  bool has_options = false; // key=value fields were given (ss:8,horizon=15); not in orders
};

// Splits "family:n1,n2,..." (non-negative integers). Does not check the family.
// @throws std::invalid_argument "malformed model spec 'TEXT' (...)".
ModelSpec ParseModelSpec(const std::string& text);

// A fitted model of any family, as the identify command uses it.
class FittedModel {
 public:
  virtual ~FittedModel() = default;
  virtual std::string Structure() const = 0;  // "ARX", "BJ", ...
  virtual Eigen::Index NumParameters() const = 0;
  virtual double NoiseVariance() const = 0;
  // Free-run simulation and one-step-ahead prediction of the (single) output on `data`, from
  // rest or (estimate_initial_state) from the initial state that fits data's output best.
  virtual Eigen::VectorXd Simulate(const core::IoData& data,
                                   bool estimate_initial_state) const = 0;
  virtual Eigen::VectorXd PredictOneStep(const core::IoData& data,
                                         bool estimate_initial_state) const = 0;
  // Every output (N x ny) for models with several outputs; by default the single-output
  // methods above as one column.
  virtual Eigen::MatrixXd SimulateOutputs(const core::IoData& data,
                                          bool estimate_initial_state) const {
    return Simulate(data, estimate_initial_state);
  }
  virtual Eigen::MatrixXd PredictOutputs(const core::IoData& data,
                                         bool estimate_initial_state) const {
    return PredictOneStep(data, estimate_initial_state);
  }
  // The family's own fields inside the model's JSON object (polynomial models: "nk", "A", "B",
  // "C", "D", "F", "parameter_std").
  virtual void WriteJson(io::JsonWriter& json) const = 0;
};

struct FitResult {
  std::unique_ptr<FittedModel> model;
  core::EstimationSummary summary;
};

struct ModelFamily {
  std::string name;          // "arx"
  std::string usage;         // "arx:na,nb,nk"
  std::size_t order_count;   // number of integers after ':' (0: the family checks itself)
  bool multi_output = false; // fits data with several output columns (ss:, ssest:)
  // Throws std::invalid_argument if the spec cannot be fitted on data like `estimation`.
  std::function<void(const ModelSpec&, const core::IoData& estimation)> check;
  std::function<FitResult(const ModelSpec&, const core::IoData& estimation)> fit;
};

// Every family the identify command knows (the dispatch point).
const std::vector<ModelFamily>& ModelFamilies();

// @throws std::invalid_argument "unknown model family 'x' in 'x:1' (known: arx:na,nb,nk, ...)"
//         or "model spec 'arx:1,2' needs 3 orders (arx:na,nb,nk)".
const ModelFamily& FindModelFamily(const ModelSpec& spec);

// The polynomial families (polynomial_specs.cpp).
std::vector<ModelFamily> PolynomialModelFamilies();

}  // namespace rigloop::services::cli
