// The corrector node's multi-channel campaign (docs/process_graph.md, "A multi-channel corrector
// node"): a CampaignRequest of the multi-channel settings schema runs RunMultiChannelCampaign
// over a DdsMultiChannelPlant on the rig node it names, the model fitted here (no
// identification node: its request and ModelUpdate carry one output's coefficients), and writes
// the multi-channel campaign directory (MultiChannelCampaignDirectory, locked for the campaign)
// on this host: the files of the in-process campaign, rig.yaml the request's (the front end's
// rig file, checked against the rig node's RigInfo first) and report.html whatever the
// outcome. A directory with a session state is continued (ResumeMultiChannelCampaign), so a
// corrector restarted after a crash picks the campaign up where it was, and so does a request
// with the resume flag (`rigloop campaign --attach --resume DIR`), which may leave the
// reference out: then the session state's is run.
#pragma once

#include <functional>
#include <memory>

#include <spdlog/fwd.h>

#include "services/campaign/dds_rig_port.hpp"
#include "services/messages/campaign_codec.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

struct MultiChannelServeContext {
  dds::Participant* participant = nullptr;
  DdsRigPortOptions rig;  // rig_id and campaign_id are taken from the request
  // Publishes a status that is not final (each phase, each iteration).
  std::function<void(const CampaignStatusRecord&)> publish;
  // True ends the campaign before its next correction replay (the node's Stop(), a signal).
  std::function<bool()> stop;
  std::shared_ptr<spdlog::logger> log;
};

// Runs `request` (request.multi_channel()) and returns its final status (finished, with the
// outcome, the worst and per-channel e_rel of the best iteration and summary.json's text);
// `base` names the rig and campaign. A stop request ends it with outcome kStopped (summary.json
// "stopped" when it stopped between two replays; the directory stays resumable).
// @throws std::invalid_argument before anything is written or played, naming the problem: no
//         output_dir, no rig_yaml, a rig_yaml that does not parse as a road simulator's rig
//         file or is not the rig node's (RequireSameRig: rate, drive channels and limits,
//         response channels; RequireSameRigParameters: rig id, the config digest),
//         settings that do not parse or name channels the rig lacks, a reference whose
//         channels, units or rate are not the controlled channels' on this rig, a given model
//         for another rig or method; std::runtime_error if the rig node is not there, announces
//         a single-channel rig, or the directory is locked by another writer. A rig lost
//         mid-campaign (std::runtime_error from the plant) is returned as outcome kFailed, with
//         summary.json saying why.
CampaignStatusRecord ServeMultiChannelCampaign(const CampaignRequestRecord& request,
                                               const CampaignStatusRecord& base,
                                               const MultiChannelServeContext& context);

}  // namespace rigloop::services
