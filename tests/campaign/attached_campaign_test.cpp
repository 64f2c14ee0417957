// `rigloop campaign --mode processes --attach` against running nodes (docs/process_graph.md): a
// single-channel corrector stopped by SIGTERM lets its attached front end end at once (it now
// waits for the final status to be acknowledged, as the multi-channel one; the 900 s wait said
// to follow without it was not reproduced: 1.0-1.3 s in 5 runs); bad input that only the corrector can check (the reference against the rig
// it reaches) is refused by it and the front end exits 2 with its one line, leaving no
// directory (it exited 1); a road simulator's attached campaign stopped in its corrector is
// continued by `--attach --resume DIR` and ends as the uninterrupted attached campaign, bit for
// bit; a request sent straight to the corrector (its directory on its host, no front end
// there) gets the in-process campaign's rig.yaml and report.html too. Real Fast DDS (loopback)
// and the real simulators. DDS domain 217 belongs to this file.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/json_reader.hpp"
#include "services/messages/campaign_codec.hpp"
#include "tests/support/corrector_requests.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/summary_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ChildProcess;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::SourcePath;
using rigloop::testing::WriteText;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr int kDomain = 217;

std::vector<std::string> Dds() {
  return {"--dds-profile", SourcePath("config/dds/loopback.xml"), "--dds-domain",
          std::to_string(kDomain)};
}

std::vector<std::string> Node(std::vector<std::string> args) {
  std::vector<std::string> argv = {RigloopExecutable(), "node"};
  argv.insert(argv.end(), args.begin(), args.end());
  for (const std::string& a : Dds()) argv.push_back(a);
  return argv;
}

std::vector<std::string> Attached(std::vector<std::string> args) {
  std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--mode", "processes",
                                   "--attach"};
  argv.insert(argv.end(), args.begin(), args.end());
  for (const std::string& a : Dds()) argv.push_back(a);
  return argv;
}

// Polls until `file` exists or `child` has ended (generous: a loaded machine).
bool WaitForFile(const std::string& file, ChildProcess& child, seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (!fs::exists(file) && Clock::now() < deadline && child.Running()) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  return fs::exists(file);
}

// The last line of `text` (without its newline).
std::string LastLine(const std::string& text) {
  const std::string trimmed = text.substr(0, text.find_last_not_of('\n') + 1);
  return trimmed.substr(trimmed.find_last_of('\n') + 1);
}

class AttachedCampaign : public ::testing::Test {
 protected:
  void SetUp() override { root_ = rigloop::testing::TempDir("attached_campaign"); }
  void TearDown() override { fs::remove_all(root_); }

  // The single-channel graph: a rig node of the MSP25, the identifier and a corrector.
  void StartSingleChannelGraph(const std::string& rig_id) {
    rig_ = std::make_unique<ChildProcess>(
        Node({"rig-sim", "--rig", SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--rig-id",
              rig_id}),
        "attached_rig");
    identifier_ = std::make_unique<ChildProcess>(Node({"identifier"}), "attached_identifier");
    corrector_ =
        std::make_unique<ChildProcess>(Node({"corrector", "--rig-id", rig_id}), "attached_corrector");
  }

  std::string root_;
  std::unique_ptr<ChildProcess> rig_, identifier_, corrector_;
};

// SIGTERM to the single-channel corrector after iteration 1 of 30: the campaign ends stopped,
// the corrector exits 0 and the attached front end hears the final status and exits 130 within
// seconds (the deadline of 120 s is generous for a loaded machine; a front end that missed the
// final status would wait out its 900 s status timeout).
TEST_F(AttachedCampaign, AStoppedSingleChannelCorrectorEndsItsFrontEndPromptly) {
  StartSingleChannelGraph("rig-attached-stop");
  const std::string dir = root_ + "/stopped";
  ChildProcess campaign(Attached({"--rig", SourcePath("config/rigs/msp25_bypass_closed.yaml"),
                                  "--rig-id", "rig-attached-stop", "--tolerance", "0",
                                  "--max-iterations", "30", "--out", dir}),
                        "attached_stop_campaign");
  ASSERT_TRUE(WaitForFile(dir + "/iterations/001_response.csv", campaign, seconds(600)))
      << campaign.Stderr() << corrector_->Stderr();
  corrector_->Signal(SIGTERM);
  const auto signalled = Clock::now();
  EXPECT_EQ(corrector_->Wait(milliseconds(120000)), 0) << corrector_->Stderr();
  EXPECT_EQ(campaign.Wait(milliseconds(120000)), 130) << campaign.Stderr();
  const double took = std::chrono::duration<double>(Clock::now() - signalled).count();
  std::printf("front end ended %.2f s after the corrector's SIGTERM\n", took);
  EXPECT_NE(ReadText(dir + "/summary.json").find("\"status\": \"stopped\""), std::string::npos)
      << ReadText(dir + "/summary.json");
  EXPECT_TRUE(fs::exists(dir + "/session_state.txt"));
}

