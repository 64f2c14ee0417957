// The multi-channel campaign over DDS (issue 16, step 1): `rigloop campaign --rig
// two_post_halfcar.yaml --mode processes` starts the road simulator's rig node as a child
// process and plays every drive through it on the loopback profile. Its summary.json must equal
// the in-process campaign's for the same settings in every field but wall_time_s (the only one
// that depends on wall time; tests/support/summary_compare.hpp), and so must history.csv, the
// identification run and the final drive, byte for byte; a rig node killed
// mid-campaign ends it failed with the reason, within a generous deadline, and leaves no process
// behind. The rig node's own check refuses a drive beyond one channel's limits, which the
// campaign side never publishes. correction.model nonlinear (the vehicle model M in the
// campaign's process, refitted on every replay's channels as the rig node sent them) gives the
// in-process campaign's files in processes mode too. DDS domains 185-189 and 222 belong to this
// file.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/dds_multi_channel_plant.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/io/json_reader.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::SourcePath;
using rigloop::testing::WriteText;
using std::chrono::milliseconds;

const std::string kRig = "config/rigs/two_post_halfcar.yaml";
std::string Profile() { return SourcePath("config/dds/loopback.xml"); }

std::vector<std::string> Campaign(const std::string& reference, const std::string& settings,
                                  const std::string& dir) {
  return {RigloopExecutable(), "campaign", "--rig",    SourcePath(kRig), "--reference",
          reference,           "--config", settings,   "--out",          dir};
}

std::vector<std::string> Processes(std::vector<std::string> argv, int domain) {
  argv.insert(argv.end(), {"--mode", "processes", "--dds-profile", Profile(), "--dds-domain",
                           std::to_string(domain)});
  return argv;
}

// The rig node a campaign in `dir` started, while it runs (-1 once it is gone).
pid_t RigNodeOf(const std::string& dir) {
  return rigloop::testing::FindProcess({"node", "rig-sim", dir + "/rig.yaml"});
}

TEST(MultiChannelGraph, ProcessesModeEqualsInProcessBitForBit) {
  const std::string tmp = rigloop::testing::TempDir("mc_graph_equal");
  const std::string reference = rigloop::testing::WriteTwoPostReference(tmp + "/reference.csv");
  const std::string settings = WriteText(
      tmp + "/settings.yaml",
      "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 2\n"
      "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const auto local = RunProcess(Campaign(reference, settings, tmp + "/local"),
                                std::chrono::seconds(600));
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const auto graph = RunProcess(Processes(Campaign(reference, settings, tmp + "/graph"), 185),
                                std::chrono::seconds(900));
  ASSERT_EQ(graph.exit_code, 0) << graph.err;
  EXPECT_NE(graph.err.find("rig node over DDS"), std::string::npos) << graph.err;

  const std::string a = ReadText(tmp + "/local/summary.json");
  const std::string b = ReadText(tmp + "/graph/summary.json");
  ASSERT_NE(a.find("\"wall_time_s\""), std::string::npos);
  // Every member bit for bit (numbers by their bits, texts and flags equal, the same members in
  // the same order) but wall_time_s.
  EXPECT_EQ(rigloop::testing::SummaryDifference(a, b), "");
  for (const char* file : {"history.csv", "drive_final.csv", "identification.csv",
                           "iterations/002_drive.csv", "iterations/002_response.csv"}) {
    EXPECT_EQ(ReadText(tmp + "/local/" + file), ReadText(tmp + "/graph/" + file)) << file;
  }
  // The rig node played every replay (the identification run and iterations 0-2) and was
  // stopped when the campaign ended.
  const std::string node_log = ReadText(tmp + "/graph/logs/rig-sim.log");
  EXPECT_NE(node_log.find("4 drive(s)"), std::string::npos) << node_log;
  EXPECT_EQ(RigNodeOf(tmp + "/graph"), -1);
}

