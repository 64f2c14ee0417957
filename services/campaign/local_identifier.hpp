// LocalIdentifier: the in-process IdentifierPort (and the identifier node's). It selects a model
// from the job's candidates with core::SelectModel, the same path as `rigloop identify`: every
// family of core/model_family.hpp, fitted on the estimation range, scored from rest on the
// estimation and validation ranges (a drive is played from rest), ranked by validation
// simulation fit, the chosen model the best one that did not fail.
#pragma once

#include <atomic>

#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {

class LocalIdentifier final : public IdentifierPort {
 public:
  // `stop` (may be null; StopRequestFlag() in a command) is read inside the estimators' long
  // loops (core::ModelSelectionOptions::stop), so a signal ends even a huge fit promptly.
  explicit LocalIdentifier(const std::atomic<bool>* stop = nullptr) : stop_(stop) {}

  // @throws std::invalid_argument for a malformed job (spec, ranges, data);
  //         IdentificationStopped when *stop was set during the fit. A candidate whose
  //         estimator fails is reported with status "failed" and its message; the others go on.
  IdentificationOutcome Identify(const IdentificationJob& job) override;

 private:
  const std::atomic<bool>* stop_;
};

}  // namespace rigloop::services
