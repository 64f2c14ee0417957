#include "services/io/csv.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rigloop::services::io {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(Trim(line.substr(start)));
      return fields;
    }
    fields.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

bool IsBlank(std::string_view line) { return Trim(line).empty(); }

}  // namespace

bool CsvTable::HasColumn(std::string_view name) const {
  for (const auto& c : columns) {
    if (c == name) return true;
  }
  return false;
}

Eigen::Index CsvTable::ColumnIndex(std::string_view name) const {
  for (std::size_t j = 0; j < columns.size(); ++j) {
    if (columns[j] == name) return static_cast<Eigen::Index>(j);
  }
  std::string list;
  for (std::size_t j = 0; j < columns.size(); ++j) list += (j ? ", " : "") + columns[j];
  throw std::invalid_argument(source + ": no column '" + std::string(name) + "' (columns: " +
                              list + ")");
}

CsvTable ParseCsv(std::string_view text, const std::string& source) {
  CsvTable table;
  table.source = source;
  std::vector<double> data;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  bool have_header = false;
  Eigen::Index rows = 0;
  auto where = [&](std::size_t line) { return source + ":" + std::to_string(line) + ": "; };
  if (text.substr(0, 3) == kUtf8ByteOrderMark) {
    // Silently kept, it made the first column's name "\xEF\xBB\xBFt" and `t` unrecognised.
    throw std::invalid_argument(where(1) + "the file starts with a UTF-8 byte-order mark " +
                                "(EF BB BF); save it as UTF-8 without BOM");
  }
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (IsBlank(line)) continue;
    const auto fields = Split(line);
    if (!have_header) {
      for (std::string_view f : fields) {
        if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
        if (f.empty()) throw std::invalid_argument(where(line_no) + "empty column name in header");
        if (table.HasColumn(f)) {
          throw std::invalid_argument(where(line_no) + "duplicate column '" + std::string(f) + "'");
        }
        table.columns.emplace_back(f);
      }
      have_header = true;
      continue;
    }
    if (fields.size() != table.columns.size()) {
      throw std::invalid_argument(where(line_no) + "ragged row: expected " +
                                  std::to_string(table.columns.size()) + " fields, found " +
                                  std::to_string(fields.size()));
    }
    for (std::size_t j = 0; j < fields.size(); ++j) {
      std::string_view f = fields[j];
      if (!f.empty() && f.front() == '+') f.remove_prefix(1);
      double value = 0.0;
      const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
      if (f.empty() || ec != std::errc() || ptr != f.data() + f.size()) {
        // from_chars reports out-of-range for denormal-small values; accept those as 0-ish.
        if (ec == std::errc::result_out_of_range && ptr == f.data() + f.size()) {
          value = std::strtod(std::string(f).c_str(), nullptr);
        } else {
          throw std::invalid_argument(where(line_no) + "column '" + table.columns[j] + "': '" +
                                      std::string(fields[j]) + "' is not a number");
        }
      }
      if (!std::isfinite(value)) {
        throw std::invalid_argument(where(line_no) + "column '" + table.columns[j] + "': " +
                                    (std::isnan(value) ? "NaN" : "infinite value") +
                                    " is not allowed");
      }
      data.push_back(value);
    }
    ++rows;
  }
  if (!have_header) throw std::invalid_argument(source + ": empty file (no header row)");
  if (rows == 0) throw std::invalid_argument(source + ": no data rows after the header");
  const Eigen::Index cols = static_cast<Eigen::Index>(table.columns.size());
  table.values = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                Eigen::RowMajor>>(data.data(), rows, cols);
  return table;
}

CsvTable ReadCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read '" + path + "'");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return ParseCsv(buffer.str(), path);
}

}  // namespace rigloop::services::io
