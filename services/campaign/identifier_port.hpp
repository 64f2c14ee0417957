// How a campaign gets its model. In process, LocalIdentifier fits the candidate structures
// with core's estimators; in the process graph, DdsIdentifierPort sends an IdentificationRequest
// to the identifier node and waits for its ModelUpdate. Either way the result carries each
// model's coefficients, so the corrector rebuilds the same G on its side of the wire.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "correction/spectral.hpp"

namespace rigloop::services {

// One identification run and the structures to fit (specs as `rigloop identify` takes them).
struct IdentificationJob {
  std::string rig_id;
  std::string campaign_id;
  std::uint32_t request_id = 0;
  double sample_period_s = 0.0;
  Eigen::VectorXd input;   // the identification drive, m
  Eigen::VectorXd output;  // the measured displacement, m
  std::vector<std::string> candidates;
  // Half-open sample ranges [begin, end); end 0 means "to the end".
  Eigen::Index estimation_begin = 0, estimation_end = 0;
  Eigen::Index validation_begin = 0, validation_end = 0;
  std::string detrend = "none";  // none | mean | linear
};

// The input-to-output part G of a fitted SISO model, in the form that crosses DDS.
struct ModelCoefficients {
  enum class Kind { kNone, kPolynomial, kStateSpace };
  Kind kind = Kind::kNone;
  double ts = 1.0;
  // Polynomial (MATLAB conventions, leading 1 in a, c, d, f).
  Eigen::VectorXd a, b, c, d, f;
  int nk = 0;
  // State space x+ = A x + B u + K e, y = C x + D u + e.
  Eigen::MatrixXd ss_a, ss_b, ss_c, ss_d, ss_k;
  Eigen::VectorXd x0;
};

struct CandidateResult {
  std::string spec;
  std::string structure;  // arx, armax, ararx, oe, bj, pem, ss, ssest, hw
  std::string status;     // the estimator's status ("converged", ...) or "failed"
  std::string message;    // why it failed, if it did
  std::vector<int> orders;
  double fit_simulation_estimation = 0.0;
  double fit_prediction1_estimation = 0.0;
  double fit_simulation_validation = 0.0;
  double fit_prediction1_validation = 0.0;
  double r2_validation = 0.0;
  double loss = 0.0;
  double noise_variance = 0.0;
  double aic = 0.0, aicc = 0.0, bic = 0.0, fpe = 0.0;
  int iterations = 0;
  double wall_s = 0.0;
  std::string json;  // the rigloop.identify/1 model object
  ModelCoefficients coefficients;
};

struct IdentificationOutcome {
  std::vector<CandidateResult> models;  // in the order of the job's candidates
  std::vector<std::string> ranking;     // specs by validation simulation fit, best first
  int chosen = -1;                      // index into models; -1: nothing usable
  std::string error;
};

// A stop request (SIGINT/SIGTERM) ended the fit before a model was chosen.
class IdentificationStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class IdentifierPort {
 public:
  virtual ~IdentifierPort() = default;
  // @throws std::invalid_argument for a malformed job (bad spec, ranges, data);
  //         std::runtime_error if the identifier cannot be reached; IdentificationStopped when
  //         a stop request ended the fit.
  virtual IdentificationOutcome Identify(const IdentificationJob& job) = 0;
};

// G(e^{jw}) of a fitted model, rebuilt from its coefficients.
// @throws std::invalid_argument if the coefficients are empty or inconsistent.
correction::FrequencyResponseFn ModelFrequencyResponse(const ModelCoefficients& coefficients);

}  // namespace rigloop::services
