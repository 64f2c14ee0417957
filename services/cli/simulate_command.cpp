// `rigloop simulate`: plays a drive file on the simulated rig of a rig config and writes the
// response.
//   rigloop simulate --rig FILE.yaml --drive FILE.csv [--rate HZ] [--seed N] [--all-states]
//                    --out FILE.csv
// Input: a CSV with a header row and the columns `t,drive` (s, m) or `drive` alone with --rate.
// Output (atomic): t,drive,displacement,force; with --all-states also spool, pressure_a,
// pressure_b, velocity (1, Pa, Pa, m/s). A drive at a rate other than the config's output rate
// runs the rig at that output rate, with the controller at the nearest integer multiple not
// below the configured controller rate.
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

#include "rig_sim/msp25_rig.hpp"
#include "services/cli/commands.hpp"
#include "services/config/rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"

namespace rigloop::services::cli {
namespace {

struct SimulateOptions {
  std::string rig;
  std::string drive;
  std::string out;
  std::optional<double> rate_hz;
  std::optional<std::uint64_t> seed;
  bool all_states = false;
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

int RunSimulate(const SimulateOptions& o) {
  if (o.rate_hz && !(*o.rate_hz > 0 && std::isfinite(*o.rate_hz))) {
    throw std::invalid_argument("--rate must be a positive number of Hz");
  }
  rig_sim::Msp25Config config = LoadRigConfig(o.rig);
  const DriveFile drive = ReadDriveCsv(o.drive, o.rate_hz);
  if (o.seed) config.seed = *o.seed;
  if (std::abs(drive.sample_rate_hz - config.rates.output_hz) > 1e-9 * config.rates.output_hz) {
    const double multiple = std::ceil(config.rates.controller_hz / drive.sample_rate_hz - 1e-9);
    config.rates.output_hz = drive.sample_rate_hz;
    config.rates.controller_hz = std::max(1.0, multiple) * drive.sample_rate_hz;
    std::cerr << "simulate: drive at " << drive.sample_rate_hz << " Hz; controller at "
              << config.rates.controller_hz << " Hz\n";
  }
  rig_sim::Msp25Rig rig(config);
  const rig_sim::Msp25Trace trace = rig.PlayTrace(drive.drive, drive.sample_rate_hz, {});
  std::vector<std::string> names = {"drive", "displacement", "force"};
  std::vector<const Eigen::VectorXd*> columns = {&drive.drive, &trace.response.displacement_m,
                                                 &trace.response.force_n};
  if (o.all_states) {
    names.insert(names.end(), {"spool", "pressure_a", "pressure_b", "velocity"});
    columns.insert(columns.end(), {&trace.spool, &trace.pressure_a_pa, &trace.pressure_b_pa,
                                   &trace.velocity_m_s});
  }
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
  std::cerr << "simulate: " << rig.rig_id() << ", " << drive.drive.size() << " samples"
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
  cmd->add_option("--drive", options->drive, "Drive CSV: columns t,drive (s, m) or drive")
      ->required();
  cmd->add_option("--rate", options->rate_hz, "Drive sample rate in Hz (needed without t)");
  cmd->add_option("--seed", options->seed, "Noise seed (overrides the config's seed)");
  cmd->add_flag("--all-states", options->all_states,
                "Also write spool, pressure_a, pressure_b and velocity");
  cmd->add_option("--out", options->out, "Response CSV, written atomically")->required();
  cmd->callback([options, &context] { context.exit_code = RunSimulate(*options); });
}

}  // namespace rigloop::services::cli
