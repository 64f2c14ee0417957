// Loading a multi-axis road simulator (config/rigs/two_post_halfcar.yaml, four_poster.yaml) into
// the plain rig_sim::RoadSimulatorConfig. `model:` (two_post_halfcar or four_poster, required)
// selects the layout and its nominal defaults; `rig_id`; the actuators' sections under the keys of
// an MSP25 rig YAML (limits, rates, supply, valve, actuator, oil, leakage, bypass, friction,
// end_stops, controller, transducers, gravity_m_s2, seed, solver.relative_tolerance,
// solver.max_step_s: services/config/rig_config.hpp); and the vehicle's: body.*, front.* and
// rear.* (with their damper.*), accelerometers.body.*, accelerometers.wheel.* and
// accelerometers.body_points (a list of {name, x_m[, y_m]}: body accelerometers at named points,
// none by default). A key left out keeps the layout's default; docs/rig_sim.md, "Multi-axis
// rigs", lists every key.
#pragma once

#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "rig_sim/msp25_config.hpp"
#include "rig_sim/road_simulator_config.hpp"

namespace YAML {
class Node;
}  // namespace YAML

namespace rigloop::services {

// Parses YAML text. `source` names it in messages.
// @throws std::invalid_argument with one line "<source>: ..." naming the key for an unknown key
//         (also an MSP25 key a road simulator has no use for: damper.*, disturbances.*,
//         solver.formulation; and roll-only keys on the half car), a value of the wrong type, an
//         out-of-range value (RoadSimulatorConfig::Validate), a missing or unknown model, a key
//         given twice, or malformed YAML (with its line).
rig_sim::RoadSimulatorConfig ParseRoadRigConfig(const std::string& yaml_text,
                                                const std::string& source);

// The same from the document that text parses to.
rig_sim::RoadSimulatorConfig ParseRoadRigConfig(const YAML::Node& root, const std::string& source);

// Reads and parses a file. @throws std::invalid_argument as above, or if it cannot be read.
rig_sim::RoadSimulatorConfig LoadRoadRigConfig(const std::string& path);

// Every key the loader accepts for the layout, as dotted paths.
std::vector<std::string> RoadRigConfigKeys(rig_sim::VehicleLayout layout);

// Every key of RoadRigConfigKeys(config.layout) with its value in `config`, in that order, as
// YAML scalar text that parses back to the same value (a key left out of a file shows its
// default, so two files that spell the same rig differently have the same values);
// accelerometers.body_points as one line of flow YAML ("[{name: driver_seat_rail, x_m: -0.2}]"),
// and left out when there is none (a rig without points has the values it had before the key).
std::vector<std::pair<std::string, std::string>> RoadRigConfigValues(
    const rig_sim::RoadSimulatorConfig& config);

// "fnv1a64:" and 16 hex digits: core::TextChecksum over the "key: value" lines of
// RoadRigConfigValues but rig_id (a node is found by its id, and --rig-id replaces a file's).
// What a road simulator's rig node announces in RigInfo.config_digest, so that a corrector can
// tell a rig file with another mass, damper, controller gain or seed from the rig it plays on
// (docs/process_graph.md, "A multi-channel corrector node"). Not a cryptographic hash: it
// catches a mistaken file, not a forged one.
std::string RoadRigConfigDigest(const rig_sim::RoadSimulatorConfig& config);
// The text RoadRigConfigDigest is taken over: "key: value\n" per key of RoadRigConfigValues but
// rig_id. What a rig node announces in RigInfo.config_values, so that a corrector whose file's
// digest differs names the key (FirstDifferingConfigKey).
std::string RoadRigConfigDigestText(const rig_sim::RoadSimulatorConfig& config);
// The first key whose line differs between two such texts, as "KEY is A on the node, B in the
// file" (a key one side lacks: "none"), with how many more differ; "" when none does.
std::string FirstDifferingConfigKey(const std::string& node_text, const std::string& file_text);

// True when the YAML file's `model:` names a road simulator (two_post_halfcar, four_poster):
// how the commands choose between the MSP25 and the multi-axis rigs. False for msp25, no model
// key, or a file that does not parse (LoadRigConfig then reports what is wrong).
bool IsRoadRigConfig(const std::string& path);

// A rig file of either kind, read and parsed once (`rigloop simulate`): the road simulator's
// config when IsRoadRigConfig(path) is true, else LoadRigConfig(path)'s, with the same messages.
// @throws std::invalid_argument as LoadRoadRigConfig or LoadRigConfig.
std::variant<rig_sim::Msp25Config, rig_sim::RoadSimulatorConfig> LoadSimulatedRigConfig(
    const std::string& path);

}  // namespace rigloop::services
