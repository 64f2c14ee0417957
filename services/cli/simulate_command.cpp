// `rigloop simulate`: plays a drive file on the simulated rig of a rig config and writes the
// response.
//   rigloop simulate --rig FILE.yaml --drive FILE.csv|FILE.drv [--drive-channel C] [--units U]
//                    [--rate HZ] [--resample] [--seed N] [--all-states] --out FILE.csv|FILE.rsp
// Input: a CSV with a header row and the columns `t,drive` (s, m) or `drive` alone with --rate;
// or an RPC III drive file (one channel, or --drive-channel; its length unit converted to m).
// Output (atomic): t,drive,displacement,force; with --all-states also spool, pressure_a,
// pressure_b, velocity (1, Pa, Pa, m/s). As RPC III (by OUT's extension) the same channels with
// lengths in mm, TIME_TYPE RESPONSE. The drive passes the one drive check (core::CheckDrive:
// from rest, at the rig's rate, within its limits) before anything is played; a refusal is one
// line and exit 2, and no output is written. A drive at another rate than the rig's is refused
// unless --resample is given; then it is resampled linearly to the rig's rate, and that
// resampled drive is what is checked, played and written.
// A road simulator (a rig YAML with model: two_post_halfcar or four_poster, docs/rig_sim.md
// "Multi-axis rigs") takes one column per drive channel, named as the channel ("front.drive",
// "rear.drive"; RPC III: those channel names, lengths converted to m), every one required, and
// writes t, the drives and every response channel by its name (RPC III: m as mm). --resample,
// --rate, --units, --seed as for the MSP25.
// The result line ("simulate: RIG, N samples[, END STOP HIT] -> OUT") goes to stdout, as every
// command's results do; a resampling note is a log line on stderr (--log-level).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/logger.h>

#include "core/drive_check.hpp"
#include "core/resample.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/simulate.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/logging.hpp"
#include "services/io/csv.hpp"
#include "services/io/g12_text.hpp"
#include "services/io/output_path.hpp"
#include "services/io/time_history.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace {

struct SimulateOptions {
  std::string rig;
  std::string drive;
  std::string out;
  std::optional<double> rate_hz;
  std::optional<std::uint64_t> seed;
  bool resample = false;
  bool all_states = false;
  std::string drive_channel;
  std::string units;
  std::string format = "auto";      // of --drive
  std::string out_format = "auto";  // of --out
};

struct DriveFile {
  Eigen::VectorXd drive;
  double sample_rate_hz = 0.0;
};

// The file line of data row `row` (0-based): the header is the first non-blank line and blank
// lines are skipped, as services/io/csv does.
long LineOfDataRow(const std::string& path, Eigen::Index row) {
  std::ifstream in(path);
  std::string text;
  long line = 0;
  Eigen::Index seen = -1;  // -1: the header
  while (std::getline(in, text)) {
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (seen++ == row) return line;
  }
  return line;
}

// Reads `t,drive` or `drive` (with rate_hz) through services/io/csv, which reports malformed
// cells, ragged rows and empty files with their line; the t checks here name the line too.
DriveFile ReadDriveCsv(const std::string& path, std::optional<double> rate_hz) {
  const io::CsvTable table = io::ReadCsv(path);
  for (const std::string& name : table.columns) {
    if (name != "t" && name != "drive") {
      throw std::invalid_argument(path + ":" + std::to_string(LineOfDataRow(path, -1)) +
                                  ": unexpected column '" + name +
                                  "' (expected t,drive or drive)");
    }
  }
  DriveFile out;
  out.drive = table.Column("drive");
  const bool has_t = table.HasColumn("t");
  if (!has_t && !rate_hz) {
    throw std::invalid_argument(path + ": no 't' column: give the sample rate with --rate");
  }
  if (has_t) {
    const Eigen::VectorXd t = table.Column("t");
    for (Eigen::Index k = 1; k < t.size(); ++k) {
      if (!(t[k] > t[k - 1])) {
        std::ostringstream msg;
        msg << path << ":" << LineOfDataRow(path, k) << ": t is not increasing (" << t[k]
            << " after " << t[k - 1] << ")";
        throw std::invalid_argument(msg.str());
      }
    }
    if (t.size() >= 2) {
      const double step = (t[t.size() - 1] - t[0]) / static_cast<double>(t.size() - 1);
      for (Eigen::Index k = 1; k < t.size(); ++k) {
        if (std::abs(t[k] - t[k - 1] - step) > 1e-3 * step + 1e-9) {
          throw std::invalid_argument(path + ":" + std::to_string(LineOfDataRow(path, k)) +
                                      ": t is not uniformly sampled");
        }
      }
      out.sample_rate_hz = 1.0 / step;
      if (rate_hz && std::abs(*rate_hz - out.sample_rate_hz) > 1e-6 * *rate_hz) {
        throw std::invalid_argument(path + ": t gives " + std::to_string(out.sample_rate_hz) +
                                    " Hz but --rate is " + std::to_string(*rate_hz) + " Hz");
      }
      return out;
    }
  }
  if (!rate_hz) {
    throw std::invalid_argument(path + ": one sample and no --rate: the sample rate is unknown");
  }
  out.sample_rate_hz = *rate_hz;
  return out;
}

