// LocalIdentifier: the in-process IdentifierPort (and the identifier node's). It selects a model
// from the job's candidates with core::SelectModel, the same path as `rigloop identify`: every
// family of core/model_family.hpp, fitted on the estimation range, scored from rest on the
// estimation and validation ranges (a drive is played from rest), ranked by validation
// simulation fit, the chosen model the best one that did not fail.
#pragma once

#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {

class LocalIdentifier final : public IdentifierPort {
 public:
  // @throws std::invalid_argument for a malformed job (spec, ranges, data). A candidate whose
  //         estimator fails is reported with status "failed" and its message; the others go on.
  IdentificationOutcome Identify(const IdentificationJob& job) override;
};

}  // namespace rigloop::services
