#include "services/dds/participant.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "services/security/lab_credentials.hpp"

namespace rigloop::services::dds {
namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;
namespace {

// XML profiles live in a process-wide registry: load each file (and the QoS) once per process,
// so several nodes composed in one process share them.
std::mutex& LoadMutex() {
  static std::mutex mutex;
  return mutex;
}

void LoadQosOnce(const fs::path& profile_file) {
  static bool loaded = false;
  if (loaded) return;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::string source;
  eprosima::fastrtps::types::ReturnCode_t rc;
  const char* env = std::getenv("RIGLOOP_DDS_QOS");
  const fs::path beside = profile_file.parent_path() / "qos.xml";
  if (env != nullptr && *env != '\0') {
    source = env;
    if (!fs::exists(source)) {
      throw std::invalid_argument("RIGLOOP_DDS_QOS names a missing file: " + source);
    }
    rc = factory->load_XML_profiles_file(source);
  } else if (fs::exists(beside)) {
    source = beside.string();
    rc = factory->load_XML_profiles_file(source);
  } else {
    source = "the compiled-in config/dds/qos.xml";
    const char* xml = EmbeddedQosXml();
    rc = factory->load_XML_profiles_string(xml, std::strlen(xml));
  }
  if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot load DDS QoS profiles from " + source);
  }
  loaded = true;
}

void LoadProfileOnce(const fs::path& file) {
  static std::set<std::string> loaded;
  const std::string key = fs::weakly_canonical(file).string();
  if (loaded.count(key) != 0) return;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(key) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot load DDS profile file " + key +
                             " (malformed XML or a profile name defined twice)");
  }
  loaded.insert(key);
}

// A template profile (lab-network.xml as shipped) carries EDIT-ME placeholders: refuse it
// rather than start a participant on an interface nobody chose.
void RefuseTemplate(const std::string& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  const std::string content = text.str();
  const auto at = content.find("EDIT-ME-");
  if (at != std::string::npos) {
    const auto end = content.find_first_of("<\" \n", at);
    throw std::invalid_argument("DDS profile " + file + " is a template: replace " +
                                content.substr(at, end - at) + " with your own value first");
  }
}

// As the Access-Permissions plugin reads a grant: its partition patterns (fnmatch, no escapes)
// against the partition's name; no pattern at all admits the default partition only.
bool PartitionGranted(const std::vector<std::string>& patterns, const std::string& partition) {
  if (patterns.empty()) return partition.empty();
  return std::any_of(patterns.begin(), patterns.end(), [&](const std::string& pattern) {
    return ::fnmatch(pattern.c_str(), partition.c_str(), FNM_NOESCAPE) == 0;
  });
}

}  // namespace

bool ParticipantOptions::Validate(std::string* error) const {
  if (domain_id < 0 || domain_id > 232) {
    if (error) *error = "DDS domain id " + std::to_string(domain_id) + " is outside 0..232";
    return false;
  }
  if (participant_profile.empty()) {
    if (error) *error = "DDS participant profile name is empty";
    return false;
  }
  if (partition && !ValidatePartition(*partition, error)) return false;
  return true;
}

std::string TrimPartition(const std::string& name) {
  const auto first = name.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const auto last = name.find_last_not_of(" \t");
  return name.substr(first, last - first + 1);
}

bool ValidatePartition(const std::string& name, std::string* error) {
  constexpr std::size_t kMaxLength = 128;
  const std::string trimmed = TrimPartition(name);
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (trimmed.size() > kMaxLength) {
    return fail("DDS partition name is " + std::to_string(trimmed.size()) +
                " characters long; at most " + std::to_string(kMaxLength));
  }
  for (std::size_t i = 0; i < trimmed.size(); ++i) {
    const char c = trimmed[i];
    const auto code = static_cast<unsigned char>(c);
    if (code < 0x20 || code == 0x7f) {
      return fail("DDS partition name holds a control character (code " + std::to_string(code) +
                  " at position " + std::to_string(i + 1) + ")");
    }
    if (c == '*' || c == '?' || c == '[') {
      return fail("DDS partition name '" + trimmed + "' holds the wildcard '" + std::string(1, c) +
                  "': a pattern would match other runs' partitions; give one plain name");
    }
    if (c == ',') {
      return fail("DDS partition name '" + trimmed +
                  "' holds ',': rigloop takes one partition name, not a list");
    }
  }
  return true;
}

std::string DescribePartition(const std::string& partition) {
  return partition.empty() ? "the default partition" : "partition '" + partition + "'";
}

std::string DefaultPartition() {
  const char* env = std::getenv("RIGLOOP_DDS_PARTITION");
  return env != nullptr ? TrimPartition(env) : "";
}

