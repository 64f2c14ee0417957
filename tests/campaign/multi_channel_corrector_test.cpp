// The multi-channel corrector node (issue 16; docs/process_graph.md, "A multi-channel corrector
// node"): `rigloop campaign --rig two_post_halfcar.yaml --mode processes --attach` sends the
// campaign to a running `rigloop node corrector`, which runs it over DDS on a running
// `rigloop node rig-sim` of the road simulator (real Fast DDS on the loopback profile, real
// CVODE) and writes the campaign directory. Held here: the attached campaign's summary.json,
// history, identification run and drives equal the in-process campaign's of the same settings
// bit for bit (every member but wall_time_s); a corrector killed with SIGKILL mid-campaign and
// started again resumes from its directory and ends with the same result; --attach --model
// plays no identification run and the identified campaign's drives; a corrector stopped by
// SIGTERM ends the campaign stopped and the front end hears it; bad input is refused before
// anything is played (by the front end, exit 2, and by the corrector itself for a request sent
// directly, a request whose rig file is not the rig the corrector plays on among them); bad
// input found only after a replay is a failure that keeps the directory. DDS domains 200,
// 211-214 and 220 belong to this file.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <filesystem>
#include <iostream>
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
using std::chrono::milliseconds;

const std::string kRig = "config/rigs/two_post_halfcar.yaml";
std::string Profile() { return SourcePath("config/dds/loopback.xml"); }

// Short: a 10 s identification run, two orders, two corrections of an 8 s reference.
const char* kSettings =
    "identification:\n  duration_s: 10\norders: [8, 12]\ncorrection:\n  max_iterations: 2\n"
    "  tolerance_percent: 0\n  stall_threshold: 0\n";

std::vector<std::string> DdsArgs(int domain) {
  return {"--dds-profile", Profile(), "--dds-domain", std::to_string(domain)};
}

std::vector<std::string> Campaign(const std::string& rig_id, const std::string& dir,
                                  std::vector<std::string> extra = {}) {
  std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--rig", SourcePath(kRig),
                                   "--rig-id", rig_id, "--out", dir};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

std::vector<std::string> Attached(std::vector<std::string> argv, int domain) {
  argv.insert(argv.end(), {"--mode", "processes", "--attach"});
  for (const std::string& a : DdsArgs(domain)) argv.push_back(a);
  return argv;
}

// An attached campaign of `rig_id` into `dir` with root/reference.csv and root/settings.yaml.
std::vector<std::string> AttachedFromFiles(const std::string& rig_id, const std::string& dir,
                                           const std::string& root, int domain) {
  return Attached(Campaign(rig_id, dir,
                           {"--reference", root + "/reference.csv", "--config",
                            root + "/settings.yaml"}),
                  domain);
}

// `text` with its first `from` replaced by `to` (the test fails if `from` is not there).
std::string Replaced(std::string text, const std::string& from, const std::string& to) {
  EXPECT_NE(text.find(from), std::string::npos) << from;
  if (text.find(from) != std::string::npos) text.replace(text.find(from), from.size(), to);
  return text;
}

std::vector<std::string> Node(const std::vector<std::string>& args, int domain) {
  std::vector<std::string> argv = {RigloopExecutable(), "node"};
  argv.insert(argv.end(), args.begin(), args.end());
  for (const std::string& a : DdsArgs(domain)) argv.push_back(a);
  return argv;
}

// The files a campaign writes that must be the same bit for bit in both modes.
void ExpectSameCampaign(const std::string& a, const std::string& b,
                        const std::vector<std::string>& files) {
  ASSERT_TRUE(fs::exists(b + "/summary.json")) << b;
  EXPECT_EQ(rigloop::testing::SummaryDifference(ReadText(a + "/summary.json"),
                                                ReadText(b + "/summary.json")),
            "");
  for (const std::string& file : files) {
    EXPECT_EQ(ReadText(a + "/" + file), ReadText(b + "/" + file)) << file;
  }
}

