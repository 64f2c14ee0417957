// One rule for the YAML files rigloop reads (rig and campaign configs): a key may appear once
// per map. yaml-cpp keeps a repeated key (the later one would silently win when the map is
// walked), so a second `limits:` block or a repeated `stroke_m:` is an error naming both lines.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

namespace rigloop::services {

// @throws std::invalid_argument "duplicate key 'limits.stroke_m' (line 14; first on line 9)" for
//         the first key that repeats in any map under `node` (dotted from `prefix`); "a key
//         must be a plain name, not a list (line 3)" for a key that is a map, list or null; and
//         for a document of more than 100000 nodes or 64 levels (aliases that expand or
//         contain themselves).
void RequireUniqueKeys(const YAML::Node& node, const std::string& prefix = "");

// The YAML document in `text` (null for an empty one). @throws std::invalid_argument
// "malformed YAML (line 3, column 7): <yaml-cpp's message>".
YAML::Node ParseYaml(const std::string& text);

// ParseYaml with its message as the loaders give it: "<source>: malformed YAML ...".
YAML::Node ParseYaml(const std::string& text, const std::string& source);

// The settings readers' one error form: "<key>: <what>, got '<scalar>' (line N)" (the "got"
// part only for a scalar node). @throws std::invalid_argument, always.
[[noreturn]] void BadSetting(const YAML::Node& node, const std::string& key,
                             const std::string& what);

// A settings check's message with the line of the key it names: Validate() messages name a
// field by its own name, after the section for some ("correction: tolerance_percent must be
// ...", "estimation_fraction must ..."); the key of the document `root` whose dotted name ends
// with that field (in that section) gives the line, which every other settings error states.
// Returns the message with " (line N)", or unchanged when no key or more than one matches.
std::string WithKeyLine(const YAML::Node& root, const std::string& error);

// The scalar `node` as a T. @throws std::invalid_argument "<key>: expected <expected>, ..." by
// BadSetting for a map, a list or a scalar yaml-cpp cannot convert.
template <typename T>
T GetSetting(const YAML::Node& node, const std::string& key, const char* expected) {
  if (!node.IsScalar()) BadSetting(node, key, std::string("expected ") + expected);
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    BadSetting(node, key, std::string("expected ") + expected);
  }
}

}  // namespace rigloop::services
