// DdsRigPort against a real rig node process (`rigloop dds echo`, a perfect stand-in rig) on
// the loopback profile: the normal play, stale and tampered responses ignored, and a rig node
// killed with SIGKILL mid-play and restarted, after which the port re-sends the same drive; and
// a second node that announces the rig id while the port is bound (another rig under the same
// id, as in issue 10 finding 4) never answers the campaign's drives. Domain ids 44-46 and 61
// belong to this file.
#include <signal.h>

#include <future>
#include <thread>

#include <gtest/gtest.h>

#include "services/campaign/dds_rig_port.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/nodes/rig_sim_node.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::ChildProcess;
using std::chrono::milliseconds;

std::string Profile() { return rigloop::testing::SourcePath("config/dds/loopback.xml"); }

std::unique_ptr<ChildProcess> StartEcho(int domain, const std::string& rig_id, double delay_s) {
  return std::make_unique<ChildProcess>(
      std::vector<std::string>{rigloop::testing::RigloopExecutable(), "dds", "echo",
                               "--dds-profile", Profile(), "--dds-domain", std::to_string(domain),
                               "--rig-id", rig_id, "--count", "0", "--timeout", "120", "--delay",
                               std::to_string(delay_s)},
      "rig_port_echo");
}

dds::ParticipantOptions Loopback(int domain) {
  dds::ParticipantOptions options;
  options.profile_file = Profile();
  options.domain_id = domain;
  return options;
}

DriveRecord MakeDrive(const std::string& rig_id, std::uint32_t iteration) {
  DriveRecord drive;
  drive.rig_id = rig_id;
  drive.campaign_id = "port-test";
  drive.iteration = iteration;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Eigen::VectorXd::LinSpaced(8192, 0.0, 0.01) * (1.0 + iteration);
  return drive;
}

DdsRigPortOptions PortOptions(const std::string& rig_id) {
  DdsRigPortOptions options;
  options.rig_id = rig_id;
  options.discovery_timeout = milliseconds(20000);
  options.response_timeout_base = milliseconds(20000);
  options.reconnect_timeout = milliseconds(20000);
  return options;
}

TEST(DdsRigPort, PlaysADriveAndLearnsTheRig) {
  auto echo = StartEcho(44, "rig-a", 0.0);
  dds::Participant participant(Loopback(44));
  DdsRigPort port(participant, PortOptions("rig-a"), Logger("test-port"));
  EXPECT_EQ(port.info().kind, "echo");
  EXPECT_DOUBLE_EQ(port.info().sample_rate_hz, 1024.0);
  const DriveRecord drive = MakeDrive("rig-a", 1);
  const ResponseRecord response = port.Play(drive);
  EXPECT_FALSE(response.rejected);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.displacement_m, drive.drive_m, 0.0));
  EXPECT_EQ(port.resends(), 0);
}

TEST(DdsRigPort, IgnoresStaleAndTamperedResponses) {
  auto echo = StartEcho(45, "rig-b", 1.0);  // answers after 1 s: time to inject fakes
  dds::Participant participant(Loopback(45));
  DdsRigPort port(participant, PortOptions("rig-b"), Logger("test-port"));
  dds::Writer<msg::Response, msg::ResponsePubSub> fakes(participant, dds::kResponseTopic.topic,
                                                        dds::kResponseTopic.writer_profile);
  const DriveRecord drive = MakeDrive("rig-b", 2);
  auto played = std::async(std::launch::async, [&] { return port.Play(drive); });

  ResponseRecord stale;  // right campaign, an earlier iteration
  stale.rig_id = "rig-b";
  stale.campaign_id = "port-test";
  stale.iteration = 1;
  stale.drive_checksum = DriveChecksum(MakeDrive("rig-b", 1).drive_m);
  stale.displacement_m = Eigen::VectorXd::Zero(8192);
  fakes.Write(ToMessage(stale));
  ResponseRecord tampered = stale;  // the pending iteration, but its samples do not verify
  tampered.iteration = 2;
  tampered.drive_checksum = DriveChecksum(drive.drive_m);
  msg::Response message = ToMessage(tampered);
  message.samples()[10] = 1.0;
  fakes.Write(message);

  const ResponseRecord response = played.get();
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.displacement_m, drive.drive_m, 0.0));
  EXPECT_GE(port.ignored(), 2);
}

