// `rigloop campaign` on the two-post road simulator (config/rigs/two_post_halfcar.yaml): the
// multi-channel campaign through the real executable and real files (issue 16, the command
// line). The reference is recorded on the same rig model from a road-like displacement pair
// (seeded), written as a CSV or RPC III file with named columns; the campaign runs with a short
// identification run (10 s) so a test takes seconds. Bad input: one line, exit 2, no directory.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "correction/fatigue.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_session.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/csv.hpp"
#include "services/io/json_reader.hpp"
#include "services/io/time_history.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::SourcePath;
using rigloop::testing::WriteText;

const std::string kRig = "config/rigs/two_post_halfcar.yaml";
// Short enough for seconds per campaign: 10 s of identification noise (the default is 30 s).
const std::string kQuickSettings =
    "identification:\n  duration_s: 10\ncorrection:\n  max_iterations: 3\n";

int CountLines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

// Every response channel of the two-post rig played with road-like drives (8 s, at rest 1.5 s at
// each end, one seed per actuator, 20 mm / 0.3 m/s peak targets), noise stream 999 (no campaign
// replay uses it): so an exact drive exists.
const testing::RoadRecording& TwoPostRecording() {
  static const testing::RoadRecording recording = [] {
    rig_sim::RoadSimulatorRig rig(services::LoadRoadRigConfig(SourcePath(kRig)));
    return testing::RecordRoads(rig);
  }();
  return recording;
}

// A reference file of `names` (in that column order) from the recording; RPC III by extension.
std::string WriteReference(const std::string& path, const std::vector<std::string>& names,
                           const std::vector<std::string>& units = {}) {
  services::io::TimeHistoryWriteOptions options;
  options.rpc3.data_type = services::io::Rpc3DataType::kFloatingPoint;
  return testing::WriteRecordedReference(TwoPostRecording(), path, names, options, units);
}

services::io::JsonValue Summary(const std::string& dir) {
  return services::io::ParseJson(ReadText(dir + "/summary.json"));
}

const services::io::JsonValue& Member(const services::io::JsonValue& v, const std::string& key) {
  const services::io::JsonValue* m = v.Find(key);
  if (m == nullptr) {
    ADD_FAILURE() << "no member " << key;
    static const services::io::JsonValue null;
    return null;
  }
  return *m;
}

