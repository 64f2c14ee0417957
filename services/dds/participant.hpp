// The DDS participant every rigloop node uses: created from a named participant profile in a
// transport XML file (config/dds/loopback.xml by default), with the topic QoS profiles of
// config/dds/qos.xml. A program whose profile fails to load refuses to start: the constructor
// throws, so no entity ever falls back to Fast DDS's default (multicast) discovery.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TypeSupport;
}  // namespace eprosima::fastdds::dds

namespace rigloop::services::dds {

struct ParticipantOptions {
  std::string profile_file;  // transport profile XML; empty: DefaultProfileFile()
  int domain_id = 0;         // 0..232
  std::string participant_profile = "rigloop_participant";
  std::string name = "rigloop";  // shown in discovery, e.g. "rigloop rig-sim"
  // DDS Security (docs/security.md): the credentials directory of `rigloop security init` and
  // the identity in it. Empty: an unsecured participant, which a profile that enables the
  // security plugins refuses.
  std::string security_dir;
  std::string identity;
  // The DDS partition of the participant's publisher and subscriber (docs/process_graph.md,
  // "Partitions"): endpoints match only within one partition, so concurrent runs on one domain
  // never see each other. Unset: DefaultPartition(). "" (or white space): the default partition.
  std::optional<std::string> partition;

  // False (with a message naming the field) for an out-of-range domain, an empty profile name or
  // a partition name ValidatePartition refuses.
  bool Validate(std::string* error) const;
};

// The partition a participant takes when none is given: $RIGLOOP_DDS_PARTITION, else "" (the
// default partition). White space around the name is trimmed.
std::string DefaultPartition();
// `name` trimmed of surrounding white space ("" is the default partition).
std::string TrimPartition(const std::string& name);
// False, with one line naming the problem, unless the trimmed `name` is a partition rigloop
// uses: at most 128 characters, no control characters, none of the wildcards * ? [ (a pattern
// would match other runs' partitions) and no ',' (one name, not a list).
bool ValidatePartition(const std::string& name, std::string* error);
// "partition 'NAME'", or "the default partition" for "".
std::string DescribePartition(const std::string& partition);

// The directory of rigloop's config files: $RIGLOOP_CONFIG_DIR, else the source tree's config/.
std::string ConfigDir();
// $RIGLOOP_DDS_PROFILE, else ConfigDir()/dds/loopback.xml.
std::string DefaultProfileFile();
// config/dds/qos.xml as compiled into the program (the last fallback of the QoS search).
const char* EmbeddedQosXml();

class Participant {
 public:
  // Loads the QoS profiles (first of: $RIGLOOP_DDS_QOS, qos.xml beside the profile file, the
  // compiled-in copy), then the transport profile file, then creates the participant. With a
  // security directory the identity's credentials are verified first (VerifyIdentity) and the
  // builtin plugins' properties added to the profile's.
  // @throws std::invalid_argument if options are invalid, the profile file does not exist, the
  //         credentials do not verify ("FILE: why"), or the profile enables security and no
  //         credentials are given; std::runtime_error if a profile fails to load or the
  //         participant cannot be created.
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  const std::string& profile_file() const { return profile_file_; }
  int domain_id() const { return domain_id_; }
  // The partition in force ("" the default partition), and "domain N, partition 'P'" for logs.
  const std::string& partition() const { return partition_; }
  std::string Where() const;
  // The verified identity of a secured participant ("" when unsecured), its certificate's
  // subject and end of validity (UTC).
  const std::string& identity() const { return identity_; }
  const std::string& security_summary() const { return security_summary_; }

  // The topic `name` of the given type, registering the type and creating the topic on first
  // use. @throws std::runtime_error if either fails.
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& name,
                                          const eprosima::fastdds::dds::TypeSupport& type);

 private:
  std::string profile_file_;
  int domain_id_ = 0;
  std::string partition_;
  std::string identity_;
  std::string security_summary_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

}  // namespace rigloop::services::dds