// An RPC III drive file: the channel asked for (or the only one), converted to metres from the
// length unit it names (or --units), at 1 / DELTA_T.
DriveFile ReadDriveRpc3(const SimulateOptions& o) {
  const io::TimeHistory h = io::ReadTimeHistory(o.drive, io::TimeHistoryFormat::kRpc3);
  Eigen::Index channel = 0;
  if (!o.drive_channel.empty()) {
    channel = h.Channel(o.drive_channel);
  } else if (h.channels() != 1) {
    throw std::invalid_argument(o.drive + ": the file has " + std::to_string(h.channels()) +
                                " channels (" + h.ChannelList() +
                                "); name the drive with --drive-channel NAME|N");
  }
  const std::string unit = o.units.empty() ? h.units[static_cast<std::size_t>(channel)] : o.units;
  double metres_per_unit = 1.0;
  try {
    metres_per_unit = io::MetresPerLengthUnit(unit);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(o.drive + ": channel '" + h.names[static_cast<std::size_t>(channel)] +
                                "' is in '" + unit +
                                "', not a length unit (m, mm, cm, um, in, ft); give --units");
  }
  if (o.rate_hz && !core::SameSampleRate(*o.rate_hz, h.sample_rate_hz)) {
    throw std::invalid_argument(o.drive + ": DELTA_T gives " + std::to_string(h.sample_rate_hz) +
                                " Hz but --rate is " + std::to_string(*o.rate_hz) + " Hz");
  }
  return {h.values.col(channel) * metres_per_unit, h.sample_rate_hz};
}

}  // namespace

SimulatedDrive SimulateDrive(const rig_sim::Msp25Config& config, Eigen::VectorXd drive_m,
                             double sample_rate_hz, bool resample) {
  SimulatedDrive out;
  out.sample_rate_hz = config.rates.output_hz;
  if (resample && !core::SameSampleRate(sample_rate_hz, out.sample_rate_hz) &&
      drive_m.allFinite() && sample_rate_hz > 0 && std::isfinite(sample_rate_hz)) {
    drive_m = core::ResampleLinear(drive_m, sample_rate_hz, out.sample_rate_hz);
    sample_rate_hz = out.sample_rate_hz;
    out.resampled = true;
  }
  const core::DriveVerdict verdict =
      core::CheckDrive(drive_m, sample_rate_hz, out.sample_rate_hz, config.limits);
  if (!verdict.accepted) {
    throw std::invalid_argument(
        "drive refused: " + verdict.message +
        (verdict.quantity == core::DriveQuantity::kSampleRate ? " (or give --resample)" : ""));
  }
  rig_sim::Msp25Rig rig(config);
  out.trace = rig.PlayTrace(drive_m, sample_rate_hz, {});
  out.drive_m = std::move(drive_m);
  return out;
}