class MultiChannelCorrector : public ::testing::Test {
 protected:
  // One in-process campaign for the whole suite (the reference every test compares with).
  static void SetUpTestSuite() {
    root_ = new std::string(rigloop::testing::TempDir("mc_corrector"));
    rigloop::testing::WriteTwoPostReference(*root_ + "/reference.csv");
    WriteText(*root_ + "/settings.yaml", kSettings);
    const auto local = RunProcess(
        Campaign("mc-rig", *root_ + "/local",
                 {"--reference", *root_ + "/reference.csv", "--config", *root_ + "/settings.yaml"}),
        std::chrono::seconds(600));
    ASSERT_EQ(local.exit_code, 0) << local.err;
  }
  static void TearDownTestSuite() { delete root_; }

  std::vector<std::string> Inputs() const {
    return {"--reference", *root_ + "/reference.csv", "--config", *root_ + "/settings.yaml"};
  }
  static std::string* root_;
};
std::string* MultiChannelCorrector::root_ = nullptr;

TEST_F(MultiChannelCorrector, AnAttachedCampaignEqualsTheInProcessOneBitForBit) {
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-rig"}, 211),
                   "mc_corrector_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-rig"}, 211), "mc_corrector_node");
  const std::string dir = *root_ + "/attached";
  const auto attached =
      RunProcess(Attached(Campaign("mc-rig", dir, Inputs()), 211), std::chrono::seconds(900));
  ASSERT_EQ(attached.exit_code, 0) << attached.err << corrector.Stderr();
  // The front end's progress: every controlled channel's e_rel per iteration, from the status.
  EXPECT_NE(attached.err.find("campaign: iteration 2: e_rel front.displacement "),
            std::string::npos)
      << attached.err;
  EXPECT_NE(attached.out.find("  rear.displacement: "), std::string::npos) << attached.out;
  ExpectSameCampaign(*root_ + "/local", dir,
                     {"history.csv", "drive_final.csv", "identification.csv", "model.json",
                      "reference.csv", "session_state.txt", "iterations/002_drive.csv",
                      "iterations/002_response.csv"});
  EXPECT_NE(corrector.Stderr().find("multi-channel campaign"), std::string::npos)
      << corrector.Stderr();
  EXPECT_TRUE(corrector.Running());  // it serves the next campaign
}

TEST_F(MultiChannelCorrector, ACorrectorKilledMidCampaignResumesWhenStartedAgain) {
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-rig"}, 212),
                   "mc_resume_rig");
  auto corrector = std::make_unique<ChildProcess>(Node({"corrector", "--rig-id", "mc-rig"}, 212),
                                                  "mc_resume_node");
  const std::string dir = *root_ + "/killed";
  ChildProcess campaign(Attached(Campaign("mc-rig", dir, Inputs()), 212), "mc_resume_campaign");
  // Killed once the session has started (session_state.txt, written before iteration 0 is
  // played: polled, generous deadline), so that 3 replays (iterations 0-2) are still ahead and
  // the kill lands before the campaign ends even on an idle machine.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(400);
  while (!fs::exists(dir + "/session_state.txt") &&
         std::chrono::steady_clock::now() < deadline && campaign.Running()) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(dir + "/session_state.txt")) << campaign.Stderr();
  corrector->Signal(SIGKILL);
  ASSERT_NE(corrector->Wait(std::chrono::seconds(30)), 0);
  EXPECT_TRUE(campaign.Running()) << campaign.Stderr();
  // The front end still offers its request (TRANSIENT_LOCAL): a new corrector takes it and
  // continues the directory from its session state.
  corrector = std::make_unique<ChildProcess>(Node({"corrector", "--rig-id", "mc-rig"}, 212),
                                             "mc_resume_node2");
  ASSERT_EQ(campaign.Wait(std::chrono::seconds(600)), 0) << campaign.Stderr()
                                                         << corrector->Stderr();
  EXPECT_NE(corrector->Stderr().find("resuming " + dir + " after"), std::string::npos)
      << corrector->Stderr();
  ExpectSameCampaign(*root_ + "/local", dir,
                     {"history.csv", "drive_final.csv", "iterations/002_drive.csv",
                      "iterations/002_response.csv"});
}