// correction.model nonlinear with the rig node as a process: the identification run and every
// replay come over DDS with every response channel, M is fitted, refitted on them and solved on
// in the campaign's process; summary.json bit for bit (but wall_time_s), the vehicle model's fit,
// refit and records and the drives byte for byte as in process.
TEST(MultiChannelGraph, TheVehicleModelRouteInProcessesModeEqualsInProcess) {
  const std::string tmp = rigloop::testing::TempDir("mc_graph_vehicle_model");
  rig_sim::RoadSimulatorRig rig(services::LoadRoadRigConfig(SourcePath(kRig)));
  const std::string reference = rigloop::testing::WriteRecordedReference(
      rigloop::testing::RecordRoads(rig), tmp + "/reference.csv",
      {"body.front.acceleration", "body.rear.acceleration"});
  const std::string settings =
      WriteText(tmp + "/settings.yaml",
                "controlled: [body.front.acceleration, body.rear.acceleration]\n"
                "identification:\n  duration_s: 10\norders: [12]\n"
                "correction:\n  max_iterations: 1\n  tolerance_percent: 0\n  stall_threshold: 0\n"
                "  model: nonlinear\n  vehicle_model:\n    file: " +
                    SourcePath(kRig) +
                    "\n    fit_duration_s: 4\n    fit_linearisations: 1\n    inner_iterations: 2\n"
                    "    refit: replays\n    refit_linearisations: 1\n");
  const auto local =
      RunProcess(Campaign(reference, settings, tmp + "/local"), std::chrono::seconds(600));
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const auto graph = RunProcess(Processes(Campaign(reference, settings, tmp + "/graph"), 222),
                                std::chrono::seconds(900));
  ASSERT_EQ(graph.exit_code, 0) << graph.err;
  EXPECT_NE(graph.err.find("rig node over DDS"), std::string::npos) << graph.err;
  const std::string a = ReadText(tmp + "/local/summary.json");
  ASSERT_NE(a.find("\"refit\""), std::string::npos) << a;
  EXPECT_EQ(rigloop::testing::SummaryDifference(a, ReadText(tmp + "/graph/summary.json")), "");
  for (const char* file :
       {"history.csv", "drive_final.csv", "model_corrections.csv", "vehicle_model_fit.txt",
        "iterations/001_vehicle_model_fit.txt", "vehicle_model_records/identification.csv",
        "vehicle_model_records/000.csv"}) {
    EXPECT_EQ(ReadText(tmp + "/local/" + file), ReadText(tmp + "/graph/" + file)) << file;
  }
  // The identification run and iterations 0 and 1, each played by the node once.
  const std::string node_log = ReadText(tmp + "/graph/logs/rig-sim.log");
  EXPECT_NE(node_log.find("3 drive(s)"), std::string::npos) << node_log;
  EXPECT_EQ(RigNodeOf(tmp + "/graph"), -1);
}

