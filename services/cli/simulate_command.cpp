// `rigloop simulate`: plays a drive file on the simulated rig of a rig config and writes the
// response.
//   rigloop simulate --rig FILE.yaml --drive FILE.csv [--rate HZ] [--seed N] [--all-states]
//                    --out FILE.csv
// Input: a CSV with a header row and the columns `t,drive` (s, m) or `drive` alone with --rate.
// Output (atomic): t,drive,displacement,force; with --all-states also spool, pressure_a,
// pressure_b, velocity (1, Pa, Pa, m/s). A drive at a rate other than the config's output rate
// runs the rig at that output rate, with the controller at the nearest integer multiple not
// below the configured controller rate.
#include <cerrno>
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

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// Reads `t,drive` or `drive` (with rate_hz). Every error is one line naming the file and line.
DriveFile ReadDriveCsv(const std::string& path, std::optional<double> rate_hz) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot read the drive file");
  auto fail = [&path](long line, const std::string& what) {
    throw std::invalid_argument(path + ":" + std::to_string(line) + ": " + what);
  };
  std::string text;
  long line_no = 0;
  std::vector<std::string> header;
  while (std::getline(in, text)) {
    ++line_no;
    if (!Trim(text).empty()) {
      header = SplitCsv(text);
      break;
    }
  }
  if (header.empty()) throw std::invalid_argument(path + ": empty file (expected a header row)");
  int t_col = -1, drive_col = -1;
  for (int i = 0; i < static_cast<int>(header.size()); ++i) {
    if (header[i] == "t") {
      t_col = i;
    } else if (header[i] == "drive") {
      drive_col = i;
    } else {
      fail(line_no, "unexpected column '" + header[i] + "' (expected t,drive or drive)");
    }
  }
  if (drive_col < 0) fail(line_no, "no 'drive' column in the header");
  if (t_col < 0 && !rate_hz) fail(line_no, "no 't' column: give the sample rate with --rate");

  std::vector<double> t, drive;
  while (std::getline(in, text)) {
    ++line_no;
    if (Trim(text).empty()) continue;
    const std::vector<std::string> cells = SplitCsv(text);
    if (cells.size() != header.size()) {
      fail(line_no, "expected " + std::to_string(header.size()) + " fields, found " +
                        std::to_string(cells.size()));
    }
    double values[2] = {0.0, 0.0};
    for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
      const std::string& cell = cells[i];
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size() || errno == ERANGE) {
        fail(line_no, "column '" + header[i] + "': '" + cell + "' is not a number");
      }
      if (!std::isfinite(v)) fail(line_no, "column '" + header[i] + "': NaN or inf");
      values[i == t_col ? 0 : 1] = v;
    }
    if (t_col >= 0) {
      if (!t.empty() && !(values[0] > t.back())) {
        fail(line_no, "t is not increasing (" + cells[t_col] + " after " +
                          std::to_string(t.back()) + ")");
      }
      t.push_back(values[0]);
    }
    drive.push_back(values[1]);
  }
  if (drive.empty()) throw std::invalid_argument(path + ": no data rows");

  DriveFile out;
  out.drive = Eigen::Map<const Eigen::VectorXd>(drive.data(), static_cast<Eigen::Index>(drive.size()));
  if (t_col >= 0 && t.size() >= 2) {
    const double step = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
    for (std::size_t k = 1; k < t.size(); ++k) {
      if (std::abs(t[k] - t[k - 1] - step) > 1e-3 * step + 1e-9) {
        throw std::invalid_argument(path + ": t is not uniformly sampled near t = " +
                                    std::to_string(t[k]) + " s");
      }
    }
    out.sample_rate_hz = 1.0 / step;
    if (rate_hz && std::abs(*rate_hz - out.sample_rate_hz) > 1e-6 * *rate_hz) {
      throw std::invalid_argument(path + ": t gives " + std::to_string(out.sample_rate_hz) +
                                  " Hz but --rate is " + std::to_string(*rate_hz) + " Hz");
    }
  } else if (rate_hz) {
    out.sample_rate_hz = *rate_hz;
  } else {
    throw std::invalid_argument(path + ": one sample and no --rate: the sample rate is unknown");
  }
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
