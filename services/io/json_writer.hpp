// A small streaming JSON writer for rigloop's machine-readable output (identify, campaign
// summaries, models). Numbers are written with 17 significant digits (round-trip exact);
// NaN and inf, which JSON cannot hold, are written as null.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace rigloop::services::io {

class JsonWriter {
 public:
  // `indent` > 0 pretty-prints with that many spaces per level; 0 writes one line.
  explicit JsonWriter(std::ostream& out, int indent = 2);

  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  // The key of the next value inside an object.
  JsonWriter& Key(std::string_view key);

  JsonWriter& Value(std::string_view text);
  JsonWriter& Value(const char* text) { return Value(std::string_view(text)); }
  JsonWriter& Value(const std::string& text) { return Value(std::string_view(text)); }
  JsonWriter& Value(double number);
  JsonWriter& Value(std::int64_t number);
  JsonWriter& Value(int number) { return Value(static_cast<std::int64_t>(number)); }
  JsonWriter& Value(unsigned number) { return Value(static_cast<std::int64_t>(number)); }
  JsonWriter& Value(std::uint64_t number);
  JsonWriter& Value(bool flag);
  JsonWriter& Null();
  // A vector as an array of numbers; a matrix as an array of rows (row-major nesting).
  JsonWriter& Value(const Eigen::Ref<const Eigen::VectorXd>& vector);
  JsonWriter& Matrix(const Eigen::Ref<const Eigen::MatrixXd>& matrix);
  JsonWriter& Value(const std::vector<std::string>& texts);

  // Key plus value in one call.
  template <class T>
  JsonWriter& Field(std::string_view key, const T& value) {
    Key(key);
    return Value(value);
  }

 private:
  void BeforeValue();
  void NewLine();

  std::ostream& out_;
  int indent_;
  std::vector<bool> first_in_level_;  // one entry per open object/array
  bool after_key_ = false;
};

// `text` as a JSON string literal, with quotes and escapes.
std::string JsonQuote(std::string_view text);

}  // namespace rigloop::services::io
