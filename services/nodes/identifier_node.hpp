// The identifier node: answers each IdentificationRequest on the domain with a ModelUpdate
// (the fitted candidate structures, their metrics and the ranking), computed by the same
// LocalIdentifier that in-process campaigns use. A repeated request (same rig, campaign and
// request id, e.g. re-sent after a timeout) is answered from a cache, not fitted again.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include <spdlog/fwd.h>

#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

class IdentifierNode {
 public:
  IdentifierNode(dds::Participant& participant, std::unique_ptr<IdentifierPort> fitter,
                 std::shared_ptr<spdlog::logger> log);
  ~IdentifierNode();

  // Serves requests until Stop() or SIGINT/SIGTERM (StopRequested()).
  void Run();
  void Stop();
  // Serves at most one request, waiting up to `timeout`; true if one was answered.
  bool ServeOne(std::chrono::milliseconds timeout);

 private:
  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  std::unique_ptr<IdentifierPort> fitter_;
  std::shared_ptr<spdlog::logger> log_;
  bool stop_ = false;
  std::map<std::tuple<std::string, std::string, std::uint32_t>, IdentificationOutcome> cache_;
};

}  // namespace rigloop::services
