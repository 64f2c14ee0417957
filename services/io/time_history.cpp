#include "services/io/time_history.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"
#include "services/io/g12_text.hpp"
#include "services/io/units.hpp"

namespace rigloop::services::io {

TimeHistoryFormat TimeHistoryFormatFromString(std::string_view text) {
  if (text == "auto") return TimeHistoryFormat::kAuto;
  if (text == "csv") return TimeHistoryFormat::kCsv;
  if (text == "rpc3") return TimeHistoryFormat::kRpc3;
  throw std::invalid_argument("unknown format '" + std::string(text) + "' (auto, csv or rpc3)");
}

TimeHistoryFormat ResolveFormat(TimeHistoryFormat format, std::string_view path) {
  if (format != TimeHistoryFormat::kAuto) return format;
  return HasRpc3Extension(path) ? TimeHistoryFormat::kRpc3 : TimeHistoryFormat::kCsv;
}

Eigen::Index TimeHistory::Channel(std::string_view name_or_number) const {
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c] == name_or_number) return static_cast<Eigen::Index>(c);
  }
  const std::string text(name_or_number);
  char* end = nullptr;
  const long number = std::strtol(text.c_str(), &end, 10);
  if (!text.empty() && *end == '\0' && number >= 1 && number <= channels()) return number - 1;
  throw std::invalid_argument(source + ": no channel '" + text + "' (channels: " + ChannelList() +
                              ")");
}

std::string TimeHistory::ChannelList() const {
  std::string list;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (!list.empty()) list += ", ";
    list += std::to_string(c + 1) + " " + names[c];
    if (c < units.size() && !units[c].empty()) list += " [" + units[c] + "]";
  }
  return list;
}

namespace {

TimeHistory FromCsv(const std::string& path, bool rate_given) {
  CsvTable table = ReadCsv(path);
  TimeHistory h;
  h.source = path;
  Eigen::Index t_column = -1;
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    if (table.columns[c] == "t") {
      t_column = static_cast<Eigen::Index>(c);
      continue;
    }
    h.names.push_back(table.columns[c]);
    h.units.emplace_back();
  }
  if (h.names.empty()) throw std::invalid_argument(path + ": no channel columns besides 't'");
  if (!rate_given && t_column >= 0 && table.rows() >= 2) {
    const auto t = table.values.col(t_column);
    const double dt = (t(t.size() - 1) - t(0)) / static_cast<double>(t.size() - 1);
    if (!(dt > 0)) throw std::invalid_argument(path + ": column 't' is not increasing");
    for (Eigen::Index i = 1; i < t.size(); ++i) {
      if (!(t(i) > t(i - 1))) {  // said "not uniformly sampled": true, but not what is wrong
        std::ostringstream what;
        what << path << ": column 't' is not increasing at data row " << i + 1 << " (t = "
             << t(i) << " after " << t(i - 1) << ")";
        throw std::invalid_argument(what.str());
      }
      if (std::abs((t(i) - t(i - 1)) - dt) > 1e-6 * dt + 1e-12) {
        throw std::invalid_argument(path + ": column 't' is not uniformly sampled (data row " +
                                    std::to_string(i + 1) + "); give the rate");
      }
    }
    h.sample_rate_hz = 1.0 / dt;
    h.start_s = t(0);
  }
  // The table's storage becomes the channels' (column-major): the columns after `t` move one
  // to the left and the last is cut off, no copy of the whole record.
  h.values = std::move(table.values);
  if (t_column >= 0) {
    for (Eigen::Index c = t_column + 1; c < h.values.cols(); ++c) {
      h.values.col(c - 1) = h.values.col(c);
    }
    h.values.conservativeResize(Eigen::NoChange, h.values.cols() - 1);
  }
  return h;
}

