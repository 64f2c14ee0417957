// RPC III references and drive files in campaigns (issue "Real rigs"): ReadReferenceFile picks
// the channel and converts its length unit to metres; a campaign on the bundled reference given
// as an RPC III file in mm runs the same iterations as on the CSV; drive_final.drv holds the
// final drive; `rigloop convert` round-trips CSV and RPC III.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/campaign/reference_csv.hpp"
#include "services/io/rpc3.hpp"
#include "services/io/time_history.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::RigloopExecutable;
using rigloop::testing::ReadText;
using rigloop::testing::RunProcess;

std::vector<double> IterationErrors(const std::string& summary_json) {
  std::vector<double> out;
  const std::regex number("\"rel_rms_error_percent\": ([-0-9.eE+]+)");
  for (auto it = std::sregex_iterator(summary_json.begin(), summary_json.end(), number);
       it != std::sregex_iterator(); ++it) {
    out.push_back(std::stod((*it)[1]));
  }
  return out;
}

// The bundled 60 s reference as an RPC III file: in mm, with a force channel first.
std::string BundledAsRpc3(const std::string& dir, io::Rpc3DataType type) {
  const SignalCsv csv =
      ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"));
  io::TimeHistory h;
  h.sample_rate_hz = csv.sample_rate_hz;
  h.names = {"Fz", "z_ref"};
  h.units = {"N", "mm"};
  h.values.resize(csv.values.size(), 2);
  h.values.col(0) = 1e5 * csv.values;
  h.values.col(1) = 1e3 * csv.values;
  io::TimeHistoryWriteOptions options;
  options.format = io::TimeHistoryFormat::kRpc3;
  options.rpc3.data_type = type;
  const std::string path = dir + "/road.rsp";
  io::WriteTimeHistory(path, h, options);
  return path;
}

