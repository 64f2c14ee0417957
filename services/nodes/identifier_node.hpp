// The identifier node: answers each IdentificationRequest on the domain with a ModelUpdate
// (the fitted candidate structures, their metrics and the ranking), computed by the same
// LocalIdentifier that in-process campaigns use. A repeated request (same rig, campaign and
// request id, e.g. re-sent after a timeout) is answered from a cache, not fitted again.
// The fit reads the node's stop flag inside the estimators' loops (core::StopFlag), so Stop()
// or a signal ends a fit under way within one block of its work, without an answer.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include <spdlog/fwd.h>

#include "core/estimation_result.hpp"
#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

class IdentifierNode {
 public:
  IdentifierNode(dds::Participant& participant, std::shared_ptr<spdlog::logger> log);
  ~IdentifierNode();

  // Serves requests until Stop() or SIGINT/SIGTERM (StopRequested(), passed on to the node's
  // flag within 20 ms, so that a fit under way sees it too).
  void Run();
  // Ends Run() and a fit under way (no answer to its request: a resumed campaign asks again).
  // Any thread may call it.
  void Stop();
  // Serves at most one request, waiting up to `timeout`; true if one was answered.
  bool ServeOne(std::chrono::milliseconds timeout);

 private:
  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  core::StopFlag stop_{false};
  std::unique_ptr<IdentifierPort> fitter_;  // a LocalIdentifier reading stop_
  std::shared_ptr<spdlog::logger> log_;
  std::map<std::tuple<std::string, std::string, std::uint32_t>, IdentificationOutcome> cache_;
};

}  // namespace rigloop::services
