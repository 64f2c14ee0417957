#include "services/security/access_documents.hpp"

#include <sstream>
#include <stdexcept>

#include "services/dds/topics.hpp"

namespace rigloop::services::security {
namespace {

namespace t = dds;

std::string IsoUtc(std::time_t time) {
  std::tm tm{};
  gmtime_r(&time, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &tm);
  return text;
}

std::string XmlEscaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

void Domains(std::ostream& out, const DomainRange& domains, const char* indent) {
  out << indent << "<domains>\n"
      << indent << "  <id_range><min>" << domains.min << "</min><max>" << domains.max
      << "</max></id_range>\n"
      << indent << "</domains>\n";
}

// A publish/subscribe criterion without <partitions> admits only the default partition (DDS
// Security 1.1), so a run in a partition of its own (--dds-partition, every test run) would be
// refused. Partitions separate runs, not trust: the grant admits every partition ('*' matches
// the default one too); identity and topics stay the security boundary (docs/security.md).
constexpr const char* kGrantedPartitions = "*";

void TopicList(std::ostream& out, const char* tag, const std::vector<std::string>& topics) {
  if (topics.empty()) return;
  out << "        <" << tag << ">\n          <topics>\n";
  for (const auto& topic : topics)
    out << "            <topic>" << XmlEscaped(topic) << "</topic>\n";
  out << "          </topics>\n          <partitions>\n            <partition>"
      << kGrantedPartitions << "</partition>\n          </partitions>\n        </" << tag
      << ">\n";
}

bool StartsWith(const std::string& text, const char* prefix) { return text.rfind(prefix, 0) == 0; }

}  // namespace

std::string ToString(Role role) {
  switch (role) {
    case Role::kRig:
      return "rig";
    case Role::kIdentifier:
      return "identifier";
    case Role::kCorrector:
      return "corrector";
    case Role::kCampaign:
      return "campaign";
  }
  return "?";
}

Role RoleFromString(const std::string& name) {
  for (Role role : {Role::kRig, Role::kIdentifier, Role::kCorrector, Role::kCampaign}) {
    if (ToString(role) == name) return role;
  }
  throw std::invalid_argument("unknown role '" + name +
                              "' (roles: rig, identifier, corrector, campaign)");
}

RoleTopics TopicsOf(Role role) {
  switch (role) {
    case Role::kRig:
      return {{t::kResponseTopic.topic, t::kRigInfoTopic.topic},
              {t::kDriveTopic.topic, t::kCampaignStatusTopic.topic, t::kRigInfoTopic.topic}};
    case Role::kIdentifier:
      return {{t::kModelTopic.topic}, {t::kIdentificationRequestTopic.topic}};
    case Role::kCorrector:
      return {{t::kDriveTopic.topic, t::kIdentificationRequestTopic.topic,
               t::kCampaignStatusTopic.topic},
              {t::kCampaignRequestTopic.topic, t::kResponseTopic.topic, t::kModelTopic.topic,
               t::kRigInfoTopic.topic}};
    case Role::kCampaign:
      return {{t::kCampaignRequestTopic.topic},
              {t::kCampaignStatusTopic.topic, t::kRigInfoTopic.topic}};
  }
  return {};
}

IdentitySpec ParseIdentitySpec(const std::string& text) {
  IdentitySpec spec;
  const auto equals = text.find('=');
  spec.name = text.substr(0, equals);
  if (spec.name.empty() || spec.name.front() == '.' || spec.name.size() > 64) {
    throw std::invalid_argument("identity '" + text +
                                "': a name of 1 to 64 characters, not starting with '.'");
  }
  for (const char c : spec.name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) {
      throw std::invalid_argument("identity '" + spec.name +
                                  "': only letters, digits, '-', '_' and '.' in a name");
    }
  }
  if (equals != std::string::npos) {
    spec.role = RoleFromString(text.substr(equals + 1));
    return spec;
  }
  const std::string& n = spec.name;
  if (StartsWith(n, "rig-sim") || StartsWith(n, "bridge") || StartsWith(n, "echo")) {
    spec.role = Role::kRig;
  } else if (StartsWith(n, "identifier")) {
    spec.role = Role::kIdentifier;
  } else if (StartsWith(n, "corrector") || StartsWith(n, "ping")) {
    spec.role = Role::kCorrector;
  } else if (StartsWith(n, "campaign")) {
    spec.role = Role::kCampaign;
  } else {
    throw std::invalid_argument("identity '" + n +
                                "' has no role: name it NAME=ROLE (rig, identifier, corrector, "
                                "campaign), or start the name with rig-sim, bridge, echo, "
                                "identifier, corrector, ping or campaign");
  }
  return spec;
}

std::string GovernanceXml(const DomainRange& domains) {
  std::ostringstream out;
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<!-- rigloop lab governance (OMG DDS Security 1.1), written by `rigloop security init`"
         " and signed by the permissions CA. -->\n"
      << "<dds>\n  <domain_access_rules>\n    <domain_rule>\n";
  Domains(out, domains, "      ");
  out << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
      << "      <enable_join_access_control>true</enable_join_access_control>\n"
      << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
      << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
      << "      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>\n"
      << "      <topic_access_rules>\n        <topic_rule>\n"
      << "          <topic_expression>rigloop/*</topic_expression>\n"
      << "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      << "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
      << "          <enable_read_access_control>true</enable_read_access_control>\n"
      << "          <enable_write_access_control>true</enable_write_access_control>\n"
      << "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
      << "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
      << "        </topic_rule>\n      </topic_access_rules>\n"
      << "    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return out.str();
}

std::string PermissionsXml(const std::string& grant_name, const std::string& subject_rfc2253,
                           std::time_t not_before, std::time_t not_after, Role role,
                           const DomainRange& domains) {
  const RoleTopics topics = TopicsOf(role);
  std::ostringstream out;
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<!-- rigloop permissions of one identity (role " << ToString(role)
      << "), written by `rigloop security init` and signed by the permissions CA. -->\n"
      << "<dds>\n  <permissions>\n    <grant name=\"" << XmlEscaped(grant_name) << "\">\n"
      << "      <subject_name>" << XmlEscaped(subject_rfc2253) << "</subject_name>\n"
      << "      <validity>\n        <not_before>" << IsoUtc(not_before) << "</not_before>\n"
      << "        <not_after>" << IsoUtc(not_after) << "</not_after>\n      </validity>\n"
      << "      <allow_rule>\n";
  Domains(out, domains, "        ");
  TopicList(out, "publish", topics.publish);
  TopicList(out, "subscribe", topics.subscribe);
  out << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  "
         "</permissions>\n</dds>\n";
  return out.str();
}

}  // namespace rigloop::services::security