TEST(MultiChannelGraph, ARigNodeKilledMidCampaignFailsItWithTheReason) {
  const std::string tmp = rigloop::testing::TempDir("mc_graph_kill");
  const std::string reference = rigloop::testing::WriteTwoPostReference(tmp + "/reference.csv");
  const std::string settings = WriteText(
      tmp + "/settings.yaml",
      "identification:\n  duration_s: 10\norders: [8]\ncorrection:\n  max_iterations: 20\n"
      "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const std::string dir = tmp + "/campaign";
  rigloop::testing::ChildProcess campaign(Processes(Campaign(reference, settings, dir), 186),
                                          "mc_graph_kill");
  // Killed once iteration 0 is on disk (polled, generous deadline): 20 corrections remain.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(400);
  while (!fs::exists(dir + "/iterations/000_response.csv") &&
         std::chrono::steady_clock::now() < deadline && campaign.Running()) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  ASSERT_TRUE(fs::exists(dir + "/iterations/000_response.csv")) << campaign.Stderr();
  const pid_t node = RigNodeOf(dir);
  ASSERT_GT(node, 0);
  ASSERT_EQ(::kill(node, SIGKILL), 0);
  // The loss is seen by liveliness (10 s lease) or the participant's unmatch; the response
  // timeout (30 s + 3 x 8 s) bounds it otherwise.
  ASSERT_EQ(campaign.Wait(std::chrono::seconds(300)), 1) << campaign.Stderr();
  EXPECT_NE(campaign.Stderr().find("campaign failed: rig 'two-post-sim'"), std::string::npos)
      << campaign.Stderr();
  EXPECT_NE(campaign.Stderr().find("rig node down: rig-sim"), std::string::npos)
      << campaign.Stderr();
  const services::io::JsonValue summary = services::io::ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(summary.TextAt("status"), "failed");
  EXPECT_NE(summary.TextAt("message").find("rig node down"), std::string::npos);
  EXPECT_GE(summary.Find("iterations")->items().size(), 1u);
  EXPECT_EQ(RigNodeOf(dir), -1);
}

// The rig node's own check: a drive beyond one channel's velocity limit, published directly
// (not through DdsMultiChannelPlant, which refuses it before publishing), is answered rejected
// with that channel named and never played; the plant refuses the same drive itself.
TEST(MultiChannelGraph, TheRigNodeChecksEveryChannelBeforeItPlays) {
  rigloop::testing::ChildProcess node(
      {RigloopExecutable(), "node", "rig-sim", "--rig", SourcePath(kRig), "--rig-id",
       "mc-check", "--dds-profile", Profile(), "--dds-domain", "187"},
      "mc_graph_check");
  services::dds::ParticipantOptions participant_options;
  participant_options.profile_file = Profile();
  participant_options.domain_id = 187;
  services::dds::Participant participant(participant_options);
  services::DdsRigPortOptions options;
  options.rig_id = "mc-check";
  options.campaign_id = "check";
  options.discovery_timeout = milliseconds(60000);
  options.max_sends = 1;
  services::DdsMultiChannelPlant plant(participant, options, services::Logger("test-port"));
  ASSERT_EQ(plant.drive_channels().size(), 2u);
  EXPECT_EQ(plant.drive_channels()[0].name, "front.drive");
  EXPECT_EQ(plant.response_channels().size(),
            rig_sim::RoadSimulatorRig(services::LoadRoadRigConfig(SourcePath(kRig)))
                .response_channels()
                .size());
  const double fs = plant.sample_rate_hz();
  const Eigen::Index n = static_cast<Eigen::Index>(4.0 * fs);
  // A 2 Hz sine on the rear drive at 5 mm: 0.063 m/s, within every limit.
  Eigen::MatrixXd safe = Eigen::MatrixXd::Zero(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    const double ramp = std::min({1.0, t, 4.0 - t});
    safe(i, 1) = 0.005 * ramp * std::sin(2 * std::numbers::pi * 2.0 * t);
  }
  const rig_sim::MultiChannelResponse played = plant.Play(safe, fs, {7});
  EXPECT_EQ(played.samples.rows(), n);
  // The same on the front drive at 10 Hz and 50 mm: 3.1 m/s, beyond the 2 m/s limit.
  Eigen::MatrixXd fast = safe;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    fast(i, 0) = 0.05 * std::min({1.0, t, 4.0 - t}) * std::sin(2 * std::numbers::pi * 10.0 * t);
  }
  EXPECT_THROW(
      {
        try {
          plant.Play(fast, fs, {8});
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("drive refused: front.drive"), std::string::npos)
              << e.what();
          throw;
        }
      },
      std::invalid_argument);
  EXPECT_EQ(plant.plays(), 1);  // refused before it was published

  // Published as it is, the node refuses it by the same check.
  services::dds::Writer<msg::DriveFile, msg::DriveFilePubSub> drives(
      participant, services::dds::kDriveTopic.topic, services::dds::kDriveTopic.writer_profile);
  services::dds::Reader<msg::Response, msg::ResponsePubSub> responses(
      participant, services::dds::kResponseTopic.topic,
      services::dds::kResponseTopic.reader_profile);
  ASSERT_TRUE(services::dds::detail::PollUntil(
      [&] { return drives.matched() > 0 && responses.matched() > 0; }, milliseconds(60000)));
  services::DriveRecord record;
  record.rig_id = "mc-check";
  record.campaign_id = "check";
  record.sample_rate_hz = fs;
  record.channel_names = {"front.drive", "rear.drive"};
  record.channels_m = fast;
  record.node_id = plant.info().node_id;
  // Our reader has matched the node's response writer, but the writer may not have matched our
  // reader yet (discovery is per side); a VOLATILE answer written before then never reaches
  // us. So the drive goes out again, as a new iteration, every 10 s until one is answered.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  std::optional<services::ResponseRecord> answer;
  for (record.iteration = 9; !answer && std::chrono::steady_clock::now() < deadline;
       ++record.iteration) {
    drives.Write(services::ToMessage(record));
    const auto resend = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!answer && std::chrono::steady_clock::now() < std::min(resend, deadline)) {
      auto message = responses.Take(milliseconds(200));
      if (message && message->iteration() >= 9) answer = services::FromMessage(*message);
    }
  }
  ASSERT_TRUE(answer.has_value());
  EXPECT_TRUE(answer->rejected);
  EXPECT_NE(answer->error.find("drive refused: front.drive"), std::string::npos) << answer->error;
  EXPECT_EQ(answer->channels.size(), 0);
  node.Signal(SIGTERM);
  EXPECT_EQ(node.Wait(std::chrono::seconds(60)), 0);
}

}  // namespace
}  // namespace rigloop
