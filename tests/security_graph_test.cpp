// A secured lab on real Fast DDS (its builtin PKI-DH, Access-Permissions and AES-GCM-GMAC
// plugins) over loopback, domains 100-106, every test in this run's DDS partition: a secured
// processes-mode campaign gives the unsecured one's summary.json; a participant without
// credentials sees no endpoint and no sample; an identity without the permission cannot drive
// the rig; a node of another lab's CA is not let in; a secured node of the lab in another
// partition matches nothing of a secured graph and none of its drives reach the rig. Secure
// handshakes are slow on a loaded host: every wait is a generous deadline polled, never a sleep
// the result depends on.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <gtest/gtest.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/security/access_documents.hpp"
#include "services/security/lab_credentials.hpp"
#include "tests/support/process.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using rigloop::testing::ChildProcess;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::SourcePath;
using rigloop::testing::WriteText;
using DriveWriter = dds::Writer<msg::DriveFile, msg::DriveFilePubSub>;
using DriveReader = dds::Reader<msg::DriveFile, msg::DriveFilePubSub>;
using ResponseReader = dds::Reader<msg::Response, msg::ResponsePubSub>;
using RigInfoReader = dds::Reader<msg::RigInfo, msg::RigInfoPubSub>;

constexpr auto kHandshake = std::chrono::seconds(60);  // a secured ping's deadline

std::string SecureProfile() { return SourcePath("config/dds/loopback-secure.xml"); }
std::string PlainProfile() { return SourcePath("config/dds/loopback.xml"); }

// A lab with the identities these tests use, in a directory of its own.
std::string MakeLab(const std::string& tag, const std::vector<std::string>& nodes) {
  security::LabInitOptions options;
  options.dir = rigloop::testing::TempDir("security_graph_" + tag) + "/lab";
  for (const auto& node : nodes) options.identities.push_back(security::ParseIdentitySpec(node));
  security::InitLab(options);
  return options.dir;
}

// `rigloop dds echo` secured as `identity` of `lab`, answering until stopped.
std::unique_ptr<ChildProcess> StartEcho(const std::string& lab, int domain,
                                        const std::string& tag) {
  return std::make_unique<ChildProcess>(
      std::vector<std::string>{RigloopExecutable(), "dds", "echo", "--count", "0", "--dds-profile",
                               SecureProfile(), "--dds-domain", std::to_string(domain),
                               "--security", lab, "--identity", "echo"},
      "security_graph_echo_" + tag);
}

rigloop::testing::ProcessResult Ping(const std::string& lab, int domain, int timeout_s) {
  return RunProcess({RigloopExecutable(), "dds", "ping", "--samples", "2048", "--timeout",
                     std::to_string(timeout_s), "--dds-profile", SecureProfile(), "--dds-domain",
                     std::to_string(domain), "--security", lab, "--identity", "ping"},
                    std::chrono::seconds(timeout_s + 60));
}

msg::DriveFile IntruderDrive() {
  DriveRecord drive;
  drive.rig_id = "echo";
  drive.campaign_id = "intruder";
  drive.kind = DriveKind::kVerification;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Eigen::VectorXd::Constant(1024, 1e-3);
  return ToMessage(drive);
}

TEST(SecuredLab, AProcessesCampaignWithEveryNodeSecuredConvergesExactlyAsTheUnsecuredOne) {
  const std::string lab = MakeLab("campaign", {"rig-sim", "identifier", "corrector", "campaign"});
  const std::string dir = rigloop::testing::TempDir("security_graph_campaigns");
  const std::string rig_id = "secured-" + std::to_string(::getpid());
  std::vector<std::string> summaries;
  for (const bool secured : {false, true}) {
    std::vector<std::string> argv = {
        RigloopExecutable(), "campaign", "--mode", "processes",
        "--rig-id",          rig_id,     "--out",  dir + (secured ? "/secured" : "/plain")};
    if (secured) {
      argv.insert(argv.end(),
                  {"--dds-profile", SecureProfile(), "--dds-domain", "101", "--security", lab});
    } else {
      argv.insert(argv.end(), {"--dds-profile", PlainProfile(), "--dds-domain", "100"});
    }
    const auto result = RunProcess(argv, std::chrono::seconds(600));
    ASSERT_FALSE(result.timed_out) << result.err;
    ASSERT_EQ(result.exit_code, 0) << (secured ? "secured: " : "plain: ") << result.err;
    EXPECT_NE(result.out.find("campaign converged"), std::string::npos) << result.out;
    summaries.push_back(ReadText(dir + (secured ? "/secured" : "/plain") + "/summary.json"));
    ASSERT_FALSE(summaries.back().empty());
  }
  // Every field bit for bit but the wall times.
  EXPECT_EQ(rigloop::testing::SummaryDifference(summaries[0], summaries[1]), "");
  // Every secured node logged its participant as secured (no node fell back to plain).
  for (const char* node : {"rig-sim", "identifier", "corrector"}) {
    const std::string log = ReadText(dir + "/secured/logs/" + node + ".log");
    EXPECT_NE(log.find("DDS Security on: identity " + std::string(node)), std::string::npos)
        << node << ": " << log;
  }
}