TEST(MultiChannelCampaignCli, TwoPostDisplacementsEndToEnd) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_e2e");
  // Columns in another order than the controlled channels: matched by name.
  const std::string reference =
      WriteReference(tmp + "/reference.csv", {"rear.displacement", "front.displacement"});
  const std::string settings = WriteText(tmp + "/settings.yaml", kQuickSettings);
  const std::string dir = tmp + "/campaign";
  const auto run = RunProcess({RigloopExecutable(), "campaign", "--rig", SourcePath(kRig),
                               "--reference", reference, "--config", settings, "--out", dir},
                              std::chrono::seconds(300));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // One progress line per iteration, on stderr.
  for (int i = 0; i <= 3; ++i) {
    EXPECT_NE(run.err.find("campaign: iteration " + std::to_string(i) + ": e_rel"),
              std::string::npos)
        << run.err;
  }
  EXPECT_NE(run.out.find("campaign max_iterations"), std::string::npos) << run.out;

  const services::io::JsonValue summary = Summary(dir);
  EXPECT_EQ(summary.TextAt("schema"), "rigloop.multi_channel_campaign/1");
  EXPECT_EQ(summary.TextAt("status"), "max_iterations");
  EXPECT_EQ(summary.NumberAt("replays"), 5);  // identification + iterations 0-3
  EXPECT_EQ(summary.TextAt("model").rfind("ss(", 0), 0u) << summary.TextAt("model");
  EXPECT_GT(Member(Member(summary, "convergence_check"), "max_factor").Number(), 0.0);
  const auto& iterations = Member(summary, "iterations").items();
  ASSERT_EQ(iterations.size(), 4u);
  // Measured (drive seeds 5 and 22, 10 s identification, ss(16) chosen with a check of 1.33):
  // front / rear 89.6 / 14.3 % at iteration 0, 3.76 / 1.90 % after 3 corrections
  // (docs/correction.md, "Several channels from the command line"; the 0.2 % is not
  // reached with this short identification). Held with margin: every channel below 6 % and 10x
  // better than iteration 0's worst.
  const double first_worst = iterations.front().NumberAt("worst_percent");
  const auto& final_percent = Member(summary, "final_percent");
  for (const std::string channel : {"front.displacement", "rear.displacement"}) {
    const double e = Member(final_percent, channel).Number();
    EXPECT_LT(e, 6.0) << channel;
    EXPECT_LT(e, first_worst / 10.0) << channel;
  }
  EXPECT_NEAR(summary.NumberAt("final_worst_percent"),
              std::max(Member(final_percent, "front.displacement").Number(),
                       Member(final_percent, "rear.displacement").Number()),
              1e-12);

  // The directory: every iteration's drive and response as named multi-column CSVs, the final
  // drive as CSV and RPC III, the history.
  for (int i = 0; i <= 3; ++i) {
    const std::string stem = dir + "/iterations/00" + std::to_string(i);
    const services::io::CsvTable drive = services::io::ReadCsv(stem + "_drive.csv");
    EXPECT_EQ(drive.columns, (std::vector<std::string>{"t", "front.drive", "rear.drive"}));
    const services::io::CsvTable response = services::io::ReadCsv(stem + "_response.csv");
    EXPECT_EQ(response.columns,
              (std::vector<std::string>{"t", "front.displacement", "rear.displacement"}));
    EXPECT_EQ(response.rows(), TwoPostRecording().samples.rows());
  }
  const services::io::TimeHistory drv = services::io::ReadTimeHistory(dir + "/drive_final.drv");
  EXPECT_EQ(drv.names, (std::vector<std::string>{"front.drive", "rear.drive"}));
  EXPECT_EQ(drv.units, (std::vector<std::string>{"mm", "mm"}));
  const services::io::CsvTable final_csv = services::io::ReadCsv(dir + "/drive_final.csv");
  // SHORT_INTEGER quantisation: half a count of the peak's 32752 counts.
  const double peak_mm = 1e3 * final_csv.values.rightCols(2).cwiseAbs().maxCoeff();
  EXPECT_LE((drv.values - 1e3 * final_csv.values.rightCols(2)).cwiseAbs().maxCoeff(),
            peak_mm / 32752.0);
  EXPECT_EQ(CountLines(ReadText(dir + "/history.csv")), 5);
  for (const char* file : {"campaign.yaml", "rig.yaml", "reference.csv", "identification.csv",
                           "session_state.txt", "report.html"}) {
    EXPECT_TRUE(fs::exists(dir + "/" + file)) << file;
  }

  // report.html (services/report/multi_channel_report): its three figures, each controlled
  // channel's final e_rel exactly as summary.json's, and each drive channel's peak stroke as
  // the drive check measures it on drive_final.csv.
  const std::string report = ReadText(dir + "/report.html");
  for (const char* id : {"id=\"fig-summary\"", "id=\"fig-convergence\"", "id=\"fig-tracking\"",
                         "id=\"fig-psd\"", "id=\"fig-fatigue\"", "id=\"fig-limits\"",
                         "id=\"fig-frf\"", "front.displacement (mm)", "Outcome: <b>max_iterations</b>"}) {
    EXPECT_NE(report.find(id), std::string::npos) << id;
  }
  EXPECT_EQ(report.find("Not available"), std::string::npos);
  const auto data_value = [&](const std::string& key) {
    const std::size_t at = report.find("data-key=\"" + key + "\" data-value=\"");
    if (at == std::string::npos) return std::string("(no " + key + ")");
    const std::size_t begin = report.find("data-value=\"", at) + 12;
    return report.substr(begin, report.find('"', begin) - begin);
  };
  for (const std::string channel : {"front.displacement", "rear.displacement"}) {
    EXPECT_EQ(std::stod(data_value("final_percent." + channel)),
              Member(final_percent, channel).Number())
        << channel;
  }
  // The tracking figure scores the kept iteration's response file against reference.csv over
  // the session's window: summary.json's e_rel to the files' 12 significant digits. The
  // fatigue table is CompareFatigue of those columns over that window.
  const int best = static_cast<int>(summary.NumberAt("best_iteration"));
  const services::io::CsvTable kept =
      services::io::ReadCsv(dir + "/iterations/00" + std::to_string(best) + "_response.csv");
  const services::io::CsvTable stored = services::io::ReadCsv(dir + "/reference.csv");
  const services::MultiChannelCampaignConfig config = services::ParseMultiChannelCampaignConfig(
      ReadText(dir + "/campaign.yaml"), "campaign.yaml");
  const rig_sim::RoadSimulatorRig rig(services::LoadRoadRigConfig(SourcePath(kRig)));
  std::vector<correction::DriveChannelLimits> limits;
  for (const auto& drive : rig.drive_channels()) limits.push_back({drive.name, drive.limits});
  const correction::EvaluationWindow window = correction::RequireUsableMultiChannelReference(
      stored.values.rightCols(2), rig.sample_rate_hz(), limits,
      {"front.displacement", "rear.displacement"}, config.settings.correction);
  for (const std::string channel : {"front.displacement", "rear.displacement"}) {
    EXPECT_NEAR(std::stod(data_value("tracking." + channel + ".percent")),
                Member(final_percent, channel).Number(),
                1e-9 * Member(final_percent, channel).Number())
        << channel;
    const correction::FatigueComparison f = correction::CompareFatigue(
        kept.Column(channel).segment(window.begin, window.size()),
        stored.Column(channel).segment(window.begin, window.size()));
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::stod(data_value("fatigue." + channel + ".damage_ratio." + std::to_string(k))),
                f.damage_ratio[k])
          << channel << " m index " << k;
    }
  }
  // The frequency-response figure is the H1 of identification.csv with campaign.yaml's Welch
  // segments: each channel's share of coherent bins up to the excitation's band edge.
  const services::io::CsvTable id = services::io::ReadCsv(dir + "/identification.csv");
  const correction::FrfMatrixEstimate h1 = correction::EstimateFrfMatrixH1(
      id.values.middleCols(1, 2), id.values.rightCols(2), rig.sample_rate_hz(),
      {"front.drive", "rear.drive"}, {"front.displacement", "rear.displacement"},
      config.settings.welch);
  for (Eigen::Index c = 0; c < 2; ++c) {
    const std::string channel = c == 0 ? "front.displacement" : "rear.displacement";
    int bins = 0, coherent = 0;
    for (Eigen::Index k = 1; k < h1.frequency_hz.size(); ++k) {
      if (h1.excited(k) > 0.0 && h1.frequency_hz(k) <= config.settings.excitation.band_high_hz) {
        ++bins;
        if (h1.multiple_coherence(k, c) >= config.settings.coherence_threshold) ++coherent;
      }
    }
    ASSERT_GT(bins, 0);
    const double fraction = static_cast<double>(coherent) / bins;
    EXPECT_EQ(std::stod(data_value("frf." + channel + ".coherent_fraction")), fraction) << channel;
    // A displacement controlled at its own actuator: coherent over most of the band.
    EXPECT_GT(fraction, 0.5) << channel;
  }
  for (Eigen::Index c = 0; c < 2; ++c) {
    const std::string name = c == 0 ? "front.drive" : "rear.drive";
    const double peak = final_csv.values.col(c + 1).cwiseAbs().maxCoeff();
    EXPECT_NEAR(std::stod(data_value("limits." + name + ".stroke_m")), peak, 1e-15) << name;
  }

  // The final drive played again by `rigloop simulate` (another noise stream) gives the
  // summary's errors to within the noise: the drive on disk is the one the summary scores.
  const std::string replay = tmp + "/replay.csv";
  const auto sim = RunProcess({RigloopExecutable(), "simulate", "--rig", SourcePath(kRig),
                               "--drive", dir + "/drive_final.csv", "--out", replay});
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const services::io::CsvTable replayed = services::io::ReadCsv(replay);
  const Eigen::MatrixXd r = TwoPostRecording().Columns({"front.displacement", "rear.displacement"});
  for (Eigen::Index c = 0; c < 2; ++c) {
    const std::string name = c == 0 ? "front.displacement" : "rear.displacement";
    // The campaign's window excludes the 1 s taper at each end; the whole record is compared
    // here, where r and y are both at rest: the same norm to within the rest segments' noise.
    const Eigen::Index taper = static_cast<Eigen::Index>(TwoPostRecording().sample_rate_hz);
    const Eigen::Index n = r.rows() - 2 * taper;
    const Eigen::VectorXd e = r.col(c).segment(taper, n) - replayed.Column(name).segment(taper, n);
    const double percent = 100.0 * e.norm() / r.col(c).segment(taper, n).norm();
    // Another noise realisation than the campaign's replay: the transducer noise floor is
    // 0.07 % per channel, so 0.3 percentage points is generous.
    EXPECT_NEAR(percent, Member(final_percent, name).Number(), 0.3) << name;
  }
}

