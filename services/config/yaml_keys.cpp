#include "services/config/yaml_keys.hpp"

#include <map>
#include <stdexcept>

namespace rigloop::services {

void RequireUniqueKeys(const YAML::Node& node, const std::string& prefix) {
  if (node.IsSequence()) {
    for (const auto& item : node) RequireUniqueKeys(item, prefix);
    return;
  }
  if (!node.IsMap()) return;
  std::map<std::string, int> first_line;
  for (const auto& entry : node) {
    const std::string name = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const int line = entry.first.Mark().line + 1;
    const auto [it, inserted] = first_line.emplace(name, line);
    if (!inserted) {
      throw std::invalid_argument("duplicate key '" + key + "' (line " + std::to_string(line) +
                                  "; first on line " + std::to_string(it->second) + ")");
    }
    RequireUniqueKeys(entry.second, key);
  }
}

}  // namespace rigloop::services
