// The rig-sim node over DDS on the loopback profile: a drive for its rig id is answered with
// the plant's response (bit-identical to an in-process replay with the same noise stream), a
// drive beyond the limits is rejected without being played, another rig's drive is ignored; and
// `rigloop node rig-sim` as a process answers under the --rig-id it was given and stops on
// SIGTERM. Domain ids 70-71 belong to this file.
#include <signal.h>

#include <cmath>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/config/rig_config.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/nodes/rig_sim_node.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using std::chrono::milliseconds;

dds::ParticipantOptions Loopback(int domain, const std::string& name) {
  dds::ParticipantOptions options;
  options.profile_file = rigloop::testing::SourcePath("config/dds/loopback.xml");
  options.domain_id = domain;
  options.name = name;
  return options;
}

DriveRecord SineDrive(const std::string& rig_id, std::uint32_t iteration, double amplitude_m) {
  DriveRecord drive;
  drive.rig_id = rig_id;
  drive.campaign_id = "rig-sim-node-test";
  drive.iteration = iteration;
  drive.kind = DriveKind::kVerification;
  drive.noise_stream = 11;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m.resize(512);
  for (int k = 0; k < 512; ++k) {
    drive.drive_m[k] =
        amplitude_m * std::min(1.0, k / 100.0) * std::sin(2.0 * std::numbers::pi * 5.0 * k / 1024.0);
  }
  return drive;
}

// The client side: a drive writer and a response reader matched with the node.
struct Client {
  explicit Client(int domain)
      : participant(Loopback(domain, "rig-sim-node-test client")),
        drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile),
        responses(participant, dds::kResponseTopic.topic, dds::kResponseTopic.reader_profile) {}

  // Sends `drive` and returns the verified response for it, or nullopt after `timeout`.
  std::optional<ResponseRecord> Play(const DriveRecord& drive, milliseconds timeout) {
    drives.Write(ToMessage(drive));
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto message = responses.Take(milliseconds(200));
      if (!message) continue;
      ResponseRecord r = FromMessage(*message);
      if (r.rig_id == drive.rig_id && r.iteration == drive.iteration) return r;
    }
    return std::nullopt;
  }

  dds::Participant participant;
  dds::Writer<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Reader<msg::Response, msg::ResponsePubSub> responses;
};

TEST(RigSimNode, AnswersItsDrivesRejectsBeyondLimitsIgnoresOtherRigs) {
  const auto config =
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  rig_sim::Msp25Rig rig(config);
  dds::Participant node_participant(Loopback(70, "rig-sim-node-test node"));
  RigSimNode node(node_participant, rig, "msp25-sim", Logger("rig-sim-test"));
  std::thread serving([&node] { node.Run(); });

  Client client(70);
  ASSERT_TRUE(client.drives.WaitForMatch(milliseconds(20000)));
  ASSERT_TRUE(client.responses.WaitForMatch(milliseconds(20000)));

  const DriveRecord drive = SineDrive(config.rig_id, 1, 0.005);
  const auto response = client.Play(drive, milliseconds(30000));
  ASSERT_TRUE(response.has_value());
  EXPECT_FALSE(response->rejected) << response->error;
  EXPECT_EQ(response->campaign_id, drive.campaign_id);
  EXPECT_EQ(response->drive_checksum, DriveChecksum(drive.drive_m));
  ASSERT_EQ(response->displacement_m.size(), drive.drive_m.size());
  ASSERT_EQ(response->force_n.size(), drive.drive_m.size());
  // Same plant, same noise stream: the response that crossed DDS is the in-process replay.
  rig_sim::Msp25Rig local(config);
  const rig_sim::PlantResponse expected =
      local.Play(drive.drive_m, drive.sample_rate_hz, {drive.noise_stream});
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response->displacement_m, expected.displacement_m, 0.0));
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response->force_n, expected.force_n, 0.0));

  const DriveRecord far = SineDrive(config.rig_id, 2, 0.2);  // beyond the ±125 mm stroke
  const auto refused = client.Play(far, milliseconds(30000));
  ASSERT_TRUE(refused.has_value());
  EXPECT_TRUE(refused->rejected);
  EXPECT_NE(refused->error.find("stroke"), std::string::npos) << refused->error;
  EXPECT_EQ(refused->displacement_m.size(), 0);

  const DriveRecord other = SineDrive("another-rig", 3, 0.005);
  EXPECT_FALSE(client.Play(other, milliseconds(1500)).has_value());
  const int answered = node.answered();
  node.Stop();
  serving.join();
  EXPECT_EQ(answered, 2);
}

TEST(RigSimNode, NodeProcessAnswersUnderItsRigIdAndStopsOnSigterm) {
  rigloop::testing::ChildProcess node(
      {rigloop::testing::RigloopExecutable(), "node", "rig-sim", "--rig",
       rigloop::testing::SourcePath("config/rigs/msp25_no_specimen.yaml"), "--rig-id",
       "bench-7", "--dds-profile", rigloop::testing::SourcePath("config/dds/loopback.xml"),
       "--dds-domain", "71"},
      "rig_sim_node");
  Client client(71);
  ASSERT_TRUE(client.drives.WaitForMatch(milliseconds(20000))) << node.Stderr();
  ASSERT_TRUE(client.responses.WaitForMatch(milliseconds(20000))) << node.Stderr();
  const auto response = client.Play(SineDrive("bench-7", 1, 0.005), milliseconds(30000));
  ASSERT_TRUE(response.has_value()) << node.Stderr();
  EXPECT_FALSE(response->rejected) << response->error;
  EXPECT_EQ(response->displacement_m.size(), 512);
  // Tracks the 5 Hz ±5 mm sine within 2 mm (the loop bandwidth is about 23 Hz).
  const DriveRecord sent = SineDrive("bench-7", 1, 0.005);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response->displacement_m, sent.drive_m, 2e-3));
  node.Signal(SIGTERM);
  EXPECT_EQ(node.Wait(milliseconds(10000)), 0) << node.Stderr();
}

}  // namespace
}  // namespace rigloop::services
