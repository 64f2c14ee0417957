// Loading campaign settings (config/campaigns/*.yaml) into services::CampaignSettings. Every key
// is optional (the defaults are CampaignSettings' own); an unknown key, a value of the wrong
// type or one out of range is an std::invalid_argument naming the key and its line.
#pragma once

#include <string>
#include <vector>

#include "services/campaign/campaign.hpp"

namespace rigloop::services {

// Parses YAML text; `source` names it in messages (a file path, "<request>").
CampaignSettings ParseCampaignSettings(const std::string& yaml_text, const std::string& source);
// @throws std::invalid_argument naming the path if the file cannot be read.
CampaignSettings LoadCampaignSettings(const std::string& path);
// Every key the reader takes, dotted ("identification.level_m", "correction.safety.policy"):
// what the defaults file, the README and docs/correction.md must each list.
std::vector<std::string> CampaignSettingKeys();

}  // namespace rigloop::services