// SIGTERM to the corrector mid-campaign: it ends the campaign stopped (summary.json says so,
// with the iterations so far), the attached front end hears the final status and exits 130 at
// once (not after its status timeout), and the corrector exits 0.
TEST_F(MultiChannelCorrector, AStoppedCorrectorEndsTheCampaignStoppedAndTheFrontEndHearsIt) {
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-rig"}, 212),
                   "mc_stop_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-rig"}, 212), "mc_stop_node");
  const std::string dir = *root_ + "/stopped";
  std::vector<std::string> inputs = Inputs();
  inputs.insert(inputs.end(), {"--max-iterations", "30"});
  ChildProcess campaign(Attached(Campaign("mc-rig", dir, inputs), 212), "mc_stop_campaign");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(400);
  while (!fs::exists(dir + "/iterations/001_response.csv") &&
         std::chrono::steady_clock::now() < deadline && campaign.Running()) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(dir + "/iterations/001_response.csv")) << campaign.Stderr();
  corrector.Signal(SIGTERM);
  EXPECT_EQ(corrector.Wait(std::chrono::seconds(120)), 0) << corrector.Stderr();
  EXPECT_EQ(campaign.Wait(std::chrono::seconds(60)), 130) << campaign.Stderr();
  const services::io::JsonValue summary = services::io::ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(summary.TextAt("status"), "stopped");
  EXPECT_GE(summary.Find("iterations")->items().size(), 2u);
  EXPECT_LT(summary.Find("iterations")->items().size(), 31u);
  EXPECT_TRUE(fs::exists(dir + "/session_state.txt"));
}

TEST_F(MultiChannelCorrector, AGivenModelSkipsTheIdentificationRun) {
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-rig"}, 213),
                   "mc_model_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-rig"}, 213), "mc_model_node");
  const std::string dir = *root_ + "/given";
  std::vector<std::string> inputs = Inputs();
  inputs.insert(inputs.end(), {"--model", *root_ + "/local/model.json"});
  const auto given =
      RunProcess(Attached(Campaign("mc-rig", dir, inputs), 213), std::chrono::seconds(900));
  ASSERT_EQ(given.exit_code, 0) << given.err << corrector.Stderr();
  EXPECT_FALSE(fs::exists(dir + "/identification.csv"));
  EXPECT_TRUE(fs::exists(dir + "/model_given.txt"));
  // Three replays (iterations 0-2), none of them an identification run.
  rig.Signal(SIGTERM);
  EXPECT_EQ(rig.Wait(std::chrono::seconds(60)), 0);
  EXPECT_NE(rig.Stderr().find("stopped after 3 drive(s)"), std::string::npos) << rig.Stderr();
  const services::io::JsonValue a =
      services::io::ParseJson(ReadText(*root_ + "/local/summary.json"));
  const services::io::JsonValue b = services::io::ParseJson(ReadText(dir + "/summary.json"));
  EXPECT_EQ(b.Find("model_given")->Bool(), true);
  // The identified campaign's model inverted on the same noise streams: the same drives and
  // errors, bit for bit.
  for (const char* key : {"iterations", "final_percent", "model", "final_worst_percent"}) {
    ASSERT_NE(a.Find(key), nullptr) << key;
    EXPECT_EQ(rigloop::testing::SummaryDifference(*a.Find(key), *b.Find(key), key), "");
  }
  for (const char* file : {"drive_final.csv", "iterations/000_drive.csv"}) {
    EXPECT_EQ(ReadText(*root_ + "/local/" + file), ReadText(dir + "/" + file)) << file;
  }
}

