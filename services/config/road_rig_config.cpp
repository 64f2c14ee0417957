#include "services/config/road_rig_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

#include "core/checksum.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/yaml_keys.hpp"
#include "services/io/file_bytes.hpp"

namespace rigloop::services {
namespace {

using rig_sim::RoadSimulatorConfig;
using rig_sim::VehicleLayout;
using Setter = std::function<void(RoadSimulatorConfig&, const YAML::Node&, const std::string&)>;
using Getter = std::function<std::string(const RoadSimulatorConfig&)>;

struct Field {
  std::string key;
  Setter set;
  Getter get;  // the value as YAML scalar text that parses back to the same value
  bool full_car_only = false;
};

// `get` is generic (`[](auto& c) -> auto& {...}`): the field of a config to set or to show.
template <typename Get>
Field Number(std::string key, Get get, bool full_car_only = false) {
  return {std::move(key),
          [get](RoadSimulatorConfig& c, const YAML::Node& n, const std::string& k) {
            get(c) = GetSetting<double>(n, k, "a number");
          },
          [get](const RoadSimulatorConfig& c) { return ConfigNumberText(get(c)); }, full_car_only};
}

void AddAxle(std::vector<Field>& fields, const std::string& name,
             RoadSimulatorConfig::Axle RoadSimulatorConfig::*axle) {
  using A = RoadSimulatorConfig::Axle;
  const auto member = [axle](double A::*m) {
    return [axle, m](auto& c) -> auto& { return (c.*axle).*m; };
  };
  const auto damper = [axle](double rig_sim::Msp25Config::Damper::*m) {
    return [axle, m](auto& c) -> auto& { return (c.*axle).damper.*m; };
  };
  fields.push_back(Number(name + ".unsprung_mass_kg", member(&A::unsprung_mass_kg)));
  fields.push_back(Number(name + ".spring_n_m", member(&A::spring_n_m)));
  fields.push_back(Number(name + ".tyre_stiffness_n_m", member(&A::tyre_stiffness_n_m)));
  fields.push_back(Number(name + ".tyre_damping_n_s_m", member(&A::tyre_damping_n_s_m)));
  fields.push_back(Number(name + ".anti_roll_bar_n_m", member(&A::anti_roll_bar_n_m), true));
  fields.push_back(Number(name + ".track_m", member(&A::track_m), true));
  using D = rig_sim::Msp25Config::Damper;
  fields.push_back(Number(name + ".damper.rebound_low_n_s_m", damper(&D::rebound_low_n_s_m)));
  fields.push_back(Number(name + ".damper.rebound_high_n_s_m", damper(&D::rebound_high_n_s_m)));
  fields.push_back(Number(name + ".damper.rebound_knee_m_s", damper(&D::rebound_knee_m_s)));
  fields.push_back(
      Number(name + ".damper.compression_low_n_s_m", damper(&D::compression_low_n_s_m)));
  fields.push_back(
      Number(name + ".damper.compression_high_n_s_m", damper(&D::compression_high_n_s_m)));
  fields.push_back(Number(name + ".damper.compression_knee_m_s", damper(&D::compression_knee_m_s)));
  fields.push_back(Number(name + ".damper.blend_velocity_m_s", damper(&D::blend_velocity_m_s)));
}

void AddAccelerometer(std::vector<Field>& fields, const std::string& name,
                      RoadSimulatorConfig::Accelerometer RoadSimulatorConfig::Accelerometers::*a) {
  fields.push_back(
      Number(name + ".range", [a](auto& c) -> auto& { return (c.accelerometers.*a).range; }));
  fields.push_back(
      {name + ".bits",
       [a](RoadSimulatorConfig& c, const YAML::Node& n, const std::string& k) {
         (c.accelerometers.*a).bits = GetSetting<int>(n, k, "an integer");
       },
       [a](const RoadSimulatorConfig& c) { return std::to_string((c.accelerometers.*a).bits); }});
  fields.push_back(Number(name + ".noise_std",
                          [a](auto& c) -> auto& { return (c.accelerometers.*a).noise_std; }));
}

// accelerometers.body_points: a list of maps {name, x_m[, y_m]} (y_m on the full car only).
// Shown as one line of flow YAML that parses back to the same points; an empty list is left out
// of RoadRigConfigValues, so a rig without points has the digest it had before the key.
constexpr const char* kBodyPointsKey = "accelerometers.body_points";

void SetBodyPoints(RoadSimulatorConfig& c, const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence()) BadSetting(n, key, "expected a list of {name, x_m, y_m} points");
  const bool full = c.layout == VehicleLayout::kFullCar;
  std::vector<RoadSimulatorConfig::BodyPoint> points;
  for (std::size_t p = 0; p < n.size(); ++p) {
    const YAML::Node item = n[p];
    const std::string at = key + "[" + std::to_string(p + 1) + "]";
    if (!item.IsMap()) BadSetting(item, at, "expected a map {name, x_m, y_m}");
    RoadSimulatorConfig::BodyPoint point;
    bool named = false, placed = false;
    for (const auto& entry : item) {
      const std::string field = entry.first.as<std::string>();
      const std::string line = " (line " + std::to_string(entry.first.Mark().line + 1) + ")";
      if (field == "name") {
        point.name = GetSetting<std::string>(entry.second, at + ".name", "a string");
        named = true;
      } else if (field == "x_m") {
        point.x_m = GetSetting<double>(entry.second, at + ".x_m", "a number");
        placed = true;
      } else if (field == "y_m" && full) {
        point.y_m = GetSetting<double>(entry.second, at + ".y_m", "a number");
      } else if (field == "y_m") {
        throw std::invalid_argument("key '" + at + ".y_m' is for the four_poster, not a " +
                                    ToString(c.layout) + line);
      } else {
        throw std::invalid_argument("unknown key '" + at + "." + field + "'" + line);
      }
    }
    if (!named || !placed) {
      throw std::invalid_argument(at + ": " + (named ? "x_m" : "name") + " missing (line " +
                                  std::to_string(item.Mark().line + 1) + ")");
    }
    points.push_back(std::move(point));
  }
  c.accelerometers.body_points = std::move(points);
}

std::string BodyPointsText(const RoadSimulatorConfig& c) {
  std::string text = "[";
  for (const RoadSimulatorConfig::BodyPoint& p : c.accelerometers.body_points) {
    if (text.size() > 1) text += ", ";
    text += "{name: " + p.name + ", x_m: " + ConfigNumberText(p.x_m);
    if (c.layout == VehicleLayout::kFullCar) text += ", y_m: " + ConfigNumberText(p.y_m);
    text += "}";
  }
  return text + "]";
}

// The vehicle's keys; the actuators' are the MSP25 loader's (ActuatorKey).
const std::vector<Field>& VehicleFields() {
  static const std::vector<Field> fields = [] {
    using C = RoadSimulatorConfig;
    std::vector<Field> f;
    f.push_back({"rig_id",
                 [](C& c, const YAML::Node& n, const std::string& k) {
                   c.rig_id = GetSetting<std::string>(n, k, "a string");
                   c.actuator.rig_id = c.rig_id;
                 },
                 [](const C& c) { return c.rig_id; }});
    f.push_back(
        Number("body.sprung_mass_kg", [](auto& c) -> auto& { return c.body.sprung_mass_kg; }));
    f.push_back(Number("body.pitch_inertia_kg_m2",
                       [](auto& c) -> auto& { return c.body.pitch_inertia_kg_m2; }));
    f.push_back(Number(
        "body.roll_inertia_kg_m2", [](auto& c) -> auto& { return c.body.roll_inertia_kg_m2; },
        true));
    f.push_back(Number("body.cg_to_front_axle_m",
                       [](auto& c) -> auto& { return c.body.cg_to_front_axle_m; }));
    f.push_back(Number("body.cg_to_rear_axle_m",
                       [](auto& c) -> auto& { return c.body.cg_to_rear_axle_m; }));
    AddAxle(f, "front", &C::front);
    AddAxle(f, "rear", &C::rear);
    AddAccelerometer(f, "accelerometers.body", &C::Accelerometers::body);
    AddAccelerometer(f, "accelerometers.wheel", &C::Accelerometers::wheel);
    f.push_back({kBodyPointsKey, SetBodyPoints, BodyPointsText});
    return f;
  }();
  return fields;
}

// The MSP25 keys that describe a road simulator's actuators: everything but the specimen, the
// disturbances, the formulation (the road simulators integrate as the cascade only), the BDF
// order, spool substeps and libm functions (measured on the MSP25 only: the road simulators keep
// order 5, 2 substeps and libm's tanh) and the identity, which are the rig's.
bool ActuatorKey(const std::string& key) {
  for (const char* excluded : {"model", "rig_id", "damper.", "disturbances.", "solver.formulation",
                               "solver.max_order", "solver.spool_substeps",
                               "solver.libm_functions"}) {
    const std::string prefix(excluded);
    if (key.compare(0, prefix.size(), prefix) == 0) return false;
  }
  for (const std::string& k : RigConfigKeys()) {
    if (k == key) return true;
  }
  return false;
}

void Walk(RoadSimulatorConfig& config, const YAML::Node& map, const std::string& prefix) {
  const bool full = config.layout == VehicleLayout::kFullCar;
  for (const auto& entry : map) {
    const std::string name = entry.first.as<std::string>();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const YAML::Node& value = entry.second;
    if (value.IsMap() && key != kBodyPointsKey) {
      Walk(config, value, key);
      continue;
    }
    if (key == "model") continue;  // read first
    const std::string line = " (line " + std::to_string(entry.first.Mark().line + 1) + ")";
    bool known = false;
    for (const Field& f : VehicleFields()) {
      if (f.key != key) continue;
      if (f.full_car_only && !full) {
        throw std::invalid_argument("key '" + key + "' is for the four_poster, not a " +
                                    ToString(config.layout) + line);
      }
      f.set(config, value, key);
      known = true;
      break;
    }
    if (!known && ActuatorKey(key)) known = SetRigConfigKey(config.actuator, key, value);
    if (!known) throw std::invalid_argument("unknown key '" + key + "'" + line);
  }
}

}  // namespace