// A reference beyond the rig's stroke, sent with --attach (the front end does not know the rig:
// the corrector checks the reference against the rig it reaches): the corrector refuses it
// before anything is played, the front end exits 2 with the corrector's line as its last line,
// and the directory it made is gone again. The rig node plays nothing.
TEST_F(AttachedCampaign, InputTheCorrectorRefusesIsBadInputWithExitCode2) {
  StartSingleChannelGraph("rig-attached-bad");
  std::ostringstream csv;
  csv.precision(12);
  csv << "t,reference\n";
  for (int k = 0; k <= 4096; ++k) {
    csv << k / 1024.0 << "," << 0.5 * std::sin(M_PI * k / 4096.0) << "\n";  // 0.5 m: beyond
  }
  const std::string reference = WriteText(root_ + "/too_far.csv", csv.str());
  const std::string dir = root_ + "/refused";
  const auto r = RunProcess(Attached({"--rig", SourcePath("config/rigs/msp25_bypass_closed.yaml"),
                                      "--rig-id", "rig-attached-bad", "--reference", reference,
                                      "--out", dir}),
                            seconds(300));
  EXPECT_EQ(r.exit_code, 2) << r.err << corrector_->Stderr();
  EXPECT_EQ(LastLine(r.err).rfind("rigloop: error: ", 0), 0u) << r.err;
  EXPECT_NE(corrector_->Stderr().find("refused: "), std::string::npos) << corrector_->Stderr();
  // The front end's last line is the corrector's reason, as the corrector logged it.
  const std::string reason = LastLine(r.err).substr(std::string("rigloop: error: ").size());
  EXPECT_FALSE(reason.empty());
  EXPECT_NE(corrector_->Stderr().find(reason), std::string::npos)
      << reason << "\n" << corrector_->Stderr();
  EXPECT_FALSE(fs::exists(dir)) << dir;
  rig_->Signal(SIGTERM);
  EXPECT_EQ(rig_->Wait(milliseconds(60000)), 0);
  EXPECT_NE(rig_->Stderr().find("stopped after 0 drive(s)"), std::string::npos) << rig_->Stderr();
}

