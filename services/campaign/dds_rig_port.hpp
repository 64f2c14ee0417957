// RigPort over DDS: drives go out on rigloop/drive, responses come back on rigloop/response,
// keyed by rig id. Faults are handled here, so the campaign logic never sees them:
// - a response that does not match the pending drive (another rig, campaign or iteration, a
//   drive checksum that differs, a sample that fails verification) is ignored and logged;
// - when the rig node dies (its liveliness is lost) or misses the response timeout, the port
//   waits for a rig node to match again and re-sends the same drive. Re-sending is idempotent:
//   the drive keeps its campaign id, iteration and noise stream, so a simulator answers with the
//   identical response.
// One campaign per rig (docs/process_graph.md): the port binds to the one rig node that
// announces the rig id and addresses every drive to it, so no other node plays them. It refuses
// to start while the rig serves another campaign or while two live nodes announce the rig id,
// and it fails the campaign at once when the rig answers that it is busy, or when the node that
// replaces a lost one announces another rate or other limits (another rig under the same id).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>

#include <spdlog/fwd.h>

#include "services/campaign/rig_port.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

struct DdsRigPortOptions {
  std::string rig_id;
  std::string campaign_id;  // the campaign this port plays for: refused if the rig serves another
  std::chrono::milliseconds discovery_timeout{30000};  // for the rig node and its RigInfo
  // The response timeout of one play is base + factor x drive duration; a real rig needs at
  // least the drive's duration, the simulator a small fraction of it.
  std::chrono::milliseconds response_timeout_base{30000};
  double response_timeout_factor = 3.0;
  int max_sends = 6;  // the first send plus re-sends, per drive
  // Time to wait for a rig node to come back after it was lost, per re-send.
  std::chrono::milliseconds reconnect_timeout{60000};
};

class DdsRigPort : public RigPort {
 public:
  // Waits for the rig node of options.rig_id and its RigInfo.
  // @throws std::runtime_error if none appears within discovery_timeout, if the rig serves
  //         another campaign, or if two nodes announce the rig id.
  DdsRigPort(dds::Participant& participant, const DdsRigPortOptions& options,
             std::shared_ptr<spdlog::logger> log);
  ~DdsRigPort() override;

  const RigInfoRecord& info() const override { return info_; }
  ResponseRecord Play(const DriveRecord& drive) override;

  // Counters for tests and logs.
  int resends() const { return resends_; }
  int ignored() const { return ignored_; }

 private:
  struct Endpoints;
  // Takes the rig announcements received so far; true if a node joined or left.
  bool UpdateNodes();
  // Binds to the one live node of the rig, waiting up to `timeout` while there is none or
  // several; once bound, a node that joined later replaces the bound one (a restarted node
  // announces only after its start-up check found no live node of the rig id, so the bound one
  // is gone even while its liveliness lease still runs).
  // @throws std::runtime_error if it announces another rate or other limits, or if several
  //         nodes still answer after `timeout`.
  bool Bind(std::chrono::milliseconds timeout);
  // @throws std::runtime_error naming the holder if the bound node serves another campaign.
  void RefuseIfBusy(const std::string& campaign_id);
  std::unique_ptr<Endpoints> endpoints_;
  struct Node {
    RigInfoRecord info;
    std::string writer;
    bool alive = true;  // its rig info writer's liveliness
    std::uint64_t joined = 0;  // order of arrival
  };
  std::uint64_t joins_ = 0;
  std::uint64_t bound_joined_ = 0;  // Node::joined of the bound node
  std::map<std::string, Node> nodes_;  // matched announcers of the rig id, by node id
  std::set<std::string> not_alive_;    // rig info writers without liveliness now
  std::set<std::string> gone_;         // rig info writers that unmatched
  int AliveNodes() const;
  DdsRigPortOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  RigInfoRecord info_;
  int resends_ = 0;
  int ignored_ = 0;
};

}  // namespace rigloop::services