// Remote body accelerations from a multi-channel RPC III file in g, columns matched by DESC;
// the frf method and one correction keep it short. What is held: it runs, reads the unit, and
// the correction improves on iteration 0 (not the 1 %: docs/correction.md).
TEST(MultiChannelCampaignCli, TwoPostBodyAccelerationsFromRpc3InG) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_rpc3");
  const testing::RoadRecording& rec = TwoPostRecording();
  services::io::TimeHistory h;
  h.sample_rate_hz = rec.sample_rate_hz;
  h.names = {"body.rear.acceleration", "body.front.acceleration"};
  h.units = {"g", "g"};
  h.values = rec.Columns(h.names) / 9.80665;
  services::io::TimeHistoryWriteOptions options;
  options.rpc3.data_type = services::io::Rpc3DataType::kFloatingPoint;
  services::io::WriteTimeHistory(tmp + "/body.rsp", h, options);
  const std::string settings =
      WriteText(tmp + "/settings.yaml",
                "method: frf\ncontrolled: [body.front.acceleration, body.rear.acceleration]\n"
                "identification:\n  duration_s: 10\ncorrection:\n  max_iterations: 1\n");
  const std::string dir = tmp + "/campaign";
  const auto run =
      RunProcess({RigloopExecutable(), "campaign", "--rig", SourcePath(kRig), "--reference",
                  tmp + "/body.rsp", "--config", settings, "--out", dir},
                 std::chrono::seconds(300));
  ASSERT_TRUE(run.exit_code == 0 || run.exit_code == 3) << run.err;
  const services::io::JsonValue summary = Summary(dir);
  EXPECT_EQ(summary.TextAt("model"), "H1");
  // reference.csv holds the reference as the campaign reproduces it: m/s^2, controlled order.
  const services::io::CsvTable stored = services::io::ReadCsv(dir + "/reference.csv");
  EXPECT_EQ(stored.columns,
            (std::vector<std::string>{"t", "body.front.acceleration", "body.rear.acceleration"}));
  const Eigen::VectorXd front = rec.Columns({"body.front.acceleration"}).col(0);
  // The RPC III file's FLOATING_POINT values are float32 (relative rounding 6e-8), in g.
  EXPECT_LE((stored.Column("body.front.acceleration") - front).cwiseAbs().maxCoeff(),
            1e-6 * front.cwiseAbs().maxCoeff());
  const auto& iterations = Member(summary, "iterations").items();
  ASSERT_GE(iterations.size(), 1u);
  EXPECT_LT(summary.NumberAt("final_worst_percent"), iterations.front().NumberAt("worst_percent"));
}

