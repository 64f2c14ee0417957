// libFuzzer target: services::ParseRigConfig (config/rigs/*.yaml). Any input must give a valid
// Msp25Config or throw std::invalid_argument (the CLI's exit 2); yaml-cpp exceptions or any
// other escaping exception are findings.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "services/config/rig_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::rig_sim::Msp25Config config = rigloop::services::ParseRigConfig(text, "fuzz.yaml");
    std::string error;
    if (!config.Validate(&error)) __builtin_trap();  // the parser returned an invalid config
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