TEST(SecuredLab, AParticipantWithoutCredentialsSeesNoEndpointAndNoSample) {
  const std::string lab = MakeLab("unauthenticated", {"echo", "ping"});
  const int domain = 102;
  dds::ParticipantOptions plain;
  plain.profile_file = PlainProfile();
  plain.domain_id = domain;
  plain.name = "unauthenticated";
  // In this run's partition, as the secured pair: only security keeps it out.
  dds::Participant outsider(plain);
  auto echo = StartEcho(lab, domain, "unauthenticated");
  {
    DriveReader drives(outsider, dds::kDriveTopic.topic, dds::kDriveTopic.reader_profile);
    ResponseReader responses(outsider, dds::kResponseTopic.topic,
                             dds::kResponseTopic.reader_profile);
    RigInfoReader rig_info(outsider, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.reader_profile);
    // The secured pair exchanges a drive on this domain meanwhile; the outsider's readers are
    // watched (every 100 ms) for the whole exchange and 10 s after it.
    ChildProcess ping({RigloopExecutable(), "dds", "ping", "--samples", "2048", "--timeout", "90",
                       "--dds-profile", SecureProfile(), "--dds-domain", std::to_string(domain),
                       "--security", lab, "--identity", "ping"},
                      "security_graph_ping");
    int max_matched = 0, samples = 0;
    auto watch = [&] {
      max_matched =
          std::max({max_matched, drives.matched(), responses.matched(), rig_info.matched()});
      samples += drives.Take(dds::Milliseconds(50)).has_value();
      samples += responses.Take(dds::Milliseconds(50)).has_value();
      samples += rig_info.Take(dds::Milliseconds(0)).has_value();
    };
    const auto deadline = Clock::now() + std::chrono::seconds(150);
    while (ping.Running() && Clock::now() < deadline) watch();
    ASSERT_EQ(ping.Wait(std::chrono::milliseconds(1000)), 0)
        << ping.Stderr() << "\necho: " << echo->Stderr();
    const auto until = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < until) watch();
    EXPECT_EQ(max_matched, 0);
    EXPECT_EQ(samples, 0);
  }
  // Its drive (its own readers gone, so nothing of its own matches it) reaches no rig.
  DriveWriter intruder(outsider, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile);
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < until) {
    if (intruder.total_matched() == 0) intruder.Write(IntruderDrive());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the pace of the attempts
  }
  EXPECT_EQ(intruder.total_matched(), 0);
  EXPECT_TRUE(echo->Running());
  EXPECT_EQ(echo->Stderr().find("campaign intruder"), std::string::npos) << echo->Stderr();
  EXPECT_NE(echo->Stderr().find("received drive 0 of campaign ping-"), std::string::npos)
      << echo->Stderr();
}

