// Logging for nodes and commands: one named spdlog logger per node, all writing to stderr so
// that stdout stays free for machine-readable output.
#pragma once

#include <memory>
#include <string>

#include <spdlog/fwd.h>

namespace rigloop::services {

// Sets the level of every logger, existing and future: trace, debug, info, warn, error, off.
// @throws std::invalid_argument naming the level if it is not one of those.
void SetLogLevel(const std::string& level);

// The logger named `name` ("rig-sim", "identifier", "corrector", "campaign", ...), created on
// first use with the current level.
std::shared_ptr<spdlog::logger> Logger(const std::string& name);

}  // namespace rigloop::services