std::string ConfigDir() {
  if (const char* env = std::getenv("RIGLOOP_CONFIG_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return RIGLOOP_CONFIG_DIR;
}

std::string DefaultProfileFile() {
  if (const char* env = std::getenv("RIGLOOP_DDS_PROFILE"); env != nullptr && *env != '\0') {
    return env;
  }
  return ConfigDir() + "/dds/loopback.xml";
}

Participant::Participant(const ParticipantOptions& options) : domain_id_(options.domain_id) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (options.partition) {
    partition_ = TrimPartition(*options.partition);
  } else {
    partition_ = DefaultPartition();
    if (!ValidatePartition(partition_, &error)) {
      throw std::invalid_argument("RIGLOOP_DDS_PARTITION: " + error);
    }
  }
  profile_file_ = options.profile_file.empty() ? DefaultProfileFile() : options.profile_file;
  if (!fs::exists(profile_file_)) {
    throw std::invalid_argument("DDS profile file not found: " + profile_file_);
  }
  RefuseTemplate(profile_file_);
  {
    std::lock_guard<std::mutex> lock(LoadMutex());
    LoadQosOnce(profile_file_);
    LoadProfileOnce(profile_file_);
  }
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, qos) !=
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("no participant profile '" + options.participant_profile + "' in " +
                             profile_file_);
  }
  auto& properties = qos.properties().properties();
  const bool profile_secured =
      std::any_of(properties.begin(), properties.end(),
                  [](const auto& property) { return property.name().rfind("dds.sec.", 0) == 0; });
  if (options.security_dir.empty() && profile_secured) {
    throw std::invalid_argument("DDS profile " + profile_file_ +
                                " enables DDS Security: give --security DIR --identity NAME (or "
                                "RIGLOOP_SECURITY_DIR and RIGLOOP_IDENTITY)");
  }
  if (!options.security_dir.empty()) {
    // Checked here, with one clear line, before the plugins would log their own reasons.
    const security::VerifiedIdentity identity =
        security::VerifyIdentity(options.security_dir, options.identity);
    for (const auto& entry : security::SecurityProperties(identity.files)) {
      // Not a structured binding: clang 14 (the sanitizer build) cannot capture one in a lambda.
      const auto& name = entry.first;
      const auto& value = entry.second;
      const auto same = std::find_if(properties.begin(), properties.end(),
                                     [&](const auto& property) { return property.name() == name; });
      if (same != properties.end()) {
        same->value(value);
      } else {
        properties.emplace_back(name, value);
      }
    }
    // Fast DDS would refuse every writer and reader with its own log lines; one line instead.
    if (!PartitionGranted(identity.partitions, partition_)) {
      throw std::invalid_argument(
          identity.files.permissions + ": the grant admits the default partition only, not " +
          DescribePartition(partition_) +
          " (credentials of an earlier `rigloop security init`: issue them again, or use "
          "--dds-partition '')");
    }
    identity_ = options.identity;
    security_summary_ = "DDS Security on: identity " + options.identity + " (" + identity.subject +
                        ", role " + identity.role + ", certificate valid until " +
                        security::FormatUtc(identity.not_after) + ")";
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(options.domain_id), qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create DDS participant from profile '" +
                             options.participant_profile + "' in " + profile_file_);
  }
  // Every rigloop endpoint lives in this publisher or subscriber, so the partition is the
  // participant's: no endpoint of another partition matches any of them.
  fdds::PublisherQos publisher_qos = participant_->get_default_publisher_qos();
  fdds::SubscriberQos subscriber_qos = participant_->get_default_subscriber_qos();
  if (!partition_.empty()) {
    publisher_qos.partition().push_back(partition_.c_str());
    subscriber_qos.partition().push_back(partition_.c_str());
  }
  publisher_ = participant_->create_publisher(publisher_qos);
  subscriber_ = participant_->create_subscriber(subscriber_qos);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("cannot create DDS publisher/subscriber");
  }
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::string Participant::Where() const {
  return "domain " + std::to_string(domain_id_) + ", " + DescribePartition(partition_);
}

fdds::Topic* Participant::GetTopic(const std::string& name, const fdds::TypeSupport& type) {
  if (auto it = topics_.find(name); it != topics_.end()) return it->second;
  if (participant_->find_type(type.get_type_name()).empty()) {
    fdds::TypeSupport copy = type;
    if (copy.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot register DDS type " + type.get_type_name());
    }
  }
  fdds::Topic* topic =
      participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw std::runtime_error("cannot create DDS topic " + name);
  topics_.emplace(name, topic);
  return topic;
}

}  // namespace rigloop::services::dds