// Refused before anything is played: by the front end (exit 2, the error its last line) and,
// for a request sent to it directly, by the corrector (a failed status naming the problem).
TEST_F(MultiChannelCorrector, BadInputIsRefusedBeforeAnythingIsPlayed) {
  // Another rig under the id the front end's rig file names: its channels are not the file's.
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath("config/rigs/four_poster.yaml"),
                         "--rig-id", "mc-four"},
                        214),
                   "mc_bad_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-four"}, 214), "mc_bad_node");
  {
    const auto r = RunProcess(Attached(Campaign("mc-four", *root_ + "/bad_rig", Inputs()), 214),
                              std::chrono::seconds(180));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("rigloop: error: the rig node of 'mc-four'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("other drive channels or limits than the rig file"), std::string::npos)
        << r.err;
  }
  // A model of another rig (its drive channels renamed) and a reference with one of the two
  // controlled channels: one line, exit 2, no directory, nothing sent.
  std::string model = ReadText(*root_ + "/local/model.json");
  for (std::size_t at = model.find("front.drive"); at != std::string::npos;
       at = model.find("front.drive", at)) {
    model.replace(at, 11, "fl.drive");
  }
  WriteText(*root_ + "/other_model.json", model);
  WriteText(*root_ + "/one_channel.csv", "t,front.displacement\n0,0\n0.0009765625,0\n");
  struct BadCase {
    std::vector<std::string> extra;
    std::string expected;
  };
  const std::vector<BadCase> cases = {
      {{"--model", *root_ + "/other_model.json"}, "fl.drive"},
      {{"--reference", *root_ + "/one_channel.csv"}, "rear.displacement"},
  };
  for (const BadCase& c : cases) {
    const std::string dir = *root_ + "/bad_" + std::to_string(&c - cases.data());
    std::vector<std::string> inputs = Inputs();
    if (c.extra[0] == "--reference") inputs.erase(inputs.begin(), inputs.begin() + 2);
    inputs.insert(inputs.end(), c.extra.begin(), c.extra.end());
    const auto r = RunProcess(Attached(Campaign("mc-four", dir, inputs), 214));
    EXPECT_EQ(r.exit_code, 2) << c.expected << ": " << r.err;
    EXPECT_EQ(r.err.rfind("rigloop: error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir)) << dir;
  }

  // Requests sent straight to the corrector: a two-post campaign for the four-poster, and an
  // older front end's single-channel request for it. Each ends failed at once, naming why.
  rigloop::testing::CorrectorRequests corrector_requests(Profile(), 214);
  corrector_requests.WaitForCorrector(std::chrono::seconds(60));
  services::CampaignRequestRecord request;
  request.rig_id = "mc-four";
  request.campaign_id = "mc-bad-channels";
  request.sample_rate_hz = 1024.0;
  request.config_yaml = std::string(kSettings) + "controlled: [front.displacement, "
                                                 "rear.displacement]\n";
  request.output_dir = *root_ + "/bad_direct";
  request.settings_schema = services::kMultiChannelSettingsSchema;
  request.reference_channels = {"front.displacement", "rear.displacement"};
  request.reference_units = {"m", "m"};
  request.reference = Eigen::MatrixXd::Zero(8192, 2);
  request.rig_yaml = Replaced(ReadText(SourcePath("config/rigs/four_poster.yaml")),
                              "rig_id: four-poster-sim", "rig_id: mc-four");
  services::CampaignStatusRecord status = corrector_requests.Run(request);
  EXPECT_EQ(status.outcome, services::CampaignOutcome::kFailed);
  EXPECT_NE(status.message.find("front.displacement"), std::string::npos) << status.message;

  services::CampaignRequestRecord single;
  single.rig_id = "mc-four";
  single.campaign_id = "mc-bad-single";
  single.sample_rate_hz = 1024.0;
  single.reference_m = Eigen::VectorXd::Zero(8192);
  single.config_yaml = "{}\n";
  status = corrector_requests.Run(single);
  EXPECT_EQ(status.outcome, services::CampaignOutcome::kFailed);
  EXPECT_NE(status.message.find("drive channels: a single-channel request"), std::string::npos)
      << status.message;
  // Nothing of any was played,
  rig.Signal(SIGTERM);
  EXPECT_EQ(rig.Wait(std::chrono::seconds(60)), 0);
  EXPECT_NE(rig.Stderr().find("stopped after 0 drive(s)"), std::string::npos) << rig.Stderr();
  // and a refused request leaves no directory behind on the corrector's host.
  EXPECT_FALSE(fs::exists(request.output_dir)) << request.output_dir;
}

// The rig file a request carries (rig_yaml: the directory's rig.yaml, the report's limits, what
// a resume runs on) is checked by the corrector itself against the RigInfo of the rig node it
// plays on, with the front end's functions (RequireSameRig, RequireSameRigParameters): sent
// straight to the corrector of a two-post, the four-poster's file, the two-post's with another
// stroke limit, an MSP25's, the two-post's naming another rig id, with another body mass or rear
// spring (not in RigInfo: the node's config digest), and no file are refused, each with one line
// naming what differs, marked input_refused; no directory is made and the rig node plays
// nothing. The request is otherwise one the corrector runs (the recorded roads, the short
// settings): AttachedCampaign.TheCorrectorsDirectoryHasTheRigFileAndTheReport runs it with the
// two-post's own file (its rig id the node's). Domain 200.
TEST(MultiChannelCorrectorRigFile, AnotherRigsFileIsRefusedBeforeAnythingIsWrittenOrPlayed) {
  const std::string root = rigloop::testing::TempDir("mc_corrector_rig_file");
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-file"}, 200),
                   "mc_file_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-file"}, 200), "mc_file_node");
  rig_sim::RoadSimulatorRig local(services::LoadRoadRigConfig(SourcePath(kRig)));
  const testing::RoadRecording recording = testing::RecordRoads(local);

  const std::string own =
      Replaced(ReadText(SourcePath(kRig)), "rig_id: two-post-sim", "rig_id: mc-file");
  const std::string other_stroke = Replaced(own, "  stroke_m: 0.120 ", "  stroke_m: 0.100 ");
  struct ForeignFile {
    std::string yaml;
    std::string expected;  // what the line names
  };
  const std::vector<ForeignFile> files = {
      {ReadText(SourcePath("config/rigs/four_poster.yaml")),
       "announces other drive channels or limits than the rig file (front.drive, rear.drive; "
       "the file's front_left.drive, front_right.drive, rear_left.drive, rear_right.drive)"},
      {other_stroke,
       "announces other drive channels or limits than the rig file (front.drive: stroke 0.12 m; "
       "the file's 0.1 m)"},
      {ReadText(SourcePath("config/rigs/msp25_bypass_closed.yaml")), "the request's rig_yaml: "},
      // What RigInfo does not carry: the rig id, and a simulator parameter (a heavier body, a
      // stiffer rear spring) that the node's config digest covers; and no file at all. Each of
      // these ran its campaign before the corrector compared them.
      {ReadText(SourcePath(kRig)),
       "announces another rig id than the rig file ('mc-file'; the file's 'two-post-sim')"},
      {Replaced(own, "  sprung_mass_kg: 700 ", "  sprung_mass_kg: 760 "),
       "announces other simulator parameters than the rig file (config digest fnv1a64:"},
      {Replaced(own, "  spring_n_m: 24000 ", "  spring_n_m: 25000 "),
       "announces other simulator parameters than the rig file (config digest fnv1a64:"},
      {"", "a multi-channel campaign needs rig_yaml"},
  };
  rigloop::testing::CorrectorRequests requests(Profile(), 200);
  requests.WaitForCorrector();
  for (const ForeignFile& file : files) {
    const std::size_t i = static_cast<std::size_t>(&file - files.data());
    services::CampaignRequestRecord request;
    request.rig_id = "mc-file";
    request.campaign_id = "mc-file-" + std::to_string(i);
    request.sample_rate_hz = recording.sample_rate_hz;
    request.config_yaml = kSettings;
    request.output_dir = root + "/campaign_" + std::to_string(i);
    request.settings_schema = services::kMultiChannelSettingsSchema;
    request.reference_channels = {"front.displacement", "rear.displacement"};
    request.reference_units = {"m", "m"};
    request.reference = recording.Columns(request.reference_channels);
    request.rig_yaml = file.yaml;
    const services::CampaignStatusRecord status = requests.Run(request);
    std::cout << "[refused] " << status.message << "\n";
    EXPECT_EQ(status.outcome, services::CampaignOutcome::kFailed) << i;
    EXPECT_TRUE(status.input_refused) << status.message;
    EXPECT_EQ(status.message.rfind("campaign " + request.campaign_id + ": ", 0), 0u)
        << status.message;
    EXPECT_NE(status.message.find(file.expected), std::string::npos) << status.message;
    EXPECT_EQ(status.message.find('\n'), std::string::npos) << status.message;
    EXPECT_FALSE(fs::exists(request.output_dir)) << request.output_dir;
  }
  EXPECT_TRUE(corrector.Running()) << corrector.Stderr();
  rig.Signal(SIGTERM);
  EXPECT_EQ(rig.Wait(std::chrono::seconds(60)), 0);
  EXPECT_NE(rig.Stderr().find("stopped after 0 drive(s)"), std::string::npos) << rig.Stderr();
  fs::remove_all(root);
}

