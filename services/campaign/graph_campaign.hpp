// `rigloop campaign --mode processes`: a campaign run as the DDS process graph. Unless
// attaching to nodes that already run (other hosts, a controller bridge instead of rig-sim),
// it starts rig-sim, identifier and corrector as child processes of this executable on the
// chosen profile (logs in DIR/logs/), restarts a node that dies (bounded), sends the
// CampaignRequest, prints the corrector's CampaignStatus as progress and stops the children on
// exit or Ctrl-C. The corrector writes the campaign directory; the outcome is its final status.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <vector>
#include <ostream>
#include <string>

#include <Eigen/Core>
#include <spdlog/fwd.h>

#include "services/messages/campaign_codec.hpp"

namespace rigloop::services {

struct GraphCampaignOptions {
  std::string campaign_id;
  std::string rig_id = "msp25-sim";
  std::string rig_file;       // the rig-sim child's --rig (not used with attach)
  std::string settings_yaml;  // the effective campaign settings
  Eigen::VectorXd reference_m;
  double sample_rate_hz = 0.0;
  // A multi-channel campaign (a road simulator's, --attach only): the request's settings schema
  // (kMultiChannelSettingsSchema) and its reference of several named channels (N x n, SI),
  // instead of reference_m.
  std::string settings_schema;
  std::vector<std::string> reference_channels;
  std::vector<std::string> reference_units;
  Eigen::MatrixXd reference;
  std::string rig_yaml;  // the rig file checked against the rig node, for the corrector's DIR
  // Set: the request is sent only once the rig's RigInfo has arrived (within
  // corrector_timeout) and this accepted it; std::invalid_argument from it refuses the
  // campaign (RunGraphCampaign rethrows it; nothing is sent or played).
  std::function<void(const RigInfoRecord&)> check_rig;
  std::string out_dir;        // the corrector's campaign directory (absolute)
  bool attach = false;
  bool resume = false;
  std::string model_json;     // --model: the model object to invert; empty: identify
  std::string dds_profile;    // empty: the default loopback profile
  int dds_domain = 0;
  // The DDS partition of the front end and of every node it starts ("" the default partition;
  // unset: $RIGLOOP_DDS_PARTITION, else the default one). The nodes get the front end's
  // partition as --dds-partition, so they never fall back to an environment of their own.
  std::optional<std::string> dds_partition;
  // A secured lab (docs/security.md): the credentials directory and this front end's identity;
  // the nodes it starts take the identities rig-sim, identifier and corrector of the same
  // directory. Empty: unsecured.
  std::string security_dir;
  std::string identity = "campaign";
  std::string executable;     // rigloop, to start the nodes from; empty: this executable
  int max_restarts = 3;                               // per child
  std::chrono::milliseconds corrector_timeout{60000};  // to find a corrector for the rig
  std::chrono::milliseconds status_timeout{900000};    // silence that ends the wait
  // Each phase and replay as the corrector reports it, on `progress` (StepProgress): live when
  // it is a terminal, else one line per step.
  bool show_steps = false;
  bool live_steps = false;
};

// Runs the campaign and returns the corrector's final status (finished == true, its outcome the
// campaign's), or a status with outcome kFailed and the reason when the graph could not finish
// it (kStopped when a stop request ended the wait).
// @throws std::runtime_error if a node cannot be started or no corrector appears (or, with
//         check_rig, no rig node); std::invalid_argument from check_rig.
CampaignStatusRecord RunGraphCampaign(const GraphCampaignOptions& options, std::ostream& progress,
                                      std::shared_ptr<spdlog::logger> log);

}  // namespace rigloop::services