TEST(Rpc3Reference, TheChannelIsPickedAndConvertedToMetres) {
  const std::string dir = rigloop::testing::TempDir("rpc3_reference_read");
  const std::string path = BundledAsRpc3(dir, io::Rpc3DataType::kFloatingPoint);
  const SignalCsv csv =
      ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"));
  ReferenceFileOptions by_name;
  by_name.channel = "z_ref";
  const SignalCsv rpc = ReadReferenceFile(path, 1024.0, by_name);
  ASSERT_EQ(rpc.values.size(), csv.values.size());
  EXPECT_LT((rpc.values - csv.values).cwiseAbs().maxCoeff(), 1e-7 * csv.values.cwiseAbs().maxCoeff());
  ReferenceFileOptions by_number;
  by_number.channel = "2";
  EXPECT_EQ(ReadReferenceFile(path, 1024.0, by_number).values, rpc.values);

  const auto error = [&](const ReferenceFileOptions& o, double rate) {
    try {
      ReadReferenceFile(path, rate, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error({}, 1024.0).find("has 2 channels (1 Fz [N], 2 z_ref [mm]); name the one"),
            std::string::npos)
      << error({}, 1024.0);
  ReferenceFileOptions missing;
  missing.channel = "z";
  EXPECT_NE(error(missing, 1024.0).find("no channel 'z'"), std::string::npos);
  ReferenceFileOptions force;
  force.channel = "Fz";
  EXPECT_NE(error(force, 1024.0).find("channel 'Fz' is in 'N', not a length unit"),
            std::string::npos)
      << error(force, 1024.0);
  force.units = "m";  // the user says the values are metres
  EXPECT_EQ(error(force, 1024.0), "");
  EXPECT_NE(error(by_name, 2048.0).find("differs from the rig's 2048 Hz"), std::string::npos);
}

// The same campaign (in-process, same seeds) on the CSV reference and on the RPC III one in mm:
// the same number of iterations and the same errors to 2e-3 relative (the file holds float32:
// the reference moves by up to 6e-8 of its peak, 1.5 nm, which at the 0.19 % floor, about 15 um
// rms error, is 1e-4 of e_rel; the defaults' first correction comes from the nonlinear model,
// whose 10 model iterations keep the one that predicts best, and that carries the rounding
// further: measured 1.5e-3 at iteration 2, 0.098722 against 0.098573 %, 1e-3 before), and
// a drive_final.drv that holds drive_final.csv in mm within half a count.
TEST(Rpc3Reference, ACampaignOnAnRpc3ReferenceInMmRunsTheSameIterations) {
  const std::string dir = rigloop::testing::TempDir("rpc3_reference_campaign");
  const std::string rsp = BundledAsRpc3(dir, io::Rpc3DataType::kFloatingPoint);
  const auto campaign = [&](const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--mode", "in-process",
                                     "--out", out, "--max-iterations", "3"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return RunProcess(argv, std::chrono::seconds(600));
  };
  const auto csv_run = campaign(dir + "/csv", {});
  ASSERT_NE(csv_run.exit_code, 2) << csv_run.err;
  const auto rpc_run = campaign(dir + "/rpc", {"--reference", rsp, "--reference-channel", "z_ref"});
  ASSERT_EQ(rpc_run.exit_code, csv_run.exit_code) << rpc_run.err;
  const std::vector<double> a = IterationErrors(ReadText(dir + "/csv/summary.json"));
  const std::vector<double> b = IterationErrors(ReadText(dir + "/rpc/summary.json"));
  ASSERT_GE(a.size(), 2u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(b[k], a[k], 2e-3 * a[k]) << k;

  const io::Rpc3TimeHistory drv = io::ReadRpc3(dir + "/rpc/drive_final.drv");
  EXPECT_EQ(drv.time_type, "DRIVE");
  ASSERT_EQ(drv.channels.size(), 1u);
  EXPECT_EQ(drv.channels[0].units, "mm");
  const io::TimeHistory final_csv = io::ReadTimeHistory(dir + "/rpc/drive_final.csv");
  ASSERT_EQ(drv.samples(), final_csv.samples());
  EXPECT_DOUBLE_EQ(1.0 / drv.delta_t_s, 1024.0);
  EXPECT_LE((drv.channels[0].values - 1e3 * final_csv.values.col(0)).cwiseAbs().maxCoeff(),
            drv.channels[0].scale / 2 + 1e-9);
}

TEST(ConvertCli, RoundTripsCsvAndRpc3AndPrintsTheChannels) {
  const std::string dir = rigloop::testing::TempDir("convert_cli");
  const std::string rsp = rigloop::testing::DataPath("rpc3/test1.rsp");
  const auto to_csv = RunProcess({RigloopExecutable(), "convert", rsp, dir + "/t.csv"});
  ASSERT_EQ(to_csv.exit_code, 0) << to_csv.err;
  EXPECT_NE(to_csv.out.find("5 channels x 2048 samples at 250 Hz"), std::string::npos) << to_csv.out;
  // A CSV holds SI values: the channel in mm is written in metres.
  EXPECT_NE(to_csv.out.find("5 D_23magLo [m] (converted from mm, x 0.001)"), std::string::npos)
      << to_csv.out;
  const io::TimeHistory csv = io::ReadTimeHistory(dir + "/t.csv");
  const io::Rpc3TimeHistory original = io::ReadRpc3(rsp);
  ASSERT_EQ(csv.channels(), 5);
  EXPECT_LE((csv.values.col(4) - 1e-3 * original.channels[4].values).cwiseAbs().maxCoeff(),
            1e-9 * original.channels[4].values.cwiseAbs().maxCoeff());
  EXPECT_LE((csv.values.col(0) - original.channels[0].values).cwiseAbs().maxCoeff(),
            1e-9 * original.channels[0].values.cwiseAbs().maxCoeff());  // N stays N
  const auto back = RunProcess({RigloopExecutable(), "convert", dir + "/t.csv", dir + "/t.drv",
                                "--channels", "D_23magLo,1", "--units", "mm,N", "--time-type",
                                "DRIVE"});
  ASSERT_EQ(back.exit_code, 0) << back.err;
  EXPECT_NE(back.out.find("max quantisation error"), std::string::npos) << back.out;
  EXPECT_NE(back.out.find("1 D_23magLo [mm] (converted from SI, x 1000)"), std::string::npos)
      << back.out;
  const io::Rpc3TimeHistory converted = io::ReadRpc3(dir + "/t.drv");
  ASSERT_EQ(converted.channels.size(), 2u);
  EXPECT_EQ(converted.channels[0].description, "D_23magLo");
  EXPECT_EQ(converted.channels[0].units, "mm");
  EXPECT_EQ(converted.time_type, "DRIVE");
  // CSV keeps 12 digits; the rewrite quantises again with its own scale.
  EXPECT_LE((converted.channels[0].values - original.channels[4].values).cwiseAbs().maxCoeff(),
            converted.channels[0].scale / 2 + 1e-9);

  // Another quantity, a unit nobody knows, a non-SI unit for a CSV: refused, nothing written.
  const auto mm_to_newton =
      RunProcess({RigloopExecutable(), "convert", rsp, dir + "/x.rsp", "--channels", "D_23magLo",
                  "--units", "N"});
  EXPECT_EQ(mm_to_newton.exit_code, 2);
  EXPECT_NE(mm_to_newton.err.find(
                "channel 'D_23magLo' is in 'mm' (length): cannot convert it to 'N' (force)"),
            std::string::npos)
      << mm_to_newton.err;
  const auto unknown = RunProcess({RigloopExecutable(), "convert", rsp, dir + "/x.rsp",
                                   "--channels", "D_23magLo", "--units", "furlong"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("'furlong' is not a unit rigloop knows"), std::string::npos)
      << unknown.err;
  const auto mm_csv = RunProcess({RigloopExecutable(), "convert", rsp, dir + "/x.csv",
                                  "--channels", "D_23magLo", "--units", "mm"});
  EXPECT_EQ(mm_csv.exit_code, 2);
  EXPECT_NE(mm_csv.err.find("--units mm: a CSV holds SI values (m for length)"), std::string::npos)
      << mm_csv.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.rsp"));
  // A CSV in mm says so with --input-units and is scaled to metres on the way to RPC III in m.
  const auto mm_in = RunProcess({RigloopExecutable(), "convert", dir + "/t.csv", dir + "/m.rsp",
                                 "--channels", "D_23magLo", "--input-units", "mm", "--units", "m",
                                 "--data-type", "float"});
  ASSERT_EQ(mm_in.exit_code, 0) << mm_in.err;
  EXPECT_NEAR(io::ReadRpc3(dir + "/m.rsp").channels[0].values.cwiseAbs().maxCoeff(),
              1e-6 * original.channels[4].values.cwiseAbs().maxCoeff(),
              1e-6 * 1e-6 * original.channels[4].values.cwiseAbs().maxCoeff());

  const auto bad = RunProcess({RigloopExecutable(), "convert", rsp, dir + "/x.csv", "--channels",
                               "nope"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("no channel 'nope' (channels: 1 FDO_54xLoc_sh [N]"), std::string::npos)
      << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.csv"));
}

}  // namespace
}  // namespace rigloop::services
