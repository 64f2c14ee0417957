#include "services/io/json_writer.hpp"

#include <cmath>
#include <cstdio>

namespace rigloop::services::io {

std::string JsonQuote(std::string_view text) {
  std::string quoted = "\"";
  for (char c : text) {
    switch (c) {
      case '"':
        quoted += "\\\"";
        break;
      case '\\':
        quoted += "\\\\";
        break;
      case '\n':
        quoted += "\\n";
        break;
      case '\r':
        quoted += "\\r";
        break;
      case '\t':
        quoted += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof buffer, "\\u%04x", static_cast<unsigned>(c));
          quoted += buffer;
        } else {
          quoted += c;
        }
    }
  }
  quoted += '"';
  return quoted;
}

JsonWriter::JsonWriter(std::ostream& out, int indent) : out_(out), indent_(indent) {}

void JsonWriter::NewLine() {
  if (indent_ <= 0) return;
  out_ << '\n' << std::string(first_in_level_.size() * static_cast<std::size_t>(indent_), ' ');
}

void JsonWriter::BeforeValue() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (first_in_level_.empty()) return;
  if (!first_in_level_.back()) out_ << ',';
  first_in_level_.back() = false;
  NewLine();
}

JsonWriter& JsonWriter::BeginObject() {
  BeforeValue();
  out_ << '{';
  first_in_level_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  const bool empty = first_in_level_.back();
  first_in_level_.pop_back();
  if (!empty) NewLine();
  out_ << '}';
  if (first_in_level_.empty() && indent_ > 0) out_ << '\n';
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  BeforeValue();
  out_ << '[';
  first_in_level_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  const bool empty = first_in_level_.back();
  first_in_level_.pop_back();
  if (!empty) NewLine();
  out_ << ']';
  return *this;
}

JsonWriter& JsonWriter::Key(std::string_view key) {
  BeforeValue();
  out_ << JsonQuote(key) << (indent_ > 0 ? ": " : ":");
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::Value(std::string_view text) {
  BeforeValue();
  out_ << JsonQuote(text);
  return *this;
}

JsonWriter& JsonWriter::Value(double number) {
  BeforeValue();
  if (!std::isfinite(number)) {
    out_ << "null";
  } else {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.17g", number);
    out_ << buffer;
  }
  return *this;
}

JsonWriter& JsonWriter::Value(std::int64_t number) {
  BeforeValue();
  out_ << number;
  return *this;
}

JsonWriter& JsonWriter::Value(std::uint64_t number) {
  BeforeValue();
  out_ << number;
  return *this;
}

JsonWriter& JsonWriter::Value(bool flag) {
  BeforeValue();
  out_ << (flag ? "true" : "false");
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue();
  out_ << "null";
  return *this;
}

JsonWriter& JsonWriter::Value(const Eigen::Ref<const Eigen::VectorXd>& vector) {
  // Numeric arrays stay on one line even when pretty-printing.
  const int saved = indent_;
  BeginArray();
  indent_ = 0;
  for (Eigen::Index i = 0; i < vector.size(); ++i) Value(vector[i]);
  EndArray();
  indent_ = saved;
  return *this;
}

JsonWriter& JsonWriter::Matrix(const Eigen::Ref<const Eigen::MatrixXd>& matrix) {
  BeginArray();
  for (Eigen::Index r = 0; r < matrix.rows(); ++r) {
    const Eigen::VectorXd row = matrix.row(r).transpose();
    Value(row);
  }
  return EndArray();
}

JsonWriter& JsonWriter::Value(const std::vector<std::string>& texts) {
  const int saved = indent_;
  BeginArray();
  indent_ = 0;
  for (const auto& text : texts) Value(text);
  EndArray();
  indent_ = saved;
  return *this;
}

}  // namespace rigloop::services::io
