// LocalIdentifier: the in-process IdentifierPort. It fits each candidate structure of a job
// with core's estimators on the estimation range, scores it on the validation range, and ranks
// the models by validation simulation fit (MATLAB `compare`, k = inf), best first; the chosen
// model is the best one whose status is usable. Specs as `rigloop identify` takes them:
//   arx:na,nb,nk  armax:na,nb,nc,nk  ararx:na,nb,nd,nk  oe:nb,nf,nk  bj:nb,nc,nd,nf,nk
//   pem:na,nb,nc,nd,nf,nk  ssest:n (subspace start, then state-space PEM).
#pragma once

#include <string>
#include <vector>

#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {

// Parses each spec as Identify would, so a campaign refuses a bad candidate before anything is
// played. @throws std::invalid_argument naming the spec and what is wrong with it.
void RequireValidCandidateSpecs(const std::vector<std::string>& specs);

class LocalIdentifier final : public IdentifierPort {
 public:
  // @throws std::invalid_argument for a malformed job (spec, ranges, data). A candidate whose
  //         estimator fails is reported with status "failed" and its message; the others go on.
  IdentificationOutcome Identify(const IdentificationJob& job) override;
};

}  // namespace rigloop::services