rig_sim::RoadSimulatorConfig ParseRoadRigConfig(const std::string& yaml_text,
                                                const std::string& source) {
  return ParseRoadRigConfig(ParseYaml(yaml_text, source), source);
}

rig_sim::RoadSimulatorConfig ParseRoadRigConfig(const YAML::Node& root,
                                                const std::string& source) {
  RoadSimulatorConfig config;
  try {
    if (!root.IsMap()) throw std::invalid_argument("expected a map of rig parameters");
    RequireUniqueKeys(root);
    const YAML::Node model = root["model"];
    if (!model) {
      throw std::invalid_argument("model: missing (two_post_halfcar or four_poster)");
    }
    const std::string text = GetSetting<std::string>(model, "model", "a string");
    try {
      config = rig_sim::VehicleLayoutFromString(text) == VehicleLayout::kFullCar
                   ? rig_sim::FourPosterConfig()
                   : rig_sim::TwoPostHalfCarConfig();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("model: ") + e.what());
    }
    Walk(config, root, "");
    std::string error;
    if (!config.Validate(&error)) throw std::invalid_argument(error);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  return config;
}

rig_sim::RoadSimulatorConfig LoadRoadRigConfig(const std::string& path) {
  return ParseRoadRigConfig(io::ReadTextFile(path, "rig config"), path);
}

