// Loading the settings of a multi-channel campaign (a road simulator's `rigloop campaign`,
// config/campaigns/multi_axis_default.yaml) into services::MultiChannelCampaignSettings, plus
// the drive channels to use. Every key is optional (the defaults are the settings struct's own);
// an unknown key (also a single-channel key such as `candidates` or `correction.learning.mode`,
// which a multi-channel campaign has no use for), a value of the wrong type or a key given twice
// is an std::invalid_argument naming the key and its line. docs/correction.md, "Several channels
// from the command line", lists every key with its reason.
#pragma once

#include <string>
#include <vector>

#include "rig_sim/multi_channel_plant.hpp"
#include "services/campaign/multi_channel_campaign.hpp"

namespace rigloop::services {

struct MultiChannelCampaignConfig {
  MultiChannelCampaignSettings settings;  // settings.controlled empty: not given (see Resolve)
  std::vector<std::string> drives;        // the drive channels to correct; empty: all the rig's
};

// Parses YAML text; `source` names it in messages.
// @throws std::invalid_argument "<source>: <key>: ... (line n)" as above.
MultiChannelCampaignConfig ParseMultiChannelCampaignConfig(const std::string& yaml_text,
                                                           const std::string& source);

// Every key the reader takes, dotted ("identification.level_m", "correction.safety.policy"):
// what the defaults file, the README and docs/correction.md must each list.
std::vector<std::string> MultiChannelCampaignSettingKeys();

// The defaults that depend on the rig, filled in and checked against it: `drives` empty -> every
// drive channel of the rig in its order; `controlled` empty -> each driven actuator's
// displacement ("<corner>.drive" -> "<corner>.displacement"). Then the settings' own Validate.
// @throws std::invalid_argument naming a drive or response channel the rig does not have (with
//         the ones it has), one named twice, or what Validate reports.
void ResolveMultiChannelChannels(const rig_sim::MultiChannelPlant& plant,
                                 MultiChannelCampaignConfig* config);

}  // namespace rigloop::services