TimeHistory FromRpc3(const std::string& path) {
  Rpc3TimeHistory r = ReadRpc3(path);
  TimeHistory h;
  h.source = path;
  h.sample_rate_hz = 1.0 / r.delta_t_s;
  h.values.resize(r.samples(), static_cast<Eigen::Index>(r.channels.size()));
  for (std::size_t c = 0; c < r.channels.size(); ++c) {
    const Rpc3Channel& ch = r.channels[c];
    h.names.push_back(ch.description.empty() ? "CHAN_" + std::to_string(c + 1) : ch.description);
    h.units.push_back(ch.units);
    h.values.col(static_cast<Eigen::Index>(c)) = ch.values;
  }
  h.rpc3_records = std::move(r.records);
  return h;
}

}  // namespace

TimeHistory ReadTimeHistory(const std::string& path, TimeHistoryFormat format, bool rate_given) {
  return ResolveFormat(format, path) == TimeHistoryFormat::kRpc3 ? FromRpc3(path)
                                                                 : FromCsv(path, rate_given);
}

Rpc3WriteReport WriteTimeHistory(const std::string& path, const TimeHistory& history,
                                 const TimeHistoryWriteOptions& options) {
  if (history.names.size() != static_cast<std::size_t>(history.channels()) ||
      (!history.units.empty() && history.units.size() != history.names.size())) {
    throw std::invalid_argument(path + ": one name (and unit) per channel required");
  }
  if (!(history.sample_rate_hz > 0)) {
    throw std::invalid_argument(path + ": the sample rate is not known (give --rate)");
  }
  if (ResolveFormat(options.format, path) == TimeHistoryFormat::kCsv) {
    if (options.csv_digits < 1 || options.csv_digits > 17) {
      throw std::invalid_argument(path + ": csv_digits must be 1-17, not " +
                                  std::to_string(options.csv_digits));
    }
    WriteFileAtomically(path, [&](std::ostream& out) {
      out << "t";
      for (const std::string& name : history.names) out << ',' << name;
      out << '\n';
      // std::to_chars with a precision writes what printf's %.10f writes (the standard defines
      // it so), WriteG12 what %.12g writes, without the format parsing and the locale: one row
      // per buffer.
      std::string row;
      char number[400];  // any double at %.10f fits (309 digits, the point, 10 decimals)
      for (Eigen::Index i = 0; i < history.samples(); ++i) {
        row.clear();
        const double t = history.start_s + static_cast<double>(i) / history.sample_rate_hz;
        row.append(number, std::to_chars(number, number + sizeof number, t,
                                         std::chars_format::fixed, 10).ptr);
        for (Eigen::Index c = 0; c < history.channels(); ++c) {
          row += ',';
          // 12 digits (the default) by the exact integer writer; other precisions by to_chars.
          row.append(number,
                     options.csv_digits == 12
                         ? WriteG12(number, number + sizeof number, history.values(i, c))
                         : std::to_chars(number, number + sizeof number, history.values(i, c),
                                         std::chars_format::general, options.csv_digits)
                               .ptr);
        }
        row += '\n';
        out.write(row.data(), static_cast<std::streamsize>(row.size()));
      }
    });
    return {};
  }
  Rpc3TimeHistory r;
  r.delta_t_s = 1.0 / history.sample_rate_hz;
  r.records = history.rpc3_records;
  for (Eigen::Index c = 0; c < history.channels(); ++c) {
    Rpc3Channel ch;
    ch.description = history.names[static_cast<std::size_t>(c)];
    if (!history.units.empty()) ch.units = history.units[static_cast<std::size_t>(c)];
    ch.values = history.values.col(c);
    r.channels.push_back(std::move(ch));
  }
  try {
    return WriteRpc3(path, r, options.rpc3);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

double MetresPerLengthUnit(std::string_view unit) {
  const std::optional<PhysicalUnit> known = FindPhysicalUnit(unit);
  if (!known || known->quantity != PhysicalQuantity::kLength) {
    throw std::invalid_argument("unknown length unit '" + std::string(unit) +
                                "' (m, mm, cm, um, in, ft)");
  }
  return known->si_per_unit;
}

}  // namespace rigloop::services::io
