// The keys of a YAML settings file as dotted paths (`correction.safety.taper_s`), for the tests
// that check every key a reader takes is in its defaults file and documented.
#pragma once

#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

namespace rigloop::testing {

// Adds to *keys every scalar or sequence entry under `node`, each as prefix + its dotted path.
inline void FlattenKeys(const YAML::Node& node, const std::string& prefix,
                        std::set<std::string>* keys) {
  for (const auto& entry : node) {
    const std::string key = prefix + entry.first.as<std::string>();
    if (entry.second.IsMap()) {
      FlattenKeys(entry.second, key + ".", keys);
    } else {
      keys->insert(key);
    }
  }
}

}  // namespace rigloop::testing
