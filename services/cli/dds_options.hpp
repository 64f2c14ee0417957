// The DDS options every networked subcommand shares: --dds-profile and --dds-domain.
#pragma once

#include <string>

#include "services/dds/participant.hpp"

namespace CLI {
class App;
}

namespace rigloop::services::cli {

struct DdsCliOptions {
  std::string profile_file;  // empty: the default loopback profile
  int domain_id = 0;

  dds::ParticipantOptions ToParticipantOptions(const std::string& name) const;
};

// Adds --dds-profile FILE and --dds-domain N to `command`.
void AddDdsOptions(CLI::App& command, DdsCliOptions& options);

}  // namespace rigloop::services::cli