// A road simulator's attached campaign stopped in its corrector (SIGTERM once iteration 0 is on
// disk, two corrections ahead): the front end exits 130 naming what continues it (`--mode
// processes --attach --resume DIR`; it named `--resume DIR`, which resumes in process), and that
// command, with a corrector running again, ends with the uninterrupted attached campaign's
// summary.json (every member but wall_time_s, numbers by their bits), history, session state
// and drives byte for byte. The directory is shared with the corrector (one host).
TEST_F(AttachedCampaign, AStoppedMultiChannelCampaignContinuesWithAttachResumeBitForBit) {
  const std::string rig_file = SourcePath("config/rigs/two_post_halfcar.yaml");
  testing::WriteTwoPostReference(root_ + "/reference.csv");
  // Short: a 10 s identification run, two orders, two corrections of an 8 s reference.
  WriteText(root_ + "/settings.yaml",
            "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: "
            "2\n  tolerance_percent: 0\n  stall_threshold: 0\n");
  const std::vector<std::string> inputs = {"--rig", rig_file, "--rig-id", "mc-attached",
                                           "--reference", root_ + "/reference.csv", "--config",
                                           root_ + "/settings.yaml"};
  ChildProcess rig(Node({"rig-sim", "--rig", rig_file, "--rig-id", "mc-attached"}),
                   "attached_road_rig");
  auto corrector = std::make_unique<ChildProcess>(Node({"corrector", "--rig-id", "mc-attached"}),
                                                  "attached_road_corrector");

  const std::string whole = root_ + "/uninterrupted";
  std::vector<std::string> args = inputs;
  args.insert(args.end(), {"--out", whole});
  const auto uninterrupted = RunProcess(Attached(args), seconds(900));
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.err << corrector->Stderr();

  const std::string dir = root_ + "/stopped";
  args = inputs;
  args.insert(args.end(), {"--out", dir});
  ChildProcess stopped(Attached(args), "attached_road_stopped");
  ASSERT_TRUE(WaitForFile(dir + "/iterations/000_response.csv", stopped, seconds(600)))
      << stopped.Stderr() << corrector->Stderr();
  corrector->Signal(SIGTERM);
  EXPECT_EQ(corrector->Wait(milliseconds(120000)), 0) << corrector->Stderr();
  ASSERT_EQ(stopped.Wait(milliseconds(120000)), 130) << stopped.Stderr();
  EXPECT_NE(stopped.Stderr().find("rigloop campaign --mode processes --attach --resume " + dir),
            std::string::npos)
      << stopped.Stderr();
  const services::io::JsonValue summary = services::io::ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(summary.TextAt("status"), "stopped");
  EXPECT_NE(summary.TextAt("message").find("--attach --resume " + dir), std::string::npos)
      << summary.TextAt("message");

  corrector = std::make_unique<ChildProcess>(Node({"corrector", "--rig-id", "mc-attached"}),
                                             "attached_road_corrector2");
  const auto resumed = RunProcess(Attached({"--resume", dir}), seconds(900));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << corrector->Stderr();
  EXPECT_NE(corrector->Stderr().find("resuming " + dir + " after"), std::string::npos)
      << corrector->Stderr();
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(whole + "/summary.json"),
                                                ReadText(dir + "/summary.json")),
            "");
  for (const char* file : {"history.csv", "drive_final.csv", "session_state.txt",
                           "identification.csv", "model.json", "iterations/002_drive.csv",
                           "iterations/002_response.csv"}) {
    EXPECT_EQ(ReadText(whole + "/" + file), ReadText(dir + "/" + file)) << file;
  }
}

// The corrector's directory, written with no front end in it (a request sent straight to the
// corrector, as a front end on another host sends it): rig.yaml is the request's rig file and
// report.html is written, with the drive limits from it (the corrector wrote neither).
TEST_F(AttachedCampaign, TheCorrectorsDirectoryHasTheRigFileAndTheReport) {
  const std::string rig_file = SourcePath("config/rigs/two_post_halfcar.yaml");
  rig_sim::RoadSimulatorRig road(services::LoadRoadRigConfig(rig_file));
  const testing::RoadRecording recording = testing::RecordRoads(road);
  ChildProcess rig(Node({"rig-sim", "--rig", rig_file, "--rig-id", "mc-direct"}),
                   "attached_direct_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-direct"}), "attached_direct_corrector");

  rigloop::testing::CorrectorRequests requests(SourcePath("config/dds/loopback.xml"), kDomain);
  requests.WaitForCorrector();
  services::CampaignRequestRecord request;
  request.rig_id = "mc-direct";
  request.campaign_id = "mc-direct-1";
  request.sample_rate_hz = recording.sample_rate_hz;
  request.config_yaml =
      "identification:\n  duration_s: 10\norders: [8]\ncorrection:\n  max_iterations: 0\n";
  request.output_dir = root_ + "/direct";
  request.settings_schema = services::kMultiChannelSettingsSchema;
  request.reference_channels = {"front.displacement", "rear.displacement"};
  request.reference_units = {"m", "m"};
  request.reference = recording.Columns(request.reference_channels);
  // The file names the rig it is for (the corrector refuses another rig id).
  request.rig_yaml = ReadText(rig_file);
  const std::string own_id = "rig_id: two-post-sim";
  ASSERT_NE(request.rig_yaml.find(own_id), std::string::npos);
  request.rig_yaml.replace(request.rig_yaml.find(own_id), own_id.size(), "rig_id: mc-direct");
  const services::CampaignStatusRecord status = requests.Run(request, seconds(600));
  ASSERT_TRUE(status.finished) << corrector.Stderr();
  EXPECT_NE(status.outcome, services::CampaignOutcome::kFailed) << status.message;
  EXPECT_EQ(ReadText(request.output_dir + "/rig.yaml"), request.rig_yaml);
  const std::string report = ReadText(request.output_dir + "/report.html");
  ASSERT_FALSE(report.empty()) << corrector.Stderr();
  EXPECT_EQ(report.find("no rig.yaml"), std::string::npos);
}

}  // namespace
}  // namespace rigloop
