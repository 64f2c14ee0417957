// The rig-sim node over DDS on the loopback profile: a drive for its rig id is answered with
// the plant's response (bit-identical to an in-process replay with the same noise stream), a
// drive beyond the limits is rejected without being played, another rig's drive is ignored; and
// `rigloop node rig-sim` as a process answers under the --rig-id it was given and stops on
// SIGTERM; one campaign per rig: a second campaign's drives are refused while the first holds
// the rig, and a second node for a rig id that is already served refuses to start. Domain ids
// 70, 71, 77 and 78 belong to this file.
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/config/rig_config.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/logging.hpp"
#include "services/messages/campaign_codec.hpp"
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
      auto taken = responses.TakeWithWriter(milliseconds(200));
      if (!taken) continue;
      ResponseRecord r = FromMessage(taken->first);
      r.node_id = dds::NodeId(taken->second.guidPrefix);
      if (r.rig_id == drive.rig_id && r.iteration == drive.iteration) return r;
    }
    return std::nullopt;
  }

  // Sends `drive` and returns the response to exactly it (campaign and iteration), or nullopt.
  std::optional<ResponseRecord> PlayFor(const DriveRecord& drive, milliseconds timeout) {
    drives.Write(ToMessage(drive));
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto taken = responses.TakeWithWriter(milliseconds(200));
      if (!taken || taken->first.campaign_id() != drive.campaign_id ||
          taken->first.iteration() != drive.iteration) {
        continue;
      }
      ResponseRecord r = FromMessage(taken->first);
      r.node_id = dds::NodeId(taken->second.guidPrefix);
      return r;
    }
    return std::nullopt;
  }

  dds::Participant participant;
  dds::Writer<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Reader<msg::Response, msg::ResponsePubSub> responses;
};

DriveRecord CampaignDrive(const std::string& rig_id, const std::string& campaign,
                          std::uint32_t iteration) {
  DriveRecord drive = SineDrive(rig_id, iteration, 0.002);
  drive.campaign_id = campaign;
  return drive;
}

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

TEST(RigSimNode, ServesOneCampaignUntilItEndsAndRefusesAnotherMeanwhile) {
  const auto config =
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  rig_sim::Msp25Rig rig(config);
  dds::Participant node_participant(Loopback(77, "rig-sim-node-test node"));
  RigSimNode node(node_participant, rig, "msp25-sim", Logger("rig-sim-test"));
  std::thread serving([&node] { node.Run(); });

  // Two correctors: each its own participant, so its own drive writer.
  Client first(77), second(77);
  for (Client* client : {&first, &second}) {
    ASSERT_TRUE(client->drives.WaitForMatch(milliseconds(20000)));
    ASSERT_TRUE(client->responses.WaitForMatch(milliseconds(20000)));
  }
  const auto played = first.PlayFor(CampaignDrive(config.rig_id, "campaign-one", 0), milliseconds(30000));
  ASSERT_TRUE(played.has_value());
  EXPECT_FALSE(played->rejected) << played->error;
  EXPECT_EQ(played->node_id, node.info().node_id);
  EXPECT_EQ(node.info().serving_campaign_id, "campaign-one");

  // Another campaign while the first holds the rig: refused at once, naming the first.
  const auto refused =
      second.PlayFor(CampaignDrive(config.rig_id, "campaign-two", 0), milliseconds(30000));
  ASSERT_TRUE(refused.has_value());
  EXPECT_TRUE(refused->rejected);
  EXPECT_EQ(refused->node_id, node.info().node_id);
  EXPECT_NE(refused->error.find("campaign-one"), std::string::npos) << refused->error;
  EXPECT_EQ(refused->displacement_m.size(), 0);
  // The first campaign goes on.
  const auto next = first.PlayFor(CampaignDrive(config.rig_id, "campaign-one", 1), milliseconds(30000));
  ASSERT_TRUE(next.has_value());
  EXPECT_FALSE(next->rejected) << next->error;

  // The first campaign ends (its corrector's final status): the rig takes the second one.
  dds::Writer<msg::CampaignStatus, msg::CampaignStatusPubSub> status(
      first.participant, dds::kCampaignStatusTopic.topic, dds::kCampaignStatusTopic.writer_profile);
  CampaignStatusRecord ended;
  ended.rig_id = config.rig_id;
  ended.campaign_id = "campaign-one";
  ended.finished = true;
  ended.outcome = CampaignOutcome::kConverged;
  status.Write(ToMessage(ended));
  std::optional<ResponseRecord> taken;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  for (std::uint32_t attempt = 1; std::chrono::steady_clock::now() < deadline; ++attempt) {
    taken = second.PlayFor(CampaignDrive(config.rig_id, "campaign-two", attempt), milliseconds(30000));
    if (taken && !taken->rejected) break;
  }
  ASSERT_TRUE(taken.has_value());
  EXPECT_FALSE(taken->rejected) << taken->error;
  EXPECT_EQ(node.info().serving_campaign_id, "campaign-two");
  node.Stop();
  serving.join();
}

TEST(RigSimNode, ASecondNodeForARigIdThatIsServedRefusesToStart) {
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback.xml");
  auto start = [&](const std::string& rig, const std::string& log) {
    return std::make_unique<rigloop::testing::ChildProcess>(
        std::vector<std::string>{rigloop::testing::RigloopExecutable(), "node", "rig-sim", "--rig",
                                 rigloop::testing::SourcePath("config/rigs/" + rig + ".yaml"),
                                 "--rig-id", "twin-7", "--dds-profile", profile, "--dds-domain",
                                 "78"},
        log);
  };
  auto first = start("msp25_no_specimen", "rig_sim_twin_first");
  const auto ready_by = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (first->Stderr().find("ready") == std::string::npos &&
         std::chrono::steady_clock::now() < ready_by) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  const std::string log = first->Stderr();
  const auto at = log.find("ready as node ");
  ASSERT_NE(at, std::string::npos) << log;
  const std::string first_id = log.substr(at + 14, 24);

  // Another rig config under the same id: it must not start (and so never answer a drive).
  const auto started = std::chrono::steady_clock::now();
  auto second = start("msp25_bypass_open", "rig_sim_twin_second");
  const int code = second->Wait(milliseconds(60000));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_EQ(code, 2) << second->Stderr();
  EXPECT_NE(second->Stderr().find("rig 'twin-7' is already served"), std::string::npos)
      << second->Stderr();
  EXPECT_NE(second->Stderr().find(first_id), std::string::npos) << second->Stderr();
  std::printf("second node refused after %.1f s\n", seconds);

  // The first node still answers, as itself.
  Client client(78);
  ASSERT_TRUE(client.drives.WaitForMatch(milliseconds(20000)));
  ASSERT_TRUE(client.responses.WaitForMatch(milliseconds(20000)));
  const auto response = client.Play(SineDrive("twin-7", 1, 0.002), milliseconds(30000));
  ASSERT_TRUE(response.has_value());
  EXPECT_FALSE(response->rejected) << response->error;
  EXPECT_EQ(response->node_id, first_id);
  first->Signal(SIGTERM);
  EXPECT_EQ(first->Wait(milliseconds(10000)), 0) << first->Stderr();
}

}  // namespace
}  // namespace rigloop::services
