// `rigloop node bridge`: the rig node for a real controller that plays drive files and records
// response files (docs/bridge.md). It is RigSimNode serving a FileExchangeRig: the same RigInfo
// (id, rate and limits from the rig YAML), the same claims, the same drive check and the same
// answers as the simulator's node, so the campaign side does not change.
#pragma once

#include <memory>

#include <spdlog/fwd.h>

#include "services/bridge/file_exchange_rig.hpp"
#include "services/messages/records.hpp"
#include "services/nodes/rig_sim_node.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

// The kind a bridge announces in RigInfo.
inline constexpr const char* kFileExchangeBridgeKind = "file-exchange-bridge";

class BridgeNode {
 public:
  // `rig`: id, sample rate and limits as the rig YAML states them (kind is set here).
  // @throws std::invalid_argument for invalid options or limits, or an exchange directory that
  //         cannot be made; RigIdInUse as RigSimNode.
  BridgeNode(dds::Participant& participant, RigInfoRecord rig,
             bridge::FileExchangeRigOptions exchange, std::shared_ptr<spdlog::logger> log,
             RigSimNodeOptions node_options = {});

  // Serves drives until Stop() or SIGINT/SIGTERM (a wait for a response ends too, unanswered).
  // @throws std::runtime_error as RigSimNode::Run.
  void Run() { node_.Run(); }
  void Stop() {
    rig_.Stop();
    node_.Stop();
  }
  const bridge::FileExchangeRig& rig() const { return rig_; }
  int answered() const { return node_.answered(); }

 private:
  bridge::FileExchangeRig rig_;
  RigSimNode node_;
};

}  // namespace rigloop::services
