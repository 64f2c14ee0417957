#include "services/config/yaml_keys.hpp"

#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace rigloop::services {
namespace {

// rigloop's YAML files have a few hundred nodes, nested 3 deep. Aliases let a short text expand
// exponentially (a: &a [x, x, ...], b: &b [*a, *a, ...], ...: 511 bytes made 10^9 nodes and hung
// the loaders) or refer to themselves (a: &a [*a]: yaml-cpp builds a cyclic node and the walk
// overflowed the stack); both found by fuzz/rig_config_fuzz.cpp. The walk stops at bounds.
constexpr int kMaxNodes = 100000;
constexpr int kMaxDepth = 64;

void Check(const YAML::Node& node, const std::string& prefix, int depth, int& visited) {
  if (++visited > kMaxNodes) {
    throw std::invalid_argument("more than " + std::to_string(kMaxNodes) +
                                " YAML nodes (aliases that expand?)");
  }
  if (depth > kMaxDepth) {
    throw std::invalid_argument("YAML nested more than " + std::to_string(kMaxDepth) +
                                " levels deep (an alias that contains itself?) at line " +
                                std::to_string(node.Mark().line + 1));
  }
  if (node.IsSequence()) {
    for (const auto& item : node) Check(item, prefix, depth + 1, visited);
    return;
  }
  if (!node.IsMap()) return;
  std::map<std::string, int> first_line;
  for (const auto& entry : node) {
    const int line = entry.first.Mark().line + 1;
    // A key that is a map, a list or empty ({[a]: 1}, "? [a, b]") made the loaders' as<string>()
    // throw yaml-cpp's BadConversion instead of a one-line error (found by the fuzz targets).
    if (!entry.first.IsScalar()) {
      throw std::invalid_argument((prefix.empty() ? std::string() : "in '" + prefix + "': ") +
                                  "a key must be a plain name, not a " +
                                  (entry.first.IsMap()        ? "map"
                                   : entry.first.IsSequence() ? "list"
                                                              : "null") +
                                  " (line " + std::to_string(line) + ")");
    }
    const std::string& name = entry.first.Scalar();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const auto [it, inserted] = first_line.emplace(name, line);
    if (!inserted) {
      throw std::invalid_argument("duplicate key '" + key + "' (line " + std::to_string(line) +
                                  "; first on line " + std::to_string(it->second) + ")");
    }
    Check(entry.second, key, depth + 1, visited);
  }
}

// Every scalar key of the file, dotted ("correction.safety.policy"), with its 1-based line.
void KeyLines(const YAML::Node& node, const std::string& prefix,
              std::vector<std::pair<std::string, int>>* out) {
  for (const auto& entry : node) {
    const std::string key = prefix + entry.first.as<std::string>();
    if (entry.second.IsMap()) {
      KeyLines(entry.second, key + ".", out);
    } else {
      out->emplace_back(key, entry.first.Mark().line + 1);
    }
  }
}

}  // namespace

void RequireUniqueKeys(const YAML::Node& node, const std::string& prefix) {
  int visited = 0;
  Check(node, prefix, 0, visited);
}

YAML::Node ParseYaml(const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("malformed YAML (line " + std::to_string(e.mark.line + 1) +
                                ", column " + std::to_string(e.mark.column + 1) + "): " + e.msg);
  }
}

YAML::Node ParseYaml(const std::string& text, const std::string& source) {
  try {
    return ParseYaml(text);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
}

void BadSetting(const YAML::Node& node, const std::string& key, const std::string& what) {
  std::ostringstream out;
  out << key << ": " << what;
  // The value once: a parser's own message ("unknown excitation 'purple' ...") may name it.
  if (node.IsScalar() && what.find("'" + node.Scalar() + "'") == std::string::npos) {
    out << ", got '" << node.Scalar() << "'";
  }
  out << " (line " << node.Mark().line + 1 << ")";
  throw std::invalid_argument(out.str());
}

std::string WithKeyLine(const YAML::Node& root, const std::string& error) {
  std::string section;  // "correction: safety: taper_s ..." -> "correction.safety"
  std::string rest = error;
  for (std::size_t colon = rest.find(": ");
       colon != std::string::npos && rest.find(' ') == colon + 1; colon = rest.find(": ")) {
    if (!section.empty()) section += '.';
    section.append(rest, 0, colon);
    rest = rest.substr(colon + 2);
  }
  const std::string field = rest.substr(0, rest.find(' '));
  if (field.empty()) return error;
  std::vector<std::pair<std::string, int>> keys;
  KeyLines(root, "", &keys);
  int line = 0;
  int matches = 0;
  for (const auto& key_line : keys) {
    const std::string& key = key_line.first;
    const bool named = key == field || (key.size() > field.size() &&
                                        key.compare(key.size() - field.size(), field.size(),
                                                    field) == 0 &&
                                        key[key.size() - field.size() - 1] == '.');
    if (named && (section.empty() || key.compare(0, section.size() + 1, section + ".") == 0)) {
      line = key_line.second;
      ++matches;
    }
  }
  return matches == 1 ? error + " (line " + std::to_string(line) + ")" : error;
}

}  // namespace rigloop::services