namespace {

// `rigloop simulate` on a road simulator: every drive channel by name, every response channel out.
int RunSimulateRoad(const SimulateOptions& o, rig_sim::RoadSimulatorConfig config) {
  if (o.all_states || !o.drive_channel.empty()) {
    throw std::invalid_argument(
        "--all-states and --drive-channel are for the MSP25 rig; a road simulator reads every "
        "drive channel by name and writes every response channel");
  }
  if (!o.units.empty()) (void)io::MetresPerLengthUnit(o.units);  // a bad --units, up front
  if (o.seed) config.actuator.seed = *o.seed;
  rig_sim::RoadSimulatorRig rig(config);
  const io::TimeHistoryFormat in_format =
      io::ResolveFormat(io::TimeHistoryFormatFromString(o.format), o.drive);
  const io::TimeHistory file = io::ReadTimeHistory(o.drive, in_format, o.rate_hz.has_value());
  double rate = file.sample_rate_hz;
  if (o.rate_hz) {
    if (rate > 0 && !core::SameSampleRate(*o.rate_hz, rate)) {
      std::ostringstream msg;
      msg << o.drive << ": the file gives " << rate << " Hz but --rate is " << *o.rate_hz << " Hz";
      throw std::invalid_argument(msg.str());
    }
    rate = *o.rate_hz;
  }
  if (!(rate > 0)) {
    throw std::invalid_argument(o.drive + ": no 't' column: give the sample rate with --rate");
  }
  const auto& channels = rig.drive_channels();
  for (const std::string& name : file.names) {
    const bool known = std::any_of(channels.begin(), channels.end(),
                                   [&](const rig_sim::DriveChannel& c) { return c.name == name; });
    if (!known) {
      std::string expected;
      for (const auto& c : channels) expected += (expected.empty() ? "" : ",") + c.name;
      throw std::invalid_argument(o.drive + ": unexpected column '" + name + "' (" + config.rig_id +
                                  " takes " + expected + ")");
    }
  }
  Eigen::MatrixXd drives(file.samples(), static_cast<Eigen::Index>(channels.size()));
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const auto it = std::find(file.names.begin(), file.names.end(), channels[c].name);
    if (it == file.names.end()) {
      throw std::invalid_argument(o.drive + ": no column '" + channels[c].name +
                                  "' (every drive channel of " + config.rig_id + " is needed)");
    }
    const std::size_t k = static_cast<std::size_t>(it - file.names.begin());
    double metres_per_unit = 1.0;
    const std::string unit = !o.units.empty() ? o.units : file.units[k];
    if (!unit.empty()) {
      try {
        metres_per_unit = io::MetresPerLengthUnit(unit);
      } catch (const std::invalid_argument&) {
        throw std::invalid_argument(o.drive + ": channel '" + channels[c].name + "' is in '" +
                                    unit +
                                    "', not a length unit (m, mm, cm, um, in, ft); give --units");
      }
    }
    drives.col(static_cast<Eigen::Index>(c)) =
        file.values.col(static_cast<Eigen::Index>(k)) * metres_per_unit;
  }
  bool resampled = false;
  if (o.resample && !core::SameSampleRate(rate, rig.sample_rate_hz())) {
    Eigen::MatrixXd at_rig;
    for (Eigen::Index c = 0; c < drives.cols(); ++c) {
      const Eigen::VectorXd column =
          core::ResampleLinear(drives.col(c), rate, rig.sample_rate_hz());
      if (c == 0) at_rig.resize(column.size(), drives.cols());
      at_rig.col(c) = column;
    }
    drives = std::move(at_rig);
    rate = rig.sample_rate_hz();
    resampled = true;
  }
  rig_sim::MultiChannelResponse response;
  try {
    response = rig.Play(drives, rate, {});
  } catch (const std::invalid_argument& e) {
    const bool rate_refused = !core::SameSampleRate(rate, rig.sample_rate_hz());
    throw std::invalid_argument(o.drive + ": " + e.what() +
                                (rate_refused ? " (or give --resample)" : ""));
  }
  if (resampled) {
    Logger("simulate")->info("drives resampled from {} Hz to {} Hz ({} samples)",
                             file.sample_rate_hz, rate, drives.rows());
  }
  io::TimeHistory out;
  out.sample_rate_hz = rate;
  const bool rpc3_out = io::ResolveFormat(io::TimeHistoryFormatFromString(o.out_format), o.out) ==
                        io::TimeHistoryFormat::kRpc3;
  out.values.resize(drives.rows(), drives.cols() + response.samples.cols());
  for (std::size_t c = 0; c < channels.size(); ++c) {
    out.names.push_back(channels[c].name);
    out.units.push_back(rpc3_out ? "mm" : "");
    out.values.col(static_cast<Eigen::Index>(c)) =
        drives.col(static_cast<Eigen::Index>(c)) * (rpc3_out ? 1e3 : 1.0);
  }
  const auto& responses = rig.response_channels();
  for (std::size_t c = 0; c < responses.size(); ++c) {
    const bool length = responses[c].quantity == rig_sim::ChannelQuantity::kDisplacement;
    out.names.push_back(responses[c].name);
    out.units.push_back(rpc3_out ? (length ? "mm" : rig_sim::UnitOf(responses[c].quantity)) : "");
    out.values.col(drives.cols() + static_cast<Eigen::Index>(c)) =
        response.samples.col(static_cast<Eigen::Index>(c)) * (rpc3_out && length ? 1e3 : 1.0);
  }
  io::TimeHistoryWriteOptions write;
  write.format = rpc3_out ? io::TimeHistoryFormat::kRpc3 : io::TimeHistoryFormat::kCsv;
  io::WriteTimeHistory(o.out, out, write);
  std::cout << "simulate: " << config.rig_id << ", " << drives.rows() << " samples x "
            << drives.cols() << " drive channels"
            << (response.stroke_limit_hit ? ", END STOP HIT" : "")
            << (response.valve_saturated ? ", VALVE SATURATED" : "") << " -> " << o.out << "\n";
  return 0;
}

