#include "services/io/csv.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "services/io/decimal_to_double.hpp"
#include "services/io/file_bytes.hpp"
#include "services/memory_policy.hpp"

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

std::string Where(const std::string& source, std::size_t line) {
  return source + ":" + std::to_string(line) + ": ";
}

void CheckByteOrderMark(std::string_view text, const std::string& source) {
  if (text.substr(0, 3) == kUtf8ByteOrderMark) {
    // Silently kept, it made the first column's name "\xEF\xBB\xBFt" and `t` unrecognised.
    throw std::invalid_argument(Where(source, 1) + "the file starts with a UTF-8 byte-order mark " +
                                "(EF BB BF); save it as UTF-8 without BOM");
  }
}

void ParseHeader(std::string_view line, std::size_t line_no, CsvTable& table) {
  for (std::string_view f : Split(line)) {
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
    if (f.empty()) {
      throw std::invalid_argument(Where(table.source, line_no) + "empty column name in header");
    }
    if (table.HasColumn(f)) {
      throw std::invalid_argument(Where(table.source, line_no) + "duplicate column '" +
                                  std::string(f) + "'");
    }
    table.columns.emplace_back(f);
  }
}

// The definition of a data row: split at commas, each field trimmed, one leading sign ('+' or '-'),
// the whole field one number (std::from_chars, general format), finite. Writes the values to
// out[j * stride]. @throws std::invalid_argument "SOURCE:LINE: ..." naming the first problem.
void ParseRow(std::string_view line, std::size_t line_no, const CsvTable& table, double* out,
              Eigen::Index stride) {
  const std::vector<std::string_view> fields = Split(line);
  if (fields.size() != table.columns.size()) {
    throw std::invalid_argument(Where(table.source, line_no) + "ragged row: expected " +
                                std::to_string(table.columns.size()) + " fields, found " +
                                std::to_string(fields.size()));
  }
  for (std::size_t j = 0; j < fields.size(); ++j) {
    std::string_view f = fields[j];
    // One sign: from_chars takes a '-' but not a '+', so "+-1" must not become -1 here.
    const bool plus = !f.empty() && f.front() == '+';
    if (plus) f.remove_prefix(1);
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
    if (f.empty() || (plus && f.front() == '-') || ec != std::errc() ||
        ptr != f.data() + f.size()) {
      // from_chars reports out-of-range for denormal-small values; accept those as 0-ish.
      if (ec == std::errc::result_out_of_range && ptr == f.data() + f.size()) {
        value = std::strtod(std::string(f).c_str(), nullptr);
      } else {
        throw std::invalid_argument(Where(table.source, line_no) + "column '" + table.columns[j] +
                                    "': '" + std::string(fields[j]) + "' is not a number");
      }
    }
    if (!std::isfinite(value)) {
      throw std::invalid_argument(Where(table.source, line_no) + "column '" + table.columns[j] +
                                  "': " + (std::isnan(value) ? "NaN" : "infinite value") +
                                  " is not allowed");
    }
    out[static_cast<Eigen::Index>(j) * stride] = value;
  }
}

// Whether the 8 bytes at p are all '0'-'9' (their high nibbles 3, and no low nibble above 9:
// adding 6 keeps the high nibble 3 only for 0-9).
bool EightDigits(const char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return ((v & 0xF0F0F0F0F0F0F0F0) | (((v + 0x0606060606060606) & 0xF0F0F0F0F0F0F0F0) >> 4)) ==
         0x3333333333333333;
}

// The number the 8 digits at p spell (p[0] the most significant), three multiplications instead
// of eight: adjacent digits to pairs, pairs to fours, fours to eight (the bytes little-endian).
std::uint64_t EightDigitsValue(const char* p) {
  static_assert(std::endian::native == std::endian::little);
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  v -= 0x3030303030303030;
  v = v * 10 + (v >> 8);  // byte 2i: the pair 10 d_2i + d_2i+1
  v = ((v & 0x000000FF000000FF) * (100 + (std::uint64_t{1000000} << 32)) +
       ((v >> 16) & 0x000000FF000000FF) * (1 + (std::uint64_t{10000} << 32))) >>
      32;
  return v & 0xFFFFFFFF;
}

