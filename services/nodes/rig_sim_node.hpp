// The rig node: announces its rig (RigInfo: id, rate, limits; a multi-channel rig's channels
// with their own limits), answers each DriveFile for its rig id with a Response, and never
// plays a drive that fails verification or exceeds the limits (it answers rejected, with the
// reason: DriveRefusal, services/campaign/rig_port.hpp). It plays on any rig_sim::Plant (the MSP25
// simulator in `rigloop node rig-sim`) or on any RigPort: `rigloop node bridge` serves a
// FileExchangeRig (services/bridge/file_exchange_rig.hpp), which files each drive for a real
// controller, and inherits the claims, the drive check and the answers unchanged.
//
// One campaign per rig (docs/process_graph.md, "One campaign per rig"): the node is the
// authority over its rig. The first drive of a campaign claims the rig for that campaign; drives
// of any other campaign are answered "rejected", naming the claim's campaign, until the
// claim ends: the campaign's final CampaignStatus, the claiming corrector's drive writer lost,
// or that same corrector moving on to its next campaign. Every change of the claim is announced
// in RigInfo. A node refuses to start while another node already announces its rig id, and a
// node that finds a rival later (both started at once) settles it by one rule both apply.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include <spdlog/fwd.h>

#include "services/campaign/rig_port.hpp"
#include "services/messages/records.hpp"

namespace rigloop::rig_sim {
class Plant;
class MultiChannelPlant;
}

namespace rigloop::services {
namespace dds {
class Participant;
}

struct RigSimNodeOptions {
  // How long a starting node listens for another node of its rig id before it announces itself.
  // Rig info is TRANSIENT_LOCAL, so a running node's announcement arrives as soon as discovery
  // has matched the two; on loopback that takes well under a second, even on a loaded host.
  std::chrono::milliseconds exclusive_check{2000};
  // What a multi-channel rig's RigInfo announces as config_digest (RoadRigConfigDigest of the
  // simulator's config; empty: none, as a controller bridge announces).
  std::string config_digest;
  // And the text it is taken over (RoadRigConfigDigestText; empty: none), announced as
  // config_values so that a corrector names the key that differs.
  std::string config_values;
};

// Thrown by the RigSimNode constructor when another node already serves the rig id.
class RigIdInUse : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class RigSimNode {
 public:
  // `plant` is not owned and must outlive the node.
  // @throws RigIdInUse naming the node (and the campaign it serves) that already announces
  //         plant.rig_id() on the domain.
  RigSimNode(dds::Participant& participant, rig_sim::Plant& plant, std::string kind,
             std::shared_ptr<spdlog::logger> log, RigSimNodeOptions options = {});
  // A multi-channel rig (a road simulator; not owned, must outlive the node): RigInfo announces
  // every drive channel with its limits and every response channel (MultiChannelPlantRigPort),
  // and only drives of exactly those channels that pass the per-channel check are played.
  // @throws RigIdInUse as above.
  RigSimNode(dds::Participant& participant, rig_sim::MultiChannelPlant& plant, std::string kind,
             std::shared_ptr<spdlog::logger> log, RigSimNodeOptions options = {});
  // Serves `rig` (not owned; must outlive the node): its info() is announced (kind included),
  // and every drive that passed the node's check is played by rig.Play. A rejected answer that
  // rig.Play returns once a stop was requested is not sent: a stopped node does not answer, and
  // the campaign re-sends the drive to its successor.
  // @throws RigIdInUse as above.
  RigSimNode(dds::Participant& participant, RigPort& rig, std::shared_ptr<spdlog::logger> log,
             RigSimNodeOptions options = {});
  ~RigSimNode();

  // Serves drives until Stop() or SIGINT/SIGTERM.
  // @throws std::runtime_error if this node had to yield its rig id to a rival node.
  void Run();
  void Stop();
  // Serves at most one drive for this rig, waiting up to `timeout`; true if one was answered.
  bool ServeOne(std::chrono::milliseconds timeout);
  int answered() const { return answered_; }
  const RigInfoRecord& info() const { return info_; }

 private:
  RigSimNode(dds::Participant& participant, std::unique_ptr<RigPort> owned, RigPort* rig,
             std::shared_ptr<spdlog::logger> log, RigSimNodeOptions options);
  struct Endpoints;
  void Announce();
  void ReleaseEndedClaim();
  void WatchRivals();
  std::unique_ptr<Endpoints> endpoints_;
  std::unique_ptr<RigPort> plant_port_;  // when constructed over a plant
  RigPort& rig_;
  std::shared_ptr<spdlog::logger> log_;
  RigInfoRecord info_;  // as announced; serving_campaign_id is the claim
  std::string claimant_;  // the drive writer (GUID) of the corrector holding the claim
  std::set<std::string> lost_writers_;  // drive writers without liveliness, or unmatched
  std::string yielded_;   // why this node gave up its rig id, if it did
  bool stop_ = false;
  int answered_ = 0;
};

}  // namespace rigloop::services
