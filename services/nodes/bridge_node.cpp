#include "services/nodes/bridge_node.hpp"

namespace rigloop::services {

namespace {

RigInfoRecord WithKind(RigInfoRecord rig) {
  rig.kind = kFileExchangeBridgeKind;
  return rig;
}

}  // namespace

BridgeNode::BridgeNode(dds::Participant& participant, RigInfoRecord rig,
                       bridge::FileExchangeRigOptions exchange,
                       std::shared_ptr<spdlog::logger> log, RigSimNodeOptions node_options)
    : rig_(WithKind(std::move(rig)), std::move(exchange), log),
      node_(participant, rig_, log, node_options) {}

}  // namespace rigloop::services