// The front end compares what RigInfo does not carry too (RequireSameRigParameters), before
// the request goes out: a rig node that runs the two-post with a heavier body under the
// campaign's rig id (its channels, rate and limits the file's) is refused, exit 2, one line
// naming both config digests and the key (the node's announced values), no directory left and
// no drive played. Without the digest this
// campaign ran on the heavier rig and DIR/rig.yaml stated the nominal one. Domain 221.
TEST(MultiChannelCorrectorRigFile, TheFrontEndRefusesARigNodeWithOtherSimulatorParameters) {
  const std::string root = rigloop::testing::TempDir("mc_front_end_params");
  rigloop::testing::WriteTwoPostReference(root + "/reference.csv");
  WriteText(root + "/settings.yaml", kSettings);
  WriteText(root + "/heavier.yaml",
            Replaced(ReadText(SourcePath(kRig)), "  sprung_mass_kg: 700 ",
                     "  sprung_mass_kg: 760 "));
  ChildProcess rig(Node({"rig-sim", "--rig", root + "/heavier.yaml", "--rig-id", "mc-params"}, 221),
                   "mc_params_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-params"}, 221), "mc_params_node");
  const std::string dir = root + "/campaign";
  const auto r =
      RunProcess(AttachedFromFiles("mc-params", dir, root, 221), std::chrono::seconds(180));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("rigloop: error: the rig node of 'mc-params' (node "), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("announces other simulator parameters than the rig file (config digest "
                       "fnv1a64:"),
            std::string::npos)
      << r.err;
  // The key that differs, from the values the node announces (issue 17 review, finding 5).
  EXPECT_NE(r.err.find(": body.sprung_mass_kg is 760 on the node, 700 in the file)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir)) << dir;
  EXPECT_TRUE(corrector.Running()) << corrector.Stderr();
  rig.Signal(SIGTERM);
  EXPECT_EQ(rig.Wait(std::chrono::seconds(60)), 0);
  EXPECT_NE(rig.Stderr().find("stopped after 0 drive(s)"), std::string::npos) << rig.Stderr();
  fs::remove_all(root);
}

// Bad input found only once something was played (an H1 segment longer than the 2 s
// identification run: FRF matrix after the identification run) is the campaign's failure, not a
// refusal of its input: exit 1, and the directory the front end made stays with what was played
// and a failed summary.json (as a refusal, exit 2, the front end removed it, the corrector's
// identification run with it).
// A Welch segment longer than the identification run: the corrector refuses the request before
// it plays anything (it once played the run and failed at the H1 after it), the front end exits 2
// with that line and removes the directory it made.
TEST(MultiChannelCorrectorFailure, ASegmentLongerThanTheIdentificationRunIsRefusedBeforeItIsPlayed) {
  const std::string root = rigloop::testing::TempDir("mc_corrector_late");
  rigloop::testing::WriteTwoPostReference(root + "/reference.csv");
  WriteText(root + "/settings.yaml",
            "identification:\n  duration_s: 2\norders: [8]\nfrf:\n  segment_length: 65536\n");
  ChildProcess rig(Node({"rig-sim", "--rig", SourcePath(kRig), "--rig-id", "mc-late"}, 220),
                   "mc_late_rig");
  ChildProcess corrector(Node({"corrector", "--rig-id", "mc-late"}, 220), "mc_late_node");
  const std::string dir = root + "/late";
  const auto r =
      RunProcess(AttachedFromFiles("mc-late", dir, root, 220), std::chrono::seconds(300));
  EXPECT_EQ(r.exit_code, 2) << r.err << corrector.Stderr();
  EXPECT_NE(r.err.find("frf.segment_length 65536 samples is longer than the identification run's"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir + "/identification.csv")) << dir;
  fs::remove_all(root);
}

}  // namespace
}  // namespace rigloop
