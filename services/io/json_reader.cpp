#include "services/io/json_reader.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace rigloop::services::io {

class JsonParser {
 public:
  explicit JsonParser(std::string_view text) : text_(text) {}

  JsonValue Document() {
    JsonValue value = Value(0);
    Space();
    if (at_ != text_.size()) Fail("trailing text");
    return value;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument("JSON: " + what + " at offset " + std::to_string(at_));
  }
  void Space() {
    while (at_ < text_.size() && (text_[at_] == ' ' || text_[at_] == '\n' || text_[at_] == '\t' ||
                                  text_[at_] == '\r')) {
      ++at_;
    }
  }
  bool Take(char c) {
    Space();
    if (at_ < text_.size() && text_[at_] == c) {
      ++at_;
      return true;
    }
    return false;
  }
  void Expect(char c) {
    if (!Take(c)) Fail(std::string("expected '") + c + "'");
  }
  bool Word(std::string_view word) {
    if (text_.substr(at_, word.size()) != word) return false;
    at_ += word.size();
    return true;
  }

  std::string String() {
    Expect('"');
    std::string out;
    while (true) {
      if (at_ >= text_.size()) Fail("unterminated string");
      const char c = text_[at_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) Fail("control character in a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (at_ >= text_.size()) Fail("unterminated escape");
      const char e = text_[at_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          if (at_ + 4 > text_.size()) Fail("short \\u escape");
          const std::string hex(text_.substr(at_, 4));
          char* end = nullptr;
          const unsigned long code = std::strtoul(hex.c_str(), &end, 16);
          if (end != hex.c_str() + 4) Fail("bad \\u escape");
          at_ += 4;
          if (code < 0x80) {
            out += static_cast<char>(code);
          } else if (code < 0x800) {
            out += static_cast<char>(0xC0 | (code >> 6));
            out += static_cast<char>(0x80 | (code & 0x3F));
          } else {
            out += static_cast<char>(0xE0 | (code >> 12));
            out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (code & 0x3F));
          }
          break;
        }
        default: Fail("bad escape");
      }
    }
  }

  JsonValue Value(int depth) {
    if (depth > 64) Fail("nesting deeper than 64");
    Space();
    if (at_ >= text_.size()) Fail("unexpected end");
    JsonValue v;
    const char c = text_[at_];
    if (c == '{') {
      ++at_;
      v.type_ = JsonValue::Type::kObject;
      if (Take('}')) return v;
      do {
        Space();
        std::string key = String();
        Expect(':');
        v.members_.emplace_back(std::move(key), Value(depth + 1));
      } while (Take(','));
      Expect('}');
    } else if (c == '[') {
      ++at_;
      v.type_ = JsonValue::Type::kArray;
      if (Take(']')) return v;
      do {
        v.items_.push_back(Value(depth + 1));
      } while (Take(','));
      Expect(']');
    } else if (c == '"') {
      v.type_ = JsonValue::Type::kString;
      v.text_ = String();
    } else if (Word("true")) {
      v.type_ = JsonValue::Type::kBool;
      v.flag_ = true;
    } else if (Word("false")) {
      v.type_ = JsonValue::Type::kBool;
    } else if (Word("null")) {
      v.type_ = JsonValue::Type::kNull;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      const std::string rest(text_.substr(at_, 64));
      char* end = nullptr;
      v.number_ = std::strtod(rest.c_str(), &end);
      if (end == rest.c_str()) Fail("bad number");
      at_ += static_cast<std::size_t>(end - rest.c_str());
      v.type_ = JsonValue::Type::kNumber;
    } else {
      Fail(std::string("unexpected '") + c + "'");
    }
    return v;
  }

  std::string_view text_;
  std::size_t at_ = 0;
};

const JsonValue* JsonValue::Find(std::string_view key) const {
  for (const auto& [name, value] : members_) {
    if (name == key) return &value;
  }
  return nullptr;
}

double JsonValue::Number(double fallback) const {
  if (type_ == Type::kNumber) return number_;
  if (type_ == Type::kNull) return std::nan("");
  return fallback;
}

double JsonValue::NumberAt(std::string_view key, double fallback) const {
  const JsonValue* v = Find(key);
  return v == nullptr ? fallback : v->Number(fallback);
}

std::string JsonValue::TextAt(std::string_view key) const {
  const JsonValue* v = Find(key);
  return v != nullptr && v->type() == Type::kString ? v->Text() : std::string();
}

JsonValue ParseJson(std::string_view text) { return JsonParser(text).Document(); }

}  // namespace rigloop::services::io
