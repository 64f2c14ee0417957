// Reading and writing the single-signal CSV files of campaigns: references, drives, responses.
// Format: one header row, a first column `t` in seconds (uniform sampling from any start), then
// value columns in SI units (a reference has exactly one, e.g. `reference`, in metres).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace rigloop::services {

struct SignalCsv {
  double sample_rate_hz = 0.0;
  double start_s = 0.0;
  std::string column;       // the value column's name
  Eigen::VectorXd values;
};

// Reads a reference CSV. `expected_rate_hz` > 0 requires that rate (to 1e-6 relative).
// @throws std::invalid_argument with a one-line message naming the file and what is wrong:
//         missing/unreadable file, no header, first column not `t`, not exactly two columns,
//         a non-numeric, NaN or inf cell (with its line), fewer than 2 rows, non-uniform or
//         non-increasing t, or the wrong rate.
SignalCsv ReadReferenceCsv(const std::string& path, double expected_rate_hz = 0.0);

// Writes `t,<names...>` rows atomically (t = start_s + i / rate); columns must have equal length.
// Values are written with 12 significant digits, t with 10 decimals.
// @throws std::invalid_argument for mismatched columns; std::runtime_error if it cannot write.
void WriteSignalCsv(const std::string& path, double sample_rate_hz,
                    const std::vector<std::string>& names,
                    const std::vector<const Eigen::VectorXd*>& columns, double start_s = 0.0);

}  // namespace rigloop::services