// The common cases of std::from_chars (general format), inline: [-]digits[.digits][(e|E)[+|-]d]
// with at most 19 significant digits, a mantissa m and a decimal exponent k. With m <= 2^53 and
// |k| <= 22, m and 10^|k| are exact doubles and one multiplication or division rounds correctly
// (Clinger's fast path); rigloop's %.12g and %.10f numbers all take it. A larger m (the 17-digit
// numbers of `rigloop reference`, most above 2^53) or exponent goes to DecimalToDouble's
// 64 x 128-bit product for kDecimalMinExponent <= k <= kDecimalMaxExponent. Either gives the
// value from_chars gives, bit for bit. Returns the end of the number, or nullptr for anything else
// (more than 19 digits, k out of range, a product DecimalToDouble leaves open): then from_chars
// itself reads it.
const char* ParseDecimal(const char* p, const char* end, double* value) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                      1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const auto digit = [](char c) { return static_cast<unsigned>(c - '0'); };
  const char* s = p;
  const bool negative = s < end && *s == '-';
  if (negative) ++s;
  std::uint64_t m = 0;
  int digits = 0;  // significant digits in m
  int exponent = 0;
  bool any = false;
  while (s < end && *s == '0') ++s, any = true;
  for (; digits <= 11 && end - s >= 8 && EightDigits(s); s += 8, digits += 8, any = true) {
    m = 100000000 * m + EightDigitsValue(s);
  }
  for (; s < end && digit(*s) <= 9; ++s, any = true) {
    if (++digits > 19) return nullptr;
    m = 10 * m + digit(*s);
  }
  if (s < end && *s == '.') {
    ++s;
    if (digits == 0) {
      for (; s < end && *s == '0'; ++s, any = true) --exponent;
    }
    for (; digits <= 11 && end - s >= 8 && EightDigits(s);
         s += 8, digits += 8, exponent -= 8, any = true) {
      m = 100000000 * m + EightDigitsValue(s);
    }
    for (; s < end && digit(*s) <= 9; ++s, any = true) {
      if (++digits > 19) return nullptr;
      m = 10 * m + digit(*s);
      --exponent;
    }
  }
  if (!any) return nullptr;
  if (s < end && (*s == 'e' || *s == 'E')) {
    const char* e = s + 1;
    const bool negative_exponent = e < end && *e == '-';
    if (e < end && (*e == '+' || *e == '-')) ++e;
    int x = 0, exponent_digits = 0;
    for (; e < end && digit(*e) <= 9; ++e) {
      if (++exponent_digits > 3) return nullptr;
      x = 10 * x + static_cast<int>(digit(*e));
    }
    // "1e" or "1e+" is the number 1 followed by text to from_chars: it decides.
    if (exponent_digits == 0) return nullptr;
    exponent += negative_exponent ? -x : x;
    s = e;
  }
  double v;
  if (m <= (std::uint64_t{1} << 53) && exponent >= -22 && exponent <= 22) {
    v = static_cast<double>(m);
    if (exponent < 0) {
      v /= kPow10[-exponent];
    } else {
      v *= kPow10[exponent];
    }
  } else if (m == 0 || exponent < kDecimalMinExponent || exponent > kDecimalMaxExponent ||
             !DecimalToDouble(m, exponent, &v)) {
    return nullptr;
  }
  *value = negative ? -v : v;
  return s;
}

// Lines in [p, end): '\n's, and one more for a last line without one.
Eigen::Index CountLines(const char* p, const char* end) {
  Eigen::Index lines = 0;
  while (const void* nl = p < end ? std::memchr(p, '\n', static_cast<std::size_t>(end - p)) : nullptr) {
    ++lines;
    p = static_cast<const char*>(nl) + 1;
  }
  return lines + (p < end ? 1 : 0);
}

