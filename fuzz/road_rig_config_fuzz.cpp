// libFuzzer target: services::ParseRoadRigConfig (config/rigs/two_post_halfcar.yaml,
// four_poster.yaml). Any input must give a valid RoadSimulatorConfig or throw
// std::invalid_argument (the CLI's exit 2); yaml-cpp exceptions or any other escaping exception
// are findings.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "services/config/road_rig_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::rig_sim::RoadSimulatorConfig config =
        rigloop::services::ParseRoadRigConfig(text, "fuzz.yaml");
    std::string error;
    if (!config.Validate(&error)) __builtin_trap();  // the parser returned an invalid config
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
