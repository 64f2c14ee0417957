// The line-oriented text form of a session's saved state ("key value" per line, doubles to 17
// significant digits, vectors and matrices as a count line and then one value per line): what
// both sessions persist with (correction_session.cpp, multi_channel_session.cpp). A malformed
// field throws std::invalid_argument naming it.
#pragma once

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace rigloop::correction::state_text {

class Writer {
 public:
  Writer() { out_ << std::setprecision(17); }
  void Line(const std::string& key, const std::string& value) {
    out_ << key << ' ' << value << '\n';
  }
  template <typename T>
  void Value(const std::string& key, T value) {
    out_ << key << ' ' << value << '\n';
  }
  // A double that may be infinite ("inf").
  void Double(const std::string& key, double value) {
    if (std::isinf(value) && value > 0) {
      Line(key, "inf");
    } else {
      Value(key, value);
    }
  }
  void Text(const std::string& key, const std::string& value) {
    std::string one_line = value;
    for (char& c : one_line) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    out_ << key << " |" << one_line << '\n';
  }
  void Vector(const std::string& key, const Eigen::VectorXd& v) {
    out_ << key << ' ' << v.size() << '\n';
    for (Eigen::Index i = 0; i < v.size(); ++i) out_ << v[i] << '\n';
  }
  // Rows and columns on the key's line, then the values column by column.
  void Matrix(const std::string& key, const Eigen::MatrixXd& m) {
    out_ << key << ' ' << m.rows() << ' ' << m.cols() << '\n';
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      for (Eigen::Index r = 0; r < m.rows(); ++r) out_ << m(r, c) << '\n';
    }
  }
  std::string str() const { return out_.str(); }

 private:
  std::ostringstream out_;
};

class Reader {
 public:
  // `what` starts every error message ("multi-channel session state").
  Reader(const std::string& text, std::string what) : in_(text), what_(std::move(what)) {}
  std::string Rest(const std::string& key) {
    std::string line;
    if (!std::getline(in_, line)) Fail(key, "missing");
    const auto space = line.find(' ');
    if (line.substr(0, space) != key) Fail(key, "expected, found '" + line.substr(0, space) + "'");
    return space == std::string::npos ? std::string() : line.substr(space + 1);
  }
  double Double(const std::string& key) {
    const std::string v = Rest(key);
    if (v == "inf") return std::numeric_limits<double>::infinity();
    std::istringstream s(v);
    double d = 0;
    if (!(s >> d)) Fail(key, "not a number: '" + v + "'");
    return d;
  }
  long long Int(const std::string& key) {
    const std::string v = Rest(key);
    std::istringstream s(v);
    long long i = 0;
    if (!(s >> i)) Fail(key, "not an integer: '" + v + "'");
    return i;
  }
  // A count: an integer in [0, max].
  long long Count(const std::string& key, long long max) {
    const long long n = Int(key);
    if (n < 0 || n > max) Fail(key, "count " + std::to_string(n) + " out of range");
    return n;
  }
  bool Bool(const std::string& key) { return Int(key) != 0; }
  std::string Text(const std::string& key) {
    const std::string v = Rest(key);
    if (v.empty() || v[0] != '|') Fail(key, "text must start with '|'");
    return v.substr(1);
  }
  Eigen::VectorXd Vector(const std::string& key) {
    const long long n = Int(key);
    if (n < 0) Fail(key, "negative length");
    return Values(key, n);
  }
  Eigen::MatrixXd Matrix(const std::string& key) {
    std::istringstream s(Rest(key));
    long long rows = 0, cols = 0;
    if (!(s >> rows >> cols) || rows < 0 || cols < 0) Fail(key, "needs two counts >= 0");
    if (cols > 0 && rows > std::numeric_limits<long long>::max() / cols) Fail(key, "too large");
    const Eigen::VectorXd v = Values(key, rows * cols);
    return Eigen::Map<const Eigen::MatrixXd>(v.data(), static_cast<Eigen::Index>(rows),
                                             static_cast<Eigen::Index>(cols));
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& why) const {
    throw std::invalid_argument(what_ + ": field '" + key + "': " + why);
  }

 private:
  // Grown line by line, not sized from the count: a stated length of 10^12 in a damaged file
  // is "truncated", not a terabyte allocation.
  Eigen::VectorXd Values(const std::string& key, long long n) {
    std::vector<double> values;
    std::string line;
    for (long long i = 0; i < n; ++i) {
      if (!std::getline(in_, line)) Fail(key, "truncated");
      try {
        values.push_back(std::stod(line));
      } catch (const std::exception&) {
        Fail(key, "malformed value '" + line + "'");
      }
    }
    return Eigen::Map<const Eigen::VectorXd>(values.data(),
                                             static_cast<Eigen::Index>(values.size()));
  }

  std::istringstream in_;
  std::string what_;
};

}  // namespace rigloop::correction::state_text
