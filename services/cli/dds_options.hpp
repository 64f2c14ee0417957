// The DDS options every networked subcommand shares: --dds-profile, --dds-domain and
// --dds-partition, and the credentials of a secured lab, --security DIR and --identity NAME
// (docs/security.md).
#pragma once

#include <optional>
#include <string>

#include "services/dds/participant.hpp"

namespace CLI {
class App;
}

namespace rigloop::services::cli {

struct DdsCliOptions {
  std::string profile_file;  // empty: the default loopback profile
  int domain_id = 0;
  std::optional<std::string> partition;  // unset: $RIGLOOP_DDS_PARTITION, else the default one
  std::string security_dir;  // empty: $RIGLOOP_SECURITY_DIR, else unsecured
  std::string identity;      // empty: $RIGLOOP_IDENTITY, else default_identity
  std::string default_identity;

  // The security directory and identity in force: the options, else the environment
  // variables, else (the identity) the command's default.
  std::string EffectiveSecurityDir() const;
  std::string EffectiveIdentity() const;
  // The partition in force, trimmed ("" the default partition): the option, else the
  // environment variable. @throws std::invalid_argument naming a bad $RIGLOOP_DDS_PARTITION.
  std::string EffectivePartition() const;
  dds::ParticipantOptions ToParticipantOptions(const std::string& name) const;
};

// Adds --dds-profile FILE, --dds-domain N, --dds-partition NAME, --security DIR and
// --identity NAME to `command`;
// `default_identity` is the identity a secured run of it takes unless told otherwise.
void AddDdsOptions(CLI::App& command, DdsCliOptions& options, const std::string& default_identity);

}  // namespace rigloop::services::cli
