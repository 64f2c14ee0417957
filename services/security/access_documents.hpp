// The roles of a secured lab and the two XML documents of OMG DDS Security 1.1's builtin
// access control that follow from them (docs/security.md): the governance document (how the
// domain is protected, the same for every node) and one permissions document per identity
// (which topics that identity may publish and subscribe). Plain text here; signing is
// lab_credentials.cpp's.
#pragma once

#include <ctime>
#include <string>
#include <vector>

namespace rigloop::services::security {

// What a node does on the process graph. Each role's topics are exactly those its node's
// writers and readers use (services/nodes/, services/campaign/graph_campaign.cpp):
//   rig         writes rigloop/response, rigloop/rig_info; reads rigloop/drive,
//               rigloop/campaign_status, rigloop/rig_info (rig-sim, bridge, dds echo)
//   identifier  writes rigloop/model; reads rigloop/identification_request
//   corrector   writes rigloop/drive, rigloop/identification_request, rigloop/campaign_status;
//               reads rigloop/campaign_request, rigloop/response, rigloop/model,
//               rigloop/rig_info (the corrector node, dds ping)
//   campaign    writes rigloop/campaign_request; reads rigloop/campaign_status,
//               rigloop/rig_info (the `rigloop campaign` front end)
// So only a rig reads drives and writes responses, and only a corrector writes drives.
enum class Role { kRig, kIdentifier, kCorrector, kCampaign };

std::string ToString(Role role);  // "rig", "identifier", "corrector", "campaign"
// @throws std::invalid_argument naming the text and the roles there are.
Role RoleFromString(const std::string& name);

struct RoleTopics {
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};
RoleTopics TopicsOf(Role role);

// One identity of `rigloop security init --nodes`: "NAME" takes the role its name begins with
// (rig-sim*, bridge* and echo* are rigs; identifier*, corrector*, ping* (a corrector),
// campaign*), "NAME=ROLE" names it. NAME: letters, digits, '-', '_', '.'; not starting with '.'.
struct IdentitySpec {
  std::string name;
  Role role = Role::kRig;
};
// @throws std::invalid_argument naming the entry that has no role or a bad name.
IdentitySpec ParseIdentitySpec(const std::string& text);

// The domain ids a lab's documents cover, [min, max] within 0..232.
struct DomainRange {
  int min = 0;
  int max = 232;
};

// Every participant authenticated (PKI-DH) and admitted by its permissions; discovery,
// liveliness, every RTPS message and every topic's data and metadata encrypted (AES-GCM);
// reading and writing of every rigloop/ topic access-controlled.
std::string GovernanceXml(const DomainRange& domains);

// The grant of one identity: its certificate's subject (RFC 2253), the validity of the grant,
// and the role's topics in every partition ('*'); everything else is denied.
std::string PermissionsXml(const std::string& grant_name, const std::string& subject_rfc2253,
                           std::time_t not_before, std::time_t not_after, Role role,
                           const DomainRange& domains);

}  // namespace rigloop::services::security
