// The rig node: announces its rig (RigInfo: id, rate, limits), answers each DriveFile for its
// rig id with a Response, and never plays a drive that fails verification or exceeds the
// limits (it answers rejected, with the reason). It plays on any rig_sim::Plant: the MSP25
// simulator in `rigloop node rig-sim`; a controller bridge implements Plant and reuses it.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <spdlog/logger.h>

#include "services/messages/records.hpp"

namespace rigloop::rig_sim {
class Plant;
}

namespace rigloop::services {
namespace dds {
class Participant;
}

class RigSimNode {
 public:
  // `plant` is not owned and must outlive the node.
  RigSimNode(dds::Participant& participant, rig_sim::Plant& plant, std::string kind,
             std::shared_ptr<spdlog::logger> log);
  ~RigSimNode();

  // Serves drives until Stop() or SIGINT/SIGTERM.
  void Run();
  void Stop();
  // Serves at most one drive for this rig, waiting up to `timeout`; true if one was answered.
  bool ServeOne(std::chrono::milliseconds timeout);
  int answered() const { return answered_; }

 private:
  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  rig_sim::Plant& plant_;
  std::shared_ptr<spdlog::logger> log_;
  bool stop_ = false;
  int answered_ = 0;
};

}  // namespace rigloop::services