struct BadCase {
  std::string what;
  std::vector<std::string> extra;  // arguments after --rig and --out
  std::string expected;            // in the one error line
};

TEST(MultiChannelCampaignCli, BadInputIsOneLineExit2AndNothingWritten) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_bad");
  const std::vector<std::string> both = {"front.displacement", "rear.displacement"};
  const std::string good = WriteReference(tmp + "/good.csv", both);
  const std::string missing = WriteReference(tmp + "/missing.csv", {"front.displacement"});
  const std::string extra = WriteReference(
      tmp + "/extra.csv", {"front.displacement", "rear.displacement", "front.force"});
  const std::string duplicate = WriteText(
      tmp + "/duplicate.csv", "t,front.displacement,front.displacement\n0,0,0\n0.0009765625,0,0\n");
  const std::string no_t =
      WriteText(tmp + "/no_t.csv", "front.displacement,rear.displacement\n0,0\n0,0\n");
  const std::string wrong_unit = WriteReference(tmp + "/wrong_unit.rsp", both, {"mm", "m/s^2"});
  const std::string rpc3_duplicate =
      WriteReference(tmp + "/duplicate.rsp", {"front.displacement", "front.displacement"});
  // 512 Hz: every other sample of the 1024 Hz recording.
  const std::string slow = WriteText(tmp + "/slow.csv", [&] {
    std::string text = "t,front.displacement,rear.displacement\n";
    const Eigen::MatrixXd r = TwoPostRecording().Columns(both);
    std::ostringstream rows;
    rows.precision(12);
    for (Eigen::Index i = 0; i < r.rows(); i += 2) {
      rows << static_cast<double>(i / 2) / 512.0 << "," << r(i, 0) << "," << r(i, 1) << "\n";
    }
    return text + rows.str();
  }());
  const auto config = [&](const std::string& name, const std::string& text) {
    return WriteText(tmp + "/" + name, text);
  };
  const std::string earlier = tmp + "/earlier";
  fs::create_directories(earlier);
  WriteText(earlier + "/summary.json", "{}\n");
  // A multi-channel campaign's directory (its rig.yaml a road simulator's) stopped before its
  // model: no session state, nothing to resume.
  const std::string resumable = tmp + "/resumable";
  fs::create_directories(resumable);
  WriteText(resumable + "/rig.yaml", ReadText(SourcePath(kRig)));
  WriteText(resumable + "/campaign.yaml", kQuickSettings);

  const std::vector<BadCase> cases = {
      {"missing column",
       {"--reference", missing},
       "missing.csv: no channel 'rear.displacement' (controlled: front.displacement, "
       "rear.displacement; the file has: front.displacement)"},
      {"extra column",
       {"--reference", extra},
       "extra.csv: channel 'front.force' is not a controlled channel"},
      {"duplicate column", {"--reference", duplicate}, "duplicate column 'front.displacement'"},
      {"duplicate RPC III channel",
       {"--reference", rpc3_duplicate},
       "duplicate.rsp: channel 'front.displacement' appears twice (channels 1 and 2)"},
      {"no t", {"--reference", no_t}, "no_t.csv: no 't' column"},
      {"wrong unit",
       {"--reference", wrong_unit},
       "wrong_unit.rsp: channel 'rear.displacement' is in 'm/s^2', not a length unit"},
      {"wrong rate", {"--reference", slow}, "slow.csv: the reference is at 512 Hz, the rig"},
      {"single-channel key",
       {"--reference", good, "--config", config("c1.yaml", "candidates: [\"arx:1,1,1\"]\n")},
       "c1.yaml: unknown multi-channel campaign setting 'candidates' (line 1"},
      {"unknown nested key",
       {"--reference", good, "--config", config("c2.yaml", "correction:\n  scatter_band: 2\n")},
       "unknown multi-channel campaign setting 'correction.scatter_band' (line 2"},
      {"the single-channel learning mode",
       {"--reference", good, "--config",
        config("c2b.yaml", "correction:\n  learning:\n    mode: secant\n")},
       "c2b.yaml: correction.learning.mode: unknown learning mode 'secant' (none | broyden | "
       "least_squares) (line 3)"},
      {"wrong type",
       {"--reference", good, "--config", config("c3.yaml", "orders: 8\n")},
       "c3.yaml: orders: expected a list of state-space orders"},
      {"unknown method",
       {"--reference", good, "--method", "arx"},
       "method: unknown multi-channel method 'arx'"},
      {"unknown controlled channel",
       {"--reference", good, "--config",
        config("c4.yaml", "controlled: [front.displacement, body.middle.acceleration]\n")},
       "controlled: the rig two-post-sim has no response channel 'body.middle.acceleration'"},
      {"unknown drive channel",
       {"--reference", good, "--config", config("c5.yaml", "drives: [left.drive]\n")},
       "drives: the rig two-post-sim has no drive channel 'left.drive'"},
      {"controlled named twice",
       {"--reference", good, "--config",
        config("c6.yaml", "controlled: [front.displacement, front.displacement]\n")},
       "controlled: 'front.displacement' is named twice"},
      {"identification refused",
       {"--reference", good, "--config",
        config("c7.yaml",
               "identification:\n  level_m: 0.5\ncorrection:\n  safety:\n    policy: refuse\n")},
       "identification drive refused"},
      {"attach in process",
       {"--reference", good, "--mode", "in-process", "--attach"},
       "--attach needs --mode processes"},
      // --attach --resume is no longer refused: the corrector continues its directory
      // (attached_campaign_test).
      {"no reference", {}, "--reference FILE is needed"},
      {"earlier campaign", {"--reference", good, "--out", earlier}, "holds an earlier campaign"},
      {"resume with nothing to resume",
       {"--resume", resumable, "--out", resumable},
       "nothing to resume (no session_state.txt); give --reference"},
      {"resume with other settings",
       {"--resume", resumable, "--out", resumable, "--max-iterations", "7"},
       "correction.max_iterations is 7 here but 3 in the campaign (a resumed campaign keeps its "
       "settings)"},
  };
  for (const BadCase& c : cases) {
    const std::string dir = tmp + "/out_" + std::to_string(&c - cases.data());
    std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--rig", SourcePath(kRig)};
    if (std::find(c.extra.begin(), c.extra.end(), "--out") == c.extra.end()) {
      argv.insert(argv.end(), {"--out", dir});
    }
    argv.insert(argv.end(), c.extra.begin(), c.extra.end());
    const auto r = RunProcess(argv);
    EXPECT_EQ(r.exit_code, 2) << c.what << ": " << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << c.what << ": " << r.err;
    EXPECT_EQ(r.err.rfind("rigloop: error: ", 0), 0u) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.what << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir)) << c.what << ": " << dir << " was written";
  }
  EXPECT_EQ(ReadText(earlier + "/summary.json"), "{}\n");
}