TEST(DdsRigPort, RigNodeKilledMidPlayIsWaitedForAndTheDriveResent) {
  auto echo = StartEcho(46, "rig-c", 2.0);  // a 2 s "play"
  dds::Participant participant(Loopback(46));
  DdsRigPort port(participant, PortOptions("rig-c"), Logger("test-port"));
  const DriveRecord drive = MakeDrive("rig-c", 3);
  auto played = std::async(std::launch::async, [&] { return port.Play(drive); });
  // Kill it while it "plays": once it logged the drive's arrival (polled, no fixed sleep).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (echo->Stderr().find("received drive 3") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_NE(echo->Stderr().find("received drive 3"), std::string::npos) << echo->Stderr();
  echo->Signal(SIGKILL);
  echo->Wait(milliseconds(5000));
  auto restarted = StartEcho(46, "rig-c", 0.0);
  ASSERT_EQ(played.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const ResponseRecord response = played.get();
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.displacement_m, drive.drive_m, 0.0));
  EXPECT_GE(port.resends(), 1);
}

TEST(DdsRigPort, ASecondNodeUnderTheRigIdNeverAnswersTheCampaign) {
  const auto config = LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_no_specimen.yaml"));
  rig_sim::Msp25Config rig_config = config;
  rig_config.rig_id = "rig-d";
  rig_sim::Msp25Rig rig(rig_config);
  dds::Participant node_participant(Loopback(61));
  RigSimNode node(node_participant, rig, "msp25-sim", Logger("test-rig"));
  std::string yielded;
  std::thread serving([&] {
    try {
      node.Run();
    } catch (const std::exception& e) {
      yielded = e.what();
    }
  });
  dds::Participant participant(Loopback(61));
  DdsRigPortOptions options = PortOptions("rig-d");
  options.campaign_id = "port-test";
  options.reconnect_timeout = milliseconds(5000);
  DdsRigPort port(participant, options, Logger("test-port"));
  EXPECT_EQ(port.info().node_id, node.info().node_id);

  // A rival that does not keep the one-node rule (an old bridge): it answers every drive of the
  // rig id with the drive itself, at another rate.
  auto rival = std::make_unique<ChildProcess>(
      std::vector<std::string>{rigloop::testing::RigloopExecutable(), "dds", "echo",
                               "--dds-profile", Profile(), "--dds-domain", "61", "--rig-id",
                               "rig-d", "--rate", "512", "--count", "0", "--timeout", "120"},
      "rig_port_rival");
  dds::Reader<msg::RigInfo, msg::RigInfoPubSub> infos(participant, dds::kRigInfoTopic.topic,
                                                      dds::kRigInfoTopic.reader_profile);
  bool announced = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!announced && std::chrono::steady_clock::now() < deadline) {
    auto info = infos.Take(milliseconds(200));
    announced = info && info->rig_id() == "rig-d" && info->sample_rate_hz() == 512.0;
  }
  ASSERT_TRUE(announced) << rival->Stderr();

  DriveRecord drive = MakeDrive("rig-d", 1);
  drive.drive_m *= 0.1;  // 1 mm ramp: within the rig's limits
  try {
    const ResponseRecord response = port.Play(drive);
    // Played before the port saw the rival: then only by the bound node.
    EXPECT_EQ(response.node_id, node.info().node_id);
    EXPECT_FALSE(rigloop::testing::AllNearAbs(response.displacement_m, drive.drive_m, 0.0))
        << "the echo's answer was taken";
  } catch (const std::runtime_error& e) {
    // Refused: the rival would replace the bound node but is another rig (rate 512 Hz).
    EXPECT_NE(std::string(e.what()).find("another rig under the same id"), std::string::npos)
        << e.what();
  }
  node.Stop();
  serving.join();
  // The rule-keeping node (it announced a time, the rival none) kept the rig.
  EXPECT_EQ(yielded, "");
}

}  // namespace
}  // namespace rigloop::services
