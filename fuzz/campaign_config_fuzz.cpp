// libFuzzer target: services::ParseCampaignSettings (config/campaigns/*.yaml and the
// config_yaml of a campaign request from the network). Any input must give valid settings or
// throw std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "services/config/campaign_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::services::CampaignSettings settings =
        rigloop::services::ParseCampaignSettings(text, "fuzz.yaml");
    std::string error;
    if (!settings.Validate(&error)) __builtin_trap();  // the parser returned invalid settings
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