int RunSimulate(const SimulateOptions& o) {
  ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
  if (o.rate_hz && !(*o.rate_hz > 0 && std::isfinite(*o.rate_hz))) {
    throw std::invalid_argument("--rate must be a positive number of Hz");
  }
  io::RequireWritableFile("--out", o.out);  // before the drive is read or played
  auto rig = LoadSimulatedRigConfig(o.rig);
  if (auto* road = std::get_if<rig_sim::RoadSimulatorConfig>(&rig)) {
    return RunSimulateRoad(o, std::move(*road));
  }
  rig_sim::Msp25Config config = std::get<rig_sim::Msp25Config>(std::move(rig));
  if (!o.units.empty()) (void)io::MetresPerLengthUnit(o.units);  // a bad --units, up front
  const bool rpc3_in = io::ResolveFormat(io::TimeHistoryFormatFromString(o.format), o.drive) ==
                       io::TimeHistoryFormat::kRpc3;
  if (!rpc3_in && (!o.drive_channel.empty() || !o.units.empty())) {
    throw std::invalid_argument("--drive-channel and --units are for RPC III drive files");
  }
  DriveFile drive = rpc3_in ? ReadDriveRpc3(o) : ReadDriveCsv(o.drive, o.rate_hz);
  if (o.seed) config.seed = *o.seed;
  SimulatedDrive played;
  try {
    played = SimulateDrive(config, std::move(drive.drive), drive.sample_rate_hz, o.resample);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(o.drive + ": " + e.what());
  }
  if (played.resampled) {
    Logger("simulate")->info("drive resampled from {} Hz to {} Hz ({} samples)",
                             drive.sample_rate_hz, played.sample_rate_hz, played.drive_m.size());
  }
  const rig_sim::Msp25Trace& trace = played.trace;
  drive.drive = played.drive_m;
  drive.sample_rate_hz = played.sample_rate_hz;
  std::vector<std::string> names = {"drive", "displacement", "force"};
  std::vector<const Eigen::VectorXd*> columns = {&drive.drive, &trace.response.displacement_m,
                                                 &trace.response.force_n};
  if (o.all_states) {
    names.insert(names.end(), {"spool", "pressure_a", "pressure_b", "velocity"});
    columns.insert(columns.end(), {&trace.spool, &trace.pressure_a_pa, &trace.pressure_b_pa,
                                   &trace.velocity_m_s});
  }
  if (io::ResolveFormat(io::TimeHistoryFormatFromString(o.out_format), o.out) ==
      io::TimeHistoryFormat::kRpc3) {
    // A response file as a rig controller records one: lengths in mm, TIME_TYPE RESPONSE.
    const std::vector<std::pair<std::string, double>> units = {
        {"mm", 1e3}, {"mm", 1e3}, {"N", 1.0}, {"1", 1.0}, {"Pa", 1.0}, {"Pa", 1.0}, {"m/s", 1.0}};
    io::TimeHistory response;
    response.sample_rate_hz = drive.sample_rate_hz;
    response.names = names;
    response.values.resize(drive.drive.size(), static_cast<Eigen::Index>(columns.size()));
    for (std::size_t c = 0; c < columns.size(); ++c) {
      response.units.push_back(units[c].first);
      response.values.col(static_cast<Eigen::Index>(c)) = *columns[c] * units[c].second;
    }
    io::TimeHistoryWriteOptions as_rpc3;
    as_rpc3.format = io::TimeHistoryFormat::kRpc3;
    io::WriteTimeHistory(o.out, response, as_rpc3);
  } else {
    io::WriteFileAtomically(o.out, [&](std::ostream& out) {
      out << "t";
      for (const std::string& name : names) out << "," << name;
      out << "\n";
      // Every number as the stream's precision 12 wrote it (%.12g, io::WriteG12) without the
      // stream's formatting per number, straight into a buffer that goes to the stream in
      // pieces of about 64 KiB: a write per row cost about 160 instructions (docs/performance.md,
      // "Issue 17, fifth pass"). The buffer holds a piece and one more row of the longest text.
      constexpr std::ptrdiff_t kPiece = 1 << 16;
      std::vector<char> buffer(kPiece + (columns.size() + 1) * (io::kG12MaxChars + 1));
      char* const first = buffer.data();
      char* const last = first + buffer.size();
      char* at = first;
      for (Eigen::Index i = 0; i < drive.drive.size(); ++i) {
        at = io::WriteG12(at, last, static_cast<double>(i) / drive.sample_rate_hz);
        for (const Eigen::VectorXd* column : columns) {
          *at++ = ',';
          at = io::WriteG12(at, last, (*column)[i]);
        }
        *at++ = '\n';
        if (at - first >= kPiece) {
          out.write(first, at - first);
          at = first;
        }
      }
      out.write(first, at - first);
    });
  }
  std::cout << "simulate: " << config.rig_id << ", " << drive.drive.size() << " samples"
            << (trace.response.stroke_limit_hit ? ", END STOP HIT" : "")
            << (trace.response.valve_saturated ? ", VALVE SATURATED" : "") << " -> " << o.out
            << "\n";
  return 0;
}

}  // namespace

void RegisterSimulateCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* cmd = root.add_subcommand("simulate", "Play a drive file on a simulated rig");
  cmd->add_option("--rig", options->rig,
                  "Rig config (config/rigs/*.yaml): an MSP25, or a road simulator "
                  "(two_post_halfcar.yaml, four_poster.yaml: one drive column per actuator, "
                  "named as its channel, e.g. front.drive)")
      ->required();
  cmd->add_option("--drive", options->drive,
                  "Drive: CSV with columns t,drive (s, m) or drive; or RPC III (.drv .rsp .tim "
                  ".rpc, the channel in the length unit it names)")
      ->required();
  cmd->add_option("--format", options->format, "format of --drive: auto (by extension), csv, rpc3")
      ->capture_default_str();
  cmd->add_option("--out-format", options->out_format,
                  "format of --out: auto (by extension), csv, rpc3")
      ->capture_default_str();
  cmd->add_option("--drive-channel", options->drive_channel,
                  "RPC III drive: the channel by name or 1-based number (needed when several)");
  cmd->add_option("--units", options->units,
                  "RPC III drive: the length unit of its values when the file names none or "
                  "another (m, mm, cm, um, in, ft)");
  cmd->add_option("--rate", options->rate_hz, "Drive sample rate in Hz (needed without t)");
  cmd->add_option("--seed", options->seed, "Noise seed (overrides the config's seed)")
      ->check(SeedValidator());
  cmd->add_flag("--resample", options->resample,
                "Resample a drive at another rate linearly to the rig's rate (the resampled "
                "drive is checked, played and written); without it such a drive is refused");
  cmd->add_flag("--all-states", options->all_states,
                "Also write spool, pressure_a, pressure_b and velocity");
  cmd->add_option("--out", options->out, "Response: CSV, or RPC III by extension (.rsp: lengths in mm), written atomically")->required();
  cmd->callback([options, &context] { context.exit_code = RunSimulate(*options); });
}

}  // namespace rigloop::services::cli
