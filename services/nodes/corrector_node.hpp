// The corrector node: runs campaigns from CampaignRequests. For each request it reaches the rig
// through DdsRigPort and the identifier node through DdsIdentifierPort, runs the same
// CampaignRunner as `rigloop campaign --mode in-process`, persists the campaign directory
// (CampaignDirectory, locked for the campaign: no two correctors write one directory) when the
// request names one, and publishes a CampaignStatus after every step and a final one carrying
// summary.json. A campaign stopped by a signal ends without a result: its directory stays
// resumable, as the last recorded iteration left it. A request of the multi-channel settings
// schema (a road simulator's) runs the multi-channel campaign instead
// (services/nodes/multi_channel_corrector.hpp); a single-channel request for a rig that
// announces several drive channels fails with one line saying so.
#pragma once

#include <chrono>
#include <memory>
#include <set>
#include <utility>
#include <string>

#include <fastdds/rtps/common/Guid.h>
#include <spdlog/fwd.h>

#include "services/campaign/dds_identifier_port.hpp"
#include "services/campaign/dds_rig_port.hpp"
#include "services/messages/campaign_codec.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

struct CorrectorNodeOptions {
  std::string rig_id;  // serve only this rig's requests; empty: any rig
  // Serve only this campaign (a processes-mode campaign starts its own corrector for it);
  // empty: any campaign of the rig.
  std::string campaign_id;
  DdsRigPortOptions rig;            // rig.rig_id is taken from each request
  DdsIdentifierPortOptions identifier;
};

class CorrectorNode {
 public:
  CorrectorNode(dds::Participant& participant, CorrectorNodeOptions options,
                std::shared_ptr<spdlog::logger> log);
  ~CorrectorNode();

  // Serves campaign requests until Stop() or SIGINT/SIGTERM.
  void Run();
  void Stop();
  // Serves at most one request, waiting up to `timeout`; true if one was run.
  bool ServeOne(std::chrono::milliseconds timeout);

 private:
  // A request of the multi-channel settings schema (services/nodes/multi_channel_corrector).
  bool ServeMultiChannel(const CampaignRequestRecord& request, const CampaignStatusRecord& base);
  // After a stop's final status: waits up to 1 s for its acknowledgement while a front end's
  // request writer is there.
  void AcknowledgeBeforeStopping();

  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  dds::Participant& participant_;
  CorrectorNodeOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  bool stop_ = false;
  // Campaign requests are TRANSIENT_LOCAL (a late corrector still gets one): each is run once.
  std::set<std::pair<std::string, std::string>> served_;
  std::set<eprosima::fastrtps::rtps::GUID_t> gone_;  // request writers lost (front ends gone)
};

}  // namespace rigloop::services
