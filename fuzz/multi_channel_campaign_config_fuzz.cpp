// libFuzzer target: services::ParseMultiChannelCampaignConfig (config/campaigns/
// multi_axis_default.yaml and any --config of a road simulator's campaign). Any input must give
// settings whose rig-independent parts validate (the session options, the Welch segments, the
// coherence threshold, orders for a state-space method) or throw std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "services/config/multi_channel_campaign_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::services::MultiChannelCampaignConfig config =
        rigloop::services::ParseMultiChannelCampaignConfig(text, "fuzz.yaml");
    rigloop::services::MultiChannelCampaignSettings settings = config.settings;
    settings.controlled = {"a"};  // the rig's default, filled in by ResolveMultiChannelChannels
    // correction.model nonlinear: the vehicle model, read from its file by the front end.
    if (settings.vehicle_model.model == rigloop::services::CorrectionModel::kNonlinear) {
      settings.vehicle_model.start = rigloop::rig_sim::RoadSimulatorConfig{};
    }
    std::string error;
    if (!settings.Validate(&error)) __builtin_trap();  // the parser returned invalid settings
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
