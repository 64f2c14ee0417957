// A small JSON reader for rigloop's own files (summary.json, model.json): the whole text into a
// tree of values. Strict RFC 8259 syntax but for numbers, which are read by strtod; `null` reads
// as a null value (rigloop writes NaN and inf as null). Strings keep \uXXXX escapes of the basic
// plane as UTF-8.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rigloop::services::io {

class JsonValue {
 public:
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };

  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::kNull; }
  // The member `key` of an object, or nullptr (also when this is not an object).
  const JsonValue* Find(std::string_view key) const;
  // The number (null reads as NaN), text, flag; `fallback` when this is another type.
  double Number(double fallback = 0.0) const;
  const std::string& Text() const { return text_; }
  bool Bool(bool fallback = false) const { return type_ == Type::kBool ? flag_ : fallback; }
  // Shorthands for a member: its number / text, `fallback` / "" when absent or of another type.
  double NumberAt(std::string_view key, double fallback = 0.0) const;
  std::string TextAt(std::string_view key) const;
  const std::vector<JsonValue>& items() const { return items_; }
  const std::vector<std::pair<std::string, JsonValue>>& members() const { return members_; }

 private:
  friend class JsonParser;
  Type type_ = Type::kNull;
  bool flag_ = false;
  double number_ = 0.0;
  std::string text_;
  std::vector<JsonValue> items_;
  std::vector<std::pair<std::string, JsonValue>> members_;
};

// @throws std::invalid_argument "JSON: <what> at offset N" for malformed text.
JsonValue ParseJson(std::string_view text);

}  // namespace rigloop::services::io
