// Reading and writing the single-signal files of campaigns: references, drives, responses.
// CSV: one header row, a first column `t` in seconds (uniform sampling from any start), then
// value columns in SI units (a reference has exactly one, e.g. `reference`, in metres).
// RPC III (.rsp .drv .tim .rpc): one channel of the file, in the length unit it names.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "services/io/time_history.hpp"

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

struct ReferenceFileOptions {
  io::TimeHistoryFormat format = io::TimeHistoryFormat::kAuto;  // by extension
  // RPC III: the channel to reproduce, by DESC or 1-based number; empty: the file's only channel.
  std::string channel;
  // The length unit of the channel's values when the file's own is missing or wrong ("m", "mm",
  // ...; io::MetresPerLengthUnit). Empty: the file's UNITS; a CSV is in metres.
  std::string units;
};

// A reference in CSV (ReadReferenceCsv) or RPC III: the channel converted to metres from its
// length unit (mm -> x 1e-3), at the file's rate (1 / DELTA_T), checked against
// `expected_rate_hz` like a CSV's.
// @throws std::invalid_argument "reference FILE: ..." for ReadReferenceCsv's problems, the RPC III
//         reader's, several channels and none named, a channel not there (listing them), a unit
//         that is not a length (unless options.units says which), or the wrong rate.
SignalCsv ReadReferenceFile(const std::string& path, double expected_rate_hz = 0.0,
                            const ReferenceFileOptions& options = {});

// Writes `t,<names...>` rows atomically (t = start_s + i / rate); columns must have equal length.
// Values are written with 17 significant digits (they read back as the same doubles: a resumed
// campaign fits its model again from identification.csv and must get the same one), t with 10
// decimals.
// @throws std::invalid_argument for mismatched columns; std::runtime_error if it cannot write.
void WriteSignalCsv(const std::string& path, double sample_rate_hz,
                    const std::vector<std::string>& names,
                    const std::vector<const Eigen::VectorXd*>& columns, double start_s = 0.0);

}  // namespace rigloop::services
