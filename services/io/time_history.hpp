// Time histories in either of the formats a test lab uses: CSV (a header row, an optional `t`
// column in seconds, one column per channel) and RPC III (services/io/rpc3.hpp). The format is
// chosen by the file's extension (.rsp .drv .tim .rpc: RPC III, anything else: CSV) unless the
// caller names it (--format). Every command that reads or writes a record goes through here.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "services/io/rpc3.hpp"

namespace rigloop::services::io {

enum class TimeHistoryFormat { kAuto, kCsv, kRpc3 };
// "auto", "csv" or "rpc3". @throws std::invalid_argument naming `text` otherwise.
TimeHistoryFormat TimeHistoryFormatFromString(std::string_view text);
// kAuto resolved by `path`'s extension.
TimeHistoryFormat ResolveFormat(TimeHistoryFormat format, std::string_view path);

struct TimeHistory {
  std::string source;            // file name, for messages
  double sample_rate_hz = 0.0;   // 0: the file does not say (a CSV without `t`)
  double start_s = 0.0;          // the first `t` of a CSV; 0 for RPC III
  std::vector<std::string> names;  // per channel: CSV header, RPC III DESC (or CHAN_n)
  std::vector<std::string> units;  // per channel: RPC III UNITS; "" for CSV (SI assumed)
  Eigen::MatrixXd values;          // samples x channels, every value finite
  // RPC III header records as read (kept when written back as RPC III).
  std::vector<std::pair<std::string, std::string>> rpc3_records;

  Eigen::Index samples() const { return values.rows(); }
  Eigen::Index channels() const { return values.cols(); }
  // The channel named `name_or_number` (its name, or its 1-based number when no channel has
  // that name). @throws std::invalid_argument "SOURCE: no channel 'x' (channels: 1 a, 2 b)".
  Eigen::Index Channel(std::string_view name_or_number) const;
  // "1 Fz [N], 2 z [mm]": for messages and the convert command's report.
  std::string ChannelList() const;
};

// Reads a CSV (io::ReadCsv; a `t` column gives the rate and must be uniform to 1e-6 relative,
// and is not a channel) or an RPC III file (io::ReadRpc3; the rate is 1 / DELTA_T). With
// `rate_given` (the caller has the rate from elsewhere, e.g. --ts) a CSV's `t` is not checked.
// @throws std::invalid_argument with the parser's one-line message naming the file.
TimeHistory ReadTimeHistory(const std::string& path,
                            TimeHistoryFormat format = TimeHistoryFormat::kAuto,
                            bool rate_given = false);

struct TimeHistoryWriteOptions {
  TimeHistoryFormat format = TimeHistoryFormat::kAuto;
  Rpc3WriteOptions rpc3;  // RPC III only
  // CSV only: significant digits of the values (1-17); 17 reads back as the same doubles.
  int csv_digits = 12;
};

// Writes `history` atomically: CSV as `t,<names>` (t = start_s + i / rate, 10 decimals; the
// values at csv_digits significant digits), RPC III with its names as DESC and units as UNITS. Returns the RPC III write report
// (empty for CSV). @throws std::invalid_argument for a missing rate or mismatched names/units.
Rpc3WriteReport WriteTimeHistory(const std::string& path, const TimeHistory& history,
                                 const TimeHistoryWriteOptions& options = {});

// Metres per unit of a length unit as files name it: m, mm, cm, um (µm, micron), in (inch),
// ft. Case-sensitive where SI is ("mm" yes, "MM" no: a file saying MM is ambiguous).
// @throws std::invalid_argument "unknown length unit 'x' (m, mm, cm, um, in, ft)".
double MetresPerLengthUnit(std::string_view unit);

}  // namespace rigloop::services::io