TEST(SecuredLab, AnIdentityWithoutThePermissionToWriteDrivesCannotDriveTheRig) {
  const std::string lab = MakeLab("no_permission", {"echo", "ping", "campaign"});
  const int domain = 103;
  auto echo = StartEcho(lab, domain, "no_permission");

  // With its own access control on, the campaign identity cannot even create a drive writer.
  dds::ParticipantOptions options;
  options.profile_file = PlainProfile();
  options.domain_id = domain;
  options.security_dir = lab;
  options.identity = "campaign";
  dds::Participant campaign(options);
  EXPECT_THROW(DriveWriter(campaign, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile),
               std::runtime_error);

  // A participant that authenticates as campaign (valid certificate and key) but leaves its own
  // access control out, as a modified program would, creates the writer and publishes a
  // drive: the rig's access control admits it to nothing.
  const security::IdentityFiles files = security::FilesOf(lab, "campaign");
  const std::string profile = WriteText(
      rigloop::testing::TempDir("security_graph_intruder") + "/intruder.xml",
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\"><profiles>\n"
      "<transport_descriptors><transport_descriptor><transport_id>udp_intruder</transport_id>"
      "<type>UDPv4</type><maxInitialPeersRange>32</maxInitialPeersRange><interfaceWhiteList>"
      "<address>127.0.0.1</address></interfaceWhiteList></transport_descriptor>"
      "</transport_descriptors>\n"
      "<participant profile_name=\"intruder\"><rtps><userTransports><transport_id>udp_intruder"
      "</transport_id></userTransports><useBuiltinTransports>false</useBuiltinTransports>"
      "<propertiesPolicy><properties>"
      "<property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>"
      "<property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://" +
          files.identity_ca +
          "</value></property>"
          "<property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://" +
          files.certificate +
          "</value></property>"
          "<property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://" +
          files.private_key +
          "</value></property>"
          "<property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></"
          "property>"
          "</properties></propertiesPolicy>"
          "<builtin><metatrafficUnicastLocatorList><locator><udpv4><address>127.0.0.1</address>"
          "</udpv4></locator></metatrafficUnicastLocatorList><initialPeersList><locator><udpv4>"
          "<address>127.0.0.1</address></udpv4></locator></initialPeersList></builtin>"
          "<defaultUnicastLocatorList><locator><udpv4><address>127.0.0.1</address></udpv4>"
          "</locator></defaultUnicastLocatorList>"
          "</rtps></participant>\n</profiles></dds>\n");
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  ASSERT_EQ(factory->load_XML_profiles_file(profile),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  fdds::DomainParticipant* intruder = factory->create_participant_with_profile(domain, "intruder");
  ASSERT_NE(intruder, nullptr);
  fdds::TypeSupport type(new msg::DriveFilePubSub());
  ASSERT_EQ(type.register_type(intruder), eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  fdds::Topic* topic =
      intruder->create_topic(dds::kDriveTopic.topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(topic, nullptr);
  // In the echo's partition (this run's), so that only access control can keep it out.
  fdds::PublisherQos publisher_qos = intruder->get_default_publisher_qos();
  const std::string partition = dds::DefaultPartition();
  if (!partition.empty()) publisher_qos.partition().push_back(partition.c_str());
  fdds::Publisher* publisher = intruder->create_publisher(publisher_qos);
  fdds::DataWriter* writer =
      publisher->create_datawriter_with_profile(topic, dds::kDriveTopic.writer_profile);
  ASSERT_NE(writer, nullptr);

  // Its drives go out for as long as a legitimate corrector takes to match and be answered.
  const auto ping = Ping(lab, domain, 90);
  EXPECT_EQ(ping.exit_code, 0) << ping.err << "\necho: " << echo->Stderr();
  msg::DriveFile drive = IntruderDrive();
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < until) {
    writer->write(&drive);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the pace of the attempts
  }
  fdds::PublicationMatchedStatus matched;
  writer->get_publication_matched_status(matched);
  EXPECT_EQ(matched.total_count, 0);
  EXPECT_TRUE(echo->Running());
  EXPECT_EQ(echo->Stderr().find("campaign intruder"), std::string::npos) << echo->Stderr();
  EXPECT_NE(echo->Stderr().find("of campaign ping-"), std::string::npos) << echo->Stderr();
  intruder->delete_contained_entities();
  factory->delete_participant(intruder);
}

TEST(SecuredLab, ANodeWithACertificateOfAnotherCaIsNotLetIn) {
  const std::string lab = MakeLab("home", {"echo", "ping"});
  const std::string other = MakeLab("foreign", {"ping"});
  const int domain = 104;
  auto echo = StartEcho(lab, domain, "foreign");
  // The other lab's ping never matches the echo (exit 1, "no echo node matched")...
  const auto foreign = Ping(other, domain, 25);
  EXPECT_EQ(foreign.exit_code, 1) << foreign.err;
  EXPECT_NE(foreign.err.find("no echo node matched"), std::string::npos) << foreign.err;
  // ...while this lab's does, on the same domain, with the same echo.
  const auto home = Ping(lab, domain, 90);
  EXPECT_EQ(home.exit_code, 0) << home.err << "\necho: " << echo->Stderr();
  EXPECT_TRUE(echo->Running());
}

// The permissions grant every partition: a secured echo and ping in a partition of their own
// make a round trip, a secured participant of the same lab and identity in that partition sees
// the echo (a positive control), and one in another partition matches none of its endpoints,
// receives nothing and its drives never reach it.
TEST(SecuredLab, ASecuredNodeOfTheLabInAnotherPartitionMatchesNothingOfTheGraph) {
  const std::string lab = MakeLab("partitions", {"echo", "ping"});
  const int domain = 106;
  const std::string mine = dds::DefaultPartition() + "-secured";
  const std::string other = dds::DefaultPartition() + "-other";
  ChildProcess echo({RigloopExecutable(), "dds", "echo", "--count", "0", "--dds-profile",
                     SecureProfile(), "--dds-domain", std::to_string(domain), "--dds-partition",
                     mine, "--security", lab, "--identity", "echo"},
                    "security_graph_echo_partitions");
  auto secured_in = [&](const std::string& partition) {
    dds::ParticipantOptions options;
    options.profile_file = SecureProfile();
    options.domain_id = domain;
    options.partition = partition;
    options.security_dir = lab;
    options.identity = "ping";
    options.name = "partition " + partition;
    return std::make_unique<dds::Participant>(options);
  };
  auto inside = secured_in(mine);
  auto outside = secured_in(other);
  RigInfoReader inside_info(*inside, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.reader_profile);
  RigInfoReader outside_info(*outside, dds::kRigInfoTopic.topic,
                             dds::kRigInfoTopic.reader_profile);
  ResponseReader outside_responses(*outside, dds::kResponseTopic.topic,
                                   dds::kResponseTopic.reader_profile);
  DriveWriter outside_drives(*outside, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile);

  ChildProcess ping({RigloopExecutable(), "dds", "ping", "--samples", "2048", "--timeout", "90",
                     "--dds-profile", SecureProfile(), "--dds-domain", std::to_string(domain),
                     "--dds-partition", mine, "--security", lab, "--identity", "ping"},
                    "security_graph_ping_partitions");
  int outside_matched = 0, outside_samples = 0, inside_samples = 0;
  auto next_write = Clock::now();
  auto watch = [&] {
    outside_matched = std::max({outside_matched, outside_info.matched(),
                                outside_responses.matched(), outside_drives.total_matched()});
    outside_samples += outside_info.Take(dds::Milliseconds(50)).has_value();
    outside_samples += outside_responses.Take(dds::Milliseconds(50)).has_value();
    inside_samples += inside_info.Take(dds::Milliseconds(0)).has_value();
    if (outside_drives.total_matched() == 0 && Clock::now() >= next_write) {
      outside_drives.Write(IntruderDrive());
      next_write = Clock::now() + std::chrono::milliseconds(500);  // the pace of the attempts
    }
  };
  const auto deadline = Clock::now() + std::chrono::seconds(150);
  while (ping.Running() && Clock::now() < deadline) watch();
  ASSERT_EQ(ping.Wait(std::chrono::milliseconds(1000)), 0)
      << ping.Stderr() << "\necho: " << echo.Stderr();
  // Until the lab's own participant in the echo's partition has had the echo's rig info, and
  // 10 s more.
  const auto inside_deadline = Clock::now() + kHandshake;
  while (inside_samples == 0 && Clock::now() < inside_deadline) watch();
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < until) watch();
  EXPECT_GT(inside_samples, 0) << "the positive control: same lab, same identity, same partition";
  EXPECT_EQ(outside_matched, 0);
  EXPECT_EQ(outside_samples, 0);
  EXPECT_NE(echo.Stderr().find("partition '" + mine + "'"), std::string::npos) << echo.Stderr();
  EXPECT_NE(echo.Stderr().find("received drive 0 of campaign ping-"), std::string::npos)
      << echo.Stderr();
  EXPECT_EQ(echo.Stderr().find("campaign intruder"), std::string::npos) << echo.Stderr();
  EXPECT_TRUE(echo.Running());
}

// The secured profile for networks without multicast (unicast initial peers), filled in for
// one host: a secured round trip through it.
TEST(SecuredLab, TheInitialPeersProfileCarriesASecuredRoundTrip) {
  const std::string lab = MakeLab("peers", {"echo", "ping"});
  std::string text = ReadText(SourcePath("config/dds/lab-peers-secure.xml"));
  for (const std::string placeholder : {"EDIT-ME-INTERFACE-ADDRESS", "EDIT-ME-PEER-ADDRESS"}) {
    for (auto at = text.find(placeholder); at != std::string::npos; at = text.find(placeholder)) {
      text.replace(at, placeholder.size(), "127.0.0.1");
    }
  }
  const std::string dir = rigloop::testing::TempDir("security_graph_peers_profile");
  const std::string profile = WriteText(dir + "/lab-peers-secure.xml", text);
  std::filesystem::copy_file(SourcePath("config/dds/qos.xml"), dir + "/qos.xml");
  const std::string domain = "105";
  ChildProcess echo({RigloopExecutable(), "dds", "echo", "--count", "1", "--timeout", "150",
                     "--dds-profile", profile, "--dds-domain", domain, "--security", lab},
                    "security_graph_peers_echo");
  const auto ping =
      RunProcess({RigloopExecutable(), "dds", "ping", "--samples", "4096", "--timeout", "90",
                  "--dds-profile", profile, "--dds-domain", domain, "--security", lab},
                 std::chrono::seconds(150));
  EXPECT_EQ(ping.exit_code, 0) << ping.err << "\necho: " << echo.Stderr();
  EXPECT_EQ(echo.Wait(std::chrono::milliseconds(30000)), 0) << echo.Stderr();
  EXPECT_NE(echo.Stderr().find("DDS Security on: identity echo"), std::string::npos)
      << echo.Stderr();
}

}  // namespace
}  // namespace rigloop::services
