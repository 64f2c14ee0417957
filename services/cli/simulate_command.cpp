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
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/drive_check.hpp"
#include "core/resample.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/simulate.hpp"
#include "services/config/rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"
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

int RunSimulate(const SimulateOptions& o) {
  ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
  if (o.rate_hz && !(*o.rate_hz > 0 && std::isfinite(*o.rate_hz))) {
    throw std::invalid_argument("--rate must be a positive number of Hz");
  }
  rig_sim::Msp25Config config = LoadRigConfig(o.rig);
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
    std::cerr << "simulate: drive resampled from " << drive.sample_rate_hz << " Hz to "
              << played.sample_rate_hz << " Hz (" << played.drive_m.size() << " samples)\n";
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
      out.precision(12);
      for (Eigen::Index i = 0; i < drive.drive.size(); ++i) {
        out << static_cast<double>(i) / drive.sample_rate_hz;
        for (const Eigen::VectorXd* column : columns) out << "," << (*column)[i];
        out << "\n";
      }
    });
  }
  std::cerr << "simulate: " << config.rig_id << ", " << drive.drive.size() << " samples"
            << (trace.response.stroke_limit_hit ? ", END STOP HIT" : "")
            << (trace.response.valve_saturated ? ", VALVE SATURATED" : "") << " -> " << o.out
            << "\n";
  return 0;
}

}  // namespace

void RegisterSimulateCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* cmd = root.add_subcommand("simulate", "Play a drive file on a simulated rig");
  cmd->add_option("--rig", options->rig, "Rig config (config/rigs/*.yaml)")->required();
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
  cmd->add_option("--seed", options->seed, "Noise seed (overrides the config's seed)");
  cmd->add_flag("--resample", options->resample,
                "Resample a drive at another rate linearly to the rig's rate (the resampled "
                "drive is checked, played and written); without it such a drive is refused");
  cmd->add_flag("--all-states", options->all_states,
                "Also write spool, pressure_a, pressure_b and velocity");
  cmd->add_option("--out", options->out, "Response: CSV, or RPC III by extension (.rsp: lengths in mm), written atomically")->required();
  cmd->callback([options, &context] { context.exit_code = RunSimulate(*options); });
}

}  // namespace rigloop::services::cli