std::vector<std::pair<std::string, std::string>> RoadRigConfigValues(
    const rig_sim::RoadSimulatorConfig& config) {
  const bool full = config.layout == VehicleLayout::kFullCar;
  std::vector<std::pair<std::string, std::string>> values = {{"model", ToString(config.layout)}};
  for (const Field& f : VehicleFields()) {
    if (f.key == kBodyPointsKey && config.accelerometers.body_points.empty()) continue;
    if (!f.full_car_only || full) values.emplace_back(f.key, f.get(config));
  }
  for (auto& [key, value] : RigConfigValues(config.actuator)) {
    if (ActuatorKey(key)) values.emplace_back(std::move(key), std::move(value));
  }
  return values;
}

std::string RoadRigConfigDigestText(const rig_sim::RoadSimulatorConfig& config) {
  std::string text;
  for (const auto& [key, value] : RoadRigConfigValues(config)) {
    if (key != "rig_id") text += key + ": " + value + "\n";
  }
  return text;
}

std::string FirstDifferingConfigKey(const std::string& node_text, const std::string& file_text) {
  // key -> value of each "key: value" line, in the text's order.
  const auto lines = [](const std::string& text) {
    std::vector<std::pair<std::string, std::string>> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      const std::size_t colon = line.find(": ");
      if (colon == std::string::npos) continue;
      out.emplace_back(line.substr(0, colon), line.substr(colon + 2));
    }
    return out;
  };
  const auto node = lines(node_text), file = lines(file_text);
  const auto value_of = [](const std::vector<std::pair<std::string, std::string>>& kv,
                           const std::string& key) -> std::string {
    for (const auto& [k, v] : kv) {
      if (k == key) return v;
    }
    return "none";
  };
  std::string first;
  int differing = 0;
  const auto compare = [&](const std::string& key) {
    const std::string a = value_of(node, key), b = value_of(file, key);
    if (a == b) return;
    if (++differing == 1) first = key + " is " + a + " on the node, " + b + " in the file";
  };
  for (const auto& [key, value] : file) compare(key);
  for (const auto& [key, value] : node) {
    if (value_of(file, key) == "none") compare(key);
  }
  if (differing == 2) first += " (and 1 more key)";
  if (differing > 2) first += " (and " + std::to_string(differing - 1) + " more keys)";
  return first;
}