// One drive channel of two: the other actuator is held at rest (its column is not in the
// drives), and the reference is that actuator's own displacement.
TEST(MultiChannelCampaignCli, ASubsetOfTheDrivesIsCorrectedAndTheOthersHeldAtRest) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_subset");
  const std::string reference = WriteReference(tmp + "/front.csv", {"front.displacement"});
  const std::string settings =
      WriteText(tmp + "/settings.yaml", "drives: [front.drive]\n" + kQuickSettings);
  const std::string dir = tmp + "/campaign";
  const auto run = RunProcess({RigloopExecutable(), "campaign", "--rig", SourcePath(kRig),
                               "--reference", reference, "--config", settings, "--out", dir},
                              std::chrono::seconds(300));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const services::io::JsonValue summary = Summary(dir);
  EXPECT_EQ(Member(summary, "controlled").items().size(), 1u);  // the default: front.displacement
  EXPECT_EQ(Member(summary, "controlled").items().front().Text(), "front.displacement");
  const services::io::CsvTable drive = services::io::ReadCsv(dir + "/drive_final.csv");
  EXPECT_EQ(drive.columns, (std::vector<std::string>{"t", "front.drive"}));
  const auto& iterations = Member(summary, "iterations").items();
  ASSERT_FALSE(iterations.empty());
  EXPECT_LT(summary.NumberAt("final_worst_percent"),
            iterations.front().NumberAt("worst_percent") / 5.0);
}