// The same row read in one pass without splitting: for a row ParseRow accepts that has no
// out-of-range field, the same values; nullptr for anything else (then ParseRow reads the row
// again and names the problem, or takes the value from strtod). Returns the position after the
// row's '\n'. Why it agrees: the characters from_chars can consume (digits, signs, '.', 'e',
// letters of inf/nan, "(...)") include no ',', '\n', space, tab or '\r', so parsing from the
// field's first character to the end of the text stops where parsing the trimmed field would.
const char* ParseRowFast(const char* p, const char* end, Eigen::Index cols, double* out,
                         Eigen::Index stride) {
  for (Eigen::Index j = 0; j < cols; ++j) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    if (p < end && *p == '+') {
      ++p;
      if (p < end && *p == '-') return nullptr;  // "+-1": ParseRow names it
    }
    double value;
    if (const char* q = ParseDecimal(p, end, &value)) {
      p = q;
    } else {
      const auto [ptr, ec] = std::from_chars(p, end, value);
      if (ec != std::errc() || !std::isfinite(value)) return nullptr;
      p = ptr;
    }
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    if (j + 1 < cols) {
      if (p == end || *p != ',') return nullptr;
      ++p;
    } else if (p != end && *p != '\n') {
      return nullptr;
    }
    out[j * stride] = value;
  }
  return p == end ? end : p + 1;
}

// A line of nothing but spaces, tabs and '\r' (IsBlank): returns the position after its '\n',
// nullptr if the line at p is not blank.
const char* SkipBlankLine(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  if (p == end) return end;
  return *p == '\n' ? p + 1 : nullptr;
}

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
  CheckByteOrderMark(text, source);
  const char* p = text.data();
  const char* const end = text.data() + text.size();
  std::size_t line_no = 0;
  while (p < end && table.columns.empty()) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (eol == nullptr) eol = end;
    const std::string_view line(p, eol - p);
    p = eol == end ? end : eol + 1;
    ++line_no;
    if (!IsBlank(line)) ParseHeader(line, line_no, table);
  }
  if (table.columns.empty()) throw std::invalid_argument(source + ": empty file (no header row)");
  const Eigen::Index cols = static_cast<Eigen::Index>(table.columns.size());
  // Column-major storage of the final shape, written in place. Rows at most: one per remaining
  // line, and one per 2 x cols bytes (a row is at least cols one-character fields, cols - 1
  // commas and a '\n'), so a text of blank lines cannot ask for more than 4 bytes per byte.
  const Eigen::Index lines = CountLines(p, end);
  const Eigen::Index capacity = std::max<Eigen::Index>(
      1, std::min(lines, static_cast<Eigen::Index>((end - p) + 1) / (2 * cols) + 1));
  Eigen::MatrixXd values(capacity, cols);
  AdviseHugePages(values.data(), static_cast<std::size_t>(values.size()) * sizeof(double));
  Eigen::Index rows = 0;
  while (p < end) {
    ++line_no;
    if (const char* next = SkipBlankLine(p, end)) {
      p = next;
      continue;
    }
    double* out = values.data() + rows;
    const char* next = ParseRowFast(p, end, cols, out, capacity);
    if (next == nullptr) {
      const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
      if (eol == nullptr) eol = end;
      ParseRow(std::string_view(p, eol - p), line_no, table, out, capacity);
      next = eol == end ? end : eol + 1;
    }
    p = next;
    ++rows;
  }
  if (rows == 0) throw std::invalid_argument(source + ": no data rows after the header");
  if (rows == capacity) {
    table.values = std::move(values);
  } else {
    table.values = values.topRows(rows);
  }
  return table;
}

CsvTable ParseCsvByLines(std::string_view text, const std::string& source) {
  CsvTable table;
  table.source = source;
  CheckByteOrderMark(text, source);
  std::vector<double> data;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  Eigen::Index rows = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (IsBlank(line)) continue;
    if (table.columns.empty()) {
      ParseHeader(line, line_no, table);
      continue;
    }
    data.resize(data.size() + table.columns.size());
    ParseRow(line, line_no, table, data.data() + data.size() - table.columns.size(), 1);
    ++rows;
  }
  if (table.columns.empty()) throw std::invalid_argument(source + ": empty file (no header row)");
  if (rows == 0) throw std::invalid_argument(source + ": no data rows after the header");
  const Eigen::Index cols = static_cast<Eigen::Index>(table.columns.size());
  table.values = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                Eigen::RowMajor>>(data.data(), rows, cols);
  return table;
}

CsvTable ReadCsv(const std::string& path) { return ParseCsv(ReadFileBytes(path).view(), path); }

}  // namespace rigloop::services::io
