// Reading numeric CSV tables: a header row of column names, then rows of numbers. Every
// problem is reported as one line naming the file, the line number and the column, so a CLI can
// print it as is.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace rigloop::services::io {

// A file that starts with it is refused (one line naming it), not read with a mangled header.
inline constexpr std::string_view kUtf8ByteOrderMark = "\xEF\xBB\xBF";

struct CsvTable {
  std::string source;                // file name (for messages)
  std::vector<std::string> columns;  // header names, in file order
  Eigen::MatrixXd values;            // rows x columns, every value finite

  Eigen::Index rows() const { return values.rows(); }
  bool HasColumn(std::string_view name) const;
  // @throws std::invalid_argument "FILE: no column 'x' (columns: u, y)".
  Eigen::Index ColumnIndex(std::string_view name) const;
  Eigen::VectorXd Column(std::string_view name) const { return values.col(ColumnIndex(name)); }
};

// Parses CSV text. Fields are separated by commas and trimmed of spaces/tabs; header names may
// be double-quoted; CRLF line ends and blank lines are accepted. `source` names the text in
// messages.
// @throws std::invalid_argument with "SOURCE:LINE: ..." for: an empty header or header name, a
//         duplicate column name, a row with the wrong number of fields (ragged), a field that is
//         not a number, a NaN or infinite value; and "SOURCE: no data rows" for a header only.
// One pass over the text into column-major storage of the final size; about 0.4 GB/s on
// rigloop's own files (docs/performance.md).
CsvTable ParseCsv(std::string_view text, const std::string& source);

// The same reading done line by line, as the definition: split, trim, convert, row after row.
// ParseCsv gives the same table or throws the same message for every text; the unit tests and
// the csv fuzz target check that against this one. Not for use by commands (slower).
CsvTable ParseCsvByLines(std::string_view text, const std::string& source);

// Reads and parses a file. @throws std::invalid_argument "cannot read 'PATH'" if it cannot be
// opened, or any error of ParseCsv.
CsvTable ReadCsv(const std::string& path);

}  // namespace rigloop::services::io