// SIGINT between two replays: exit 130, summary.json "stopped" with the iterations so far. The
// signal is sent once iteration 0's progress line is on stderr (polled, generous deadline); the
// campaign has 20 corrections and no stall rule to run, so it cannot end on its own first.
TEST(MultiChannelCampaignCli, SigintStopsBetweenReplaysWithTheDirectoryWritten) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_stop");
  const std::string reference =
      WriteReference(tmp + "/reference.csv", {"front.displacement", "rear.displacement"});
  const std::string settings =
      WriteText(tmp + "/settings.yaml",
                "identification:\n  duration_s: 10\ncorrection:\n  max_iterations: 20\n"
                "  tolerance_percent: 0\n  stall_threshold: 0\n");
  const std::string dir = tmp + "/campaign";
  rigloop::testing::ChildProcess child(
      {RigloopExecutable(), "campaign", "--rig", SourcePath(kRig), "--reference", reference,
       "--config", settings, "--out", dir},
      "mc_cli_stop");
  ASSERT_TRUE(rigloop::testing::WaitForStderr(child, "campaign: iteration 0:",
                                              std::chrono::seconds(240)))
      << child.Stderr();
  child.Signal(SIGINT);
  ASSERT_EQ(child.Wait(std::chrono::seconds(240)), 130) << child.Stderr();
  const services::io::JsonValue summary = Summary(dir);
  EXPECT_EQ(summary.TextAt("status"), "stopped");
  EXPECT_NE(summary.TextAt("message").find("stopped by a signal"), std::string::npos);
  const std::size_t done = Member(summary, "iterations").items().size();
  EXPECT_GE(done, 1u);
  EXPECT_LT(done, 21u);
  // Every iteration summary.json lists is on disk, and the best drive so far is kept.
  for (std::size_t i = 0; i < done; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "%03zu", i);
    EXPECT_TRUE(fs::exists(dir + "/iterations/" + stem + "_drive.csv")) << i;
  }
  EXPECT_TRUE(fs::exists(dir + "/drive_final.drv"));
}