std::string RoadRigConfigDigest(const rig_sim::RoadSimulatorConfig& config) {
  const std::string text = RoadRigConfigDigestText(config);
  char digest[32];
  std::snprintf(digest, sizeof digest, "fnv1a64:%016llx",
                static_cast<unsigned long long>(core::TextChecksum(text)));
  return digest;
}

std::vector<std::string> RoadRigConfigKeys(rig_sim::VehicleLayout layout) {
  std::vector<std::string> keys = {"model"};
  for (const Field& f : VehicleFields()) {
    if (!f.full_car_only || layout == VehicleLayout::kFullCar) keys.push_back(f.key);
  }
  for (const std::string& k : RigConfigKeys()) {
    if (ActuatorKey(k)) keys.push_back(k);
  }
  return keys;
}

namespace {

bool IsRoadRigDocument(const YAML::Node& root) {
  if (!root.IsMap() || !root["model"] || !root["model"].IsScalar()) return false;
  const std::string model = root["model"].Scalar();
  return model == "two_post_halfcar" || model == "four_poster";
}

}  // namespace

bool IsRoadRigConfig(const std::string& path) {
  try {
    std::ifstream in(path);
    if (!in) return false;
    std::ostringstream text;
    text << in.rdbuf();
    return IsRoadRigDocument(YAML::Load(text.str()));
  } catch (const YAML::Exception&) {
    return false;
  }
}

std::variant<rig_sim::Msp25Config, rig_sim::RoadSimulatorConfig> LoadSimulatedRigConfig(
    const std::string& path) {
  // IsRoadRigConfig and then one of the loaders read and parsed the file twice (6.9 M
  // instructions of yaml-cpp for an MSP25 file: docs/performance.md, "Issue 17, fifth pass").
  // Both loaders start with the same read, so its errors come first here too; text that does not
  // parse is the MSP25 loader's to report, as IsRoadRigConfig's false sent it there.
  const std::string text = io::ReadTextFile(path, "rig config");
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return ParseRigConfig(text, path);
  }
  if (IsRoadRigDocument(root)) return ParseRoadRigConfig(root, path);
  return ParseRigConfig(root, path);
}

}  // namespace rigloop::services
