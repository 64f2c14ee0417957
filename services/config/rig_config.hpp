// Loading a rig description (config/rigs/*.yaml) into the plain rig_sim::Msp25Config. The YAML
// mirrors the struct: `model: msp25`, `rig_id`, then one map per section (limits, rates, supply,
// valve, actuator, oil, leakage, bypass, friction, damper, end_stops, controller, transducers,
// solver) and the scalars gravity_m_s2 and seed. A key left out keeps the nominal default of the
// rig model (rig_sim::Msp25Config, docs/rig_model.md); the bundled configs spell out every key
// with its unit.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "rig_sim/msp25_config.hpp"

namespace YAML {
class Node;
}  // namespace YAML

namespace rigloop::services {

// Parses YAML text. `source` names it in messages (a file path, "<string>").
// @throws std::invalid_argument with a one-line message "<source>: ..." naming the key for an
//         unknown key, a value of the wrong type, an out-of-range value (Msp25Config::Validate),
//         a model other than msp25, or malformed YAML (with its line).
rig_sim::Msp25Config ParseRigConfig(const std::string& yaml_text, const std::string& source);

// The same from the document that text parses to (LoadSimulatedRigConfig parses a file once).
rig_sim::Msp25Config ParseRigConfig(const YAML::Node& root, const std::string& source);

// Reads and parses a file. @throws std::invalid_argument as above, or if it cannot be read.
rig_sim::Msp25Config LoadRigConfig(const std::string& path);

// The rig a campaign directory's rig.yaml states (RigConfigYaml wrote it: every key). A file
// without solver.max_order or solver.spool_substeps was written before they were keys, when the
// MSP25 ran on BDF order 5 and two spool substeps: those, not today's defaults (4 and 1), are
// its values, so that a campaign started then resumes on the rig it ran on. *completed (when
// not null) tells whether a key was filled in so. @throws std::invalid_argument as LoadRigConfig.
rig_sim::Msp25Config LoadRecordedRigConfig(const std::string& path, bool* completed = nullptr);

// Sets the one key `key` (a dotted path of RigConfigKeys()) of `config` from a YAML scalar, as the
// loader does (the road-simulator loader reuses it for its actuators' sections). Returns false
// when the key is not one of RigConfigKeys(). @throws std::invalid_argument for a bad value.
bool SetRigConfigKey(rig_sim::Msp25Config& config, const std::string& key,
                     const YAML::Node& value);

// Every key the loader accepts, as dotted paths ("valve.damping_ratio"), in file order.
std::vector<std::string> RigConfigKeys();

// A number as YAML scalar text that parses back to the same double (17 significant digits):
// the form of RigConfigValues and RoadRigConfigValues.
std::string ConfigNumberText(double value);

// Every key with its value in `config`, as YAML scalar text that parses back to the same value.
std::vector<std::pair<std::string, std::string>> RigConfigValues(const rig_sim::Msp25Config& config);

// The whole config as YAML (every key, nested as in config/rigs/*.yaml): what a campaign
// directory keeps as rig.yaml, so that it states the rig that ran. ParseRigConfig reads it back
// to an identical config.
std::string RigConfigYaml(const rig_sim::Msp25Config& config);

// Every key whose values differ, as "limits.stroke_m is 0.12 in one and 0.1 in the other",
// joined by "; "; empty when the configs are the same.
std::string RigConfigDifference(const rig_sim::Msp25Config& a, const rig_sim::Msp25Config& b);

}  // namespace rigloop::services