// SIGINT in the identification fit of a fresh campaign (sent once the identification run's
// progress line is on stderr; the ssest fit, subspace then PEM per order, takes seconds): nothing
// can be resumed yet, so what the campaign prints to continue is `--resume DIR --reference FILE`
// (which plays the identification run again) and it names no drive_final.csv, which was never
// written; that command then runs the campaign to its end. Had the fit ended before the signal
// (a session state on disk), `--resume DIR` alone is what it must say, and the test skips.
TEST(MultiChannelCampaignCli, SigintInTheIdentificationFitSaysWhatToRunToContinue) {
  const std::string tmp = rigloop::testing::TempDir("mc_cli_fit_stop");
  const std::string reference =
      WriteReference(tmp + "/reference.csv", {"front.displacement", "rear.displacement"});
  const std::string settings =
      WriteText(tmp + "/settings.yaml",
                "method: ssest\nidentification:\n  duration_s: 10\ncorrection:\n"
                "  max_iterations: 1\n");
  const std::string dir = tmp + "/campaign";
  std::string out, err;
  {
    rigloop::testing::ChildProcess child(
        {RigloopExecutable(), "campaign", "--rig", SourcePath(kRig), "--reference", reference,
         "--config", settings, "--out", dir},
        "mc_cli_fit_stop");
    ASSERT_TRUE(rigloop::testing::WaitForStderr(child, "identification run played",
                                                std::chrono::seconds(240)))
        << child.Stderr();
    child.Signal(SIGINT);
    ASSERT_EQ(child.Wait(std::chrono::seconds(240)), 130) << child.Stderr();
    out = child.Stdout();
    err = child.Stderr();
  }
  const std::string message = Summary(dir).TextAt("message");
  // Only files that exist are named, on stdout and in the summary.
  EXPECT_EQ(out.find("drive_final") == std::string::npos, !fs::exists(dir + "/drive_final.csv"))
      << out;
  if (!fs::exists(dir + "/drive_final.csv")) {
    EXPECT_EQ(message.find("kept in drive_final"), std::string::npos) << message;
  }
  if (fs::exists(dir + "/session_state.txt")) {
    // A machine so loaded that the signal came after the fit: the other stop point's message is
    // checked, and the test says it did not reach the fit (a skip, not a pass).
    EXPECT_NE(message.find("continue with rigloop campaign --resume " + dir), std::string::npos)
        << message;
    fs::remove_all(tmp);
    GTEST_SKIP() << "the fit ended before the signal: the stop was not in the fit (" << message
                 << ")";
  }
  EXPECT_FALSE(fs::exists(dir + "/model.json"));
  const std::string command = "rigloop campaign --resume " + dir + " --reference " + reference;
  EXPECT_NE(message.find("nothing was recorded to resume from"), std::string::npos) << message;
  EXPECT_NE(message.find(command), std::string::npos) << message;
  EXPECT_NE(err.find(command), std::string::npos) << err;
  // What it says to run continues the campaign (from the identification run) to its end.
  const auto again =
      RunProcess({RigloopExecutable(), "campaign", "--resume", dir, "--reference", reference},
                 std::chrono::seconds(600));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(fs::exists(dir + "/drive_final.csv"));
  EXPECT_EQ(Summary(dir).Find("iterations")->items().size(), 2u);
  fs::remove_all(tmp);
}

TEST(MultiChannelCampaignCli, HelpNamesTheRoadSimulatorsSettingsAndMethods) {
  const auto help = RunProcess({RigloopExecutable(), "campaign", "--help"});
  ASSERT_EQ(help.exit_code, 0);
  for (const char* text : {"multi_axis_default.yaml", "two_post_halfcar.yaml", "ss, ssest",
                           "one named column per controlled channel"}) {
    EXPECT_NE(help.out.find(text), std::string::npos) << text << "\n" << help.out;
  }
}

}  // namespace
}  // namespace rigloop
