// DdsRigPort against a real rig node process (`rigloop dds echo`, a perfect stand-in rig) on
// the loopback profile: the normal play, stale and tampered responses ignored, and a rig node
// killed with SIGKILL mid-play and restarted, after which the port re-sends the same drive.
// Domain ids 44-46 belong to this file.
#include <signal.h>

#include <future>

#include <gtest/gtest.h>

#include "services/campaign/dds_rig_port.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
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

}  // namespace
}  // namespace rigloop::services
