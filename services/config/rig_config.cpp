#include "services/config/rig_config.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "services/config/yaml_keys.hpp"
#include "services/io/file_bytes.hpp"

namespace rigloop::services {

std::string ConfigNumberText(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

namespace {

using rig_sim::Msp25Config;
using Setter = std::function<void(Msp25Config&, const YAML::Node&, const std::string& key)>;
using Getter = std::function<std::string(const Msp25Config&)>;

struct Field {
  std::string key;
  Setter set;
  Getter get;  // the value as YAML scalar text that parses back to the same value
};

Field Double(const char* key, double Msp25Config::*m) {
  return {key,
          [m](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            c.*m = GetSetting<double>(n, k, "a number");
          },
          [m](const Msp25Config& c) { return ConfigNumberText(c.*m); }};
}

template <typename S>
Field Double(const char* key, S Msp25Config::*section, double S::*m) {
  return {key,
          [section, m](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            (c.*section).*m = GetSetting<double>(n, k, "a number");
          },
          [section, m](const Msp25Config& c) { return ConfigNumberText((c.*section).*m); }};
}

template <typename S>
Field Bool(const char* key, S Msp25Config::*section, bool S::*m) {
  return {key,
          [section, m](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            (c.*section).*m = GetSetting<bool>(n, k, "true or false");
          },
          [section, m](const Msp25Config& c) {
            return std::string((c.*section).*m ? "true" : "false");
          }};
}

template <typename S>
Field Int(const char* key, S Msp25Config::*section, int S::*m) {
  return {key,
          [section, m](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            (c.*section).*m = GetSetting<int>(n, k, "an integer");
          },
          [section, m](const Msp25Config& c) { return std::to_string((c.*section).*m); }};
}

// A field of one disturbance block (disturbances.<block>.<name>): bool, int or double.
template <typename S, typename T>
Field Disturbance(const char* key, S Msp25Config::Disturbances::*block, T S::*m) {
  return {key,
          [block, m](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            T& value = (c.disturbances.*block).*m;
            if constexpr (std::is_same_v<T, bool>) {
              value = GetSetting<bool>(n, k, "true or false");
            } else if constexpr (std::is_same_v<T, int>) {
              value = GetSetting<int>(n, k, "an integer");
            } else {
              value = GetSetting<double>(n, k, "a number");
            }
          },
          [block, m](const Msp25Config& c) {
            const T& value = (c.disturbances.*block).*m;
            if constexpr (std::is_same_v<T, bool>) {
              return std::string(value ? "true" : "false");
            } else if constexpr (std::is_same_v<T, int>) {
              return std::to_string(value);
            } else {
              return ConfigNumberText(value);
            }
          }};
}

Field ChannelField(const char* key, Msp25Config::Channel Msp25Config::Transducers::*channel,
                   int which) {
  return {key,
          [channel, which](Msp25Config& c, const YAML::Node& n, const std::string& k) {
            Msp25Config::Channel& ch = c.transducers.*channel;
            if (which == 0) ch.range = GetSetting<double>(n, k, "a number");
            if (which == 1) ch.bits = GetSetting<int>(n, k, "an integer");
            if (which == 2) ch.noise_std = GetSetting<double>(n, k, "a number");
          },
          [channel, which](const Msp25Config& c) {
            const Msp25Config::Channel& ch = c.transducers.*channel;
            if (which == 1) return std::to_string(ch.bits);
            return ConfigNumberText(which == 0 ? ch.range : ch.noise_std);
          }};
}

const std::vector<Field>& Fields() {
  using C = Msp25Config;
  static const std::vector<Field> fields = {
      {"model",
       [](C&, const YAML::Node& n, const std::string& k) {
         const auto model = GetSetting<std::string>(n, k, "a string");
         // A road simulator's models are read by road_rig_config; a command that reads this
         // file takes an MSP25 (node bridge, node standin-controller).
         const std::string line = " (line " + std::to_string(n.Mark().line + 1) + ")";
         if (model == "two_post_halfcar" || model == "four_poster") {
           throw std::invalid_argument("model: '" + model +
                                       "' is a road simulator; this command takes an MSP25 rig "
                                       "(model: msp25)" + line);
         }
         if (model != "msp25") {
           throw std::invalid_argument("model: unknown model '" + model +
                                       "' (expected msp25; two_post_halfcar or four_poster for a "
                                       "road simulator)" + line);
         }
       },
       [](const C&) { return std::string("msp25"); }},
      {"rig_id",
       [](C& c, const YAML::Node& n, const std::string& k) {
         c.rig_id = GetSetting<std::string>(n, k, "a string");
       },
       [](const C& c) { return c.rig_id; }},
      Double("limits.stroke_m", &C::limits, &core::RigLimits::stroke_m),
      Double("limits.velocity_m_s", &C::limits, &core::RigLimits::velocity_m_s),
      Double("limits.acceleration_m_s2", &C::limits, &core::RigLimits::acceleration_m_s2),
      Double("limits.force_n", &C::limits, &core::RigLimits::force_n),
      Double("rates.controller_hz", &C::rates, &C::Rates::controller_hz),
      Double("rates.output_hz", &C::rates, &C::Rates::output_hz),
      Double("supply.supply_pressure_pa", &C::supply, &C::Supply::supply_pressure_pa),
      Double("supply.return_pressure_pa", &C::supply, &C::Supply::return_pressure_pa),
      Double("valve.rated_flow_m3_s", &C::valve, &C::Valve::rated_flow_m3_s),
      Double("valve.rated_pressure_drop_pa", &C::valve, &C::Valve::rated_pressure_drop_pa),
      Double("valve.natural_frequency_hz", &C::valve, &C::Valve::natural_frequency_hz),
      Double("valve.damping_ratio", &C::valve, &C::Valve::damping_ratio),
      Double("valve.rate_limit_per_s", &C::valve, &C::Valve::rate_limit_per_s),
      Double("valve.underlap", &C::valve, &C::Valve::underlap),
      Double("valve.transition_pressure_pa", &C::valve, &C::Valve::transition_pressure_pa),
      Double("actuator.bore_m", &C::actuator, &C::Actuator::bore_m),
      Double("actuator.rod_m", &C::actuator, &C::Actuator::rod_m),
      Double("actuator.stroke_m", &C::actuator, &C::Actuator::stroke_m),
      Double("actuator.dead_volume_m3", &C::actuator, &C::Actuator::dead_volume_m3),
      Double("actuator.moving_mass_kg", &C::actuator, &C::Actuator::moving_mass_kg),
      Double("oil.bulk_modulus_pa", &C::oil, &C::Oil::bulk_modulus_pa),
      Double("oil.density_kg_m3", &C::oil, &C::Oil::density_kg_m3),
      Double("oil.air_fraction", &C::oil, &C::Oil::air_fraction),
      Double("oil.atmospheric_pressure_pa", &C::oil, &C::Oil::atmospheric_pressure_pa),
      Double("leakage.cross_piston_m3_s_pa", &C::leakage, &C::Leakage::cross_piston_m3_s_pa),
      Bool("bypass.open", &C::bypass, &C::Bypass::open),
      Double("bypass.orifice_diameter_m", &C::bypass, &C::Bypass::orifice_diameter_m),
      Double("bypass.discharge_coefficient", &C::bypass, &C::Bypass::discharge_coefficient),
      Double("friction.coulomb_n", &C::friction, &C::Friction::coulomb_n),
      Double("friction.static_n", &C::friction, &C::Friction::static_n),
      Double("friction.stribeck_velocity_m_s", &C::friction, &C::Friction::stribeck_velocity_m_s),
      Double("friction.viscous_n_s_m", &C::friction, &C::Friction::viscous_n_s_m),
      Double("friction.smoothing_velocity_m_s", &C::friction, &C::Friction::smoothing_velocity_m_s),
      Bool("damper.present", &C::damper, &C::Damper::present),
      Double("damper.rebound_low_n_s_m", &C::damper, &C::Damper::rebound_low_n_s_m),
      Double("damper.rebound_high_n_s_m", &C::damper, &C::Damper::rebound_high_n_s_m),
      Double("damper.rebound_knee_m_s", &C::damper, &C::Damper::rebound_knee_m_s),
      Double("damper.compression_low_n_s_m", &C::damper, &C::Damper::compression_low_n_s_m),
      Double("damper.compression_high_n_s_m", &C::damper, &C::Damper::compression_high_n_s_m),
      Double("damper.compression_knee_m_s", &C::damper, &C::Damper::compression_knee_m_s),
      Double("damper.blend_velocity_m_s", &C::damper, &C::Damper::blend_velocity_m_s),
      Double("damper.hysteresis_lag_s", &C::damper, &C::Damper::hysteresis_lag_s),
      Double("damper.gas_pressure_pa", &C::damper, &C::Damper::gas_pressure_pa),
      Double("damper.gas_rod_m", &C::damper, &C::Damper::gas_rod_m),
      Double("damper.gas_volume_m3", &C::damper, &C::Damper::gas_volume_m3),
      Double("damper.gas_polytropic_index", &C::damper, &C::Damper::gas_polytropic_index),
      Double("end_stops.stiffness_n_m", &C::end_stops, &C::EndStops::stiffness_n_m),
      Double("end_stops.damping_n_s_m", &C::end_stops, &C::EndStops::damping_n_s_m),
      Double("end_stops.margin_m", &C::end_stops, &C::EndStops::margin_m),
      Double("gravity_m_s2", &C::gravity_m_s2),
      Double("controller.proportional_per_m", &C::controller, &C::Controller::proportional_per_m),
      Double("controller.integral_per_m_s", &C::controller, &C::Controller::integral_per_m_s),
      Double("controller.derivative_s_per_m", &C::controller, &C::Controller::derivative_s_per_m),
      Double("controller.derivative_filter_hz", &C::controller,
             &C::Controller::derivative_filter_hz),
      Double("controller.feedforward_gain_per_m", &C::controller,
             &C::Controller::feedforward_gain_per_m),
      Double("controller.feedforward_highpass_hz", &C::controller,
             &C::Controller::feedforward_highpass_hz),
      ChannelField("transducers.displacement.range", &C::Transducers::displacement, 0),
      ChannelField("transducers.displacement.bits", &C::Transducers::displacement, 1),
      ChannelField("transducers.displacement.noise_std", &C::Transducers::displacement, 2),
      ChannelField("transducers.force.range", &C::Transducers::force, 0),
      ChannelField("transducers.force.bits", &C::Transducers::force, 1),
      ChannelField("transducers.force.noise_std", &C::Transducers::force, 2),
      Double("transducers.anti_alias_cutoff_ratio", &C::transducers,
             &C::Transducers::anti_alias_cutoff_ratio),
      {"seed",
       [](C& c, const YAML::Node& n, const std::string& k) {
         c.seed = GetSetting<std::uint64_t>(n, k, "a non-negative integer");
       },
       [](const C& c) { return std::to_string(c.seed); }},
      Disturbance("disturbances.supply_ripple.enabled", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::enabled),
      Disturbance("disturbances.supply_ripple.pistons", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::pistons),
      Disturbance("disturbances.supply_ripple.shaft_speed_rpm", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::shaft_speed_rpm),
      Disturbance("disturbances.supply_ripple.fundamental_pa", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::fundamental_pa),
      Disturbance("disturbances.supply_ripple.second_harmonic_pa", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::second_harmonic_pa),
      Disturbance("disturbances.supply_ripple.third_harmonic_pa", &C::Disturbances::supply_ripple,
                  &C::SupplyRipple::third_harmonic_pa),
      Disturbance("disturbances.supply_drift.enabled", &C::Disturbances::supply_drift,
                  &C::SupplyDrift::enabled),
      Disturbance("disturbances.supply_drift.amplitude_pa", &C::Disturbances::supply_drift,
                  &C::SupplyDrift::amplitude_pa),
      Disturbance("disturbances.supply_drift.period_s", &C::Disturbances::supply_drift,
                  &C::SupplyDrift::period_s),
      Disturbance("disturbances.mains_pickup.enabled", &C::Disturbances::mains_pickup,
                  &C::MainsPickup::enabled),
      Disturbance("disturbances.mains_pickup.frequency_hz", &C::Disturbances::mains_pickup,
                  &C::MainsPickup::frequency_hz),
      Disturbance("disturbances.mains_pickup.displacement_m", &C::Disturbances::mains_pickup,
                  &C::MainsPickup::displacement_m),
      Disturbance("disturbances.mains_pickup.force_n", &C::Disturbances::mains_pickup,
                  &C::MainsPickup::force_n),
      Disturbance("disturbances.frame.enabled", &C::Disturbances::frame,
                  &C::FrameResonance::enabled),
      Disturbance("disturbances.frame.mass_kg", &C::Disturbances::frame,
                  &C::FrameResonance::mass_kg),
      Disturbance("disturbances.frame.stiffness_n_m", &C::Disturbances::frame,
                  &C::FrameResonance::stiffness_n_m),
      Disturbance("disturbances.frame.damping_ratio", &C::Disturbances::frame,
                  &C::FrameResonance::damping_ratio),
      Double("solver.relative_tolerance", &C::solver, &C::Solver::relative_tolerance),
      Double("solver.max_step_s", &C::solver, &C::Solver::max_step_s),
      Int("solver.max_order", &C::solver, &C::Solver::max_order),
      Int("solver.spool_substeps", &C::solver, &C::Solver::spool_substeps),
      Bool("solver.libm_functions", &C::solver, &C::Solver::libm_functions),
      {"solver.formulation",
       [](C& c, const YAML::Node& n, const std::string& k) {
         const auto text = GetSetting<std::string>(n, k, "cascade or monolithic");
         try {
           c.solver.formulation = rig_sim::SolverFormulationFromString(text);
         } catch (const std::invalid_argument&) {
           BadSetting(n, k, "expected cascade or monolithic");
         }
       },
       [](const C& c) { return std::string(rig_sim::ToString(c.solver.formulation)); }},
  };
  return fields;
}

const Field* FindField(const std::string& key) {
  for (const Field& f : Fields()) {
    if (f.key == key) return &f;
  }
  return nullptr;
}

void Walk(Msp25Config& config, const YAML::Node& map, const std::string& prefix) {
  for (const auto& entry : map) {
    const std::string name = entry.first.as<std::string>();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const YAML::Node& value = entry.second;
    if (value.IsMap()) {
      Walk(config, value, key);
      continue;
    }
    const Field* field = FindField(key);
    if (field == nullptr) {
      throw std::invalid_argument("unknown key '" + key + "' (line " +
                                  std::to_string(entry.first.Mark().line + 1) + ")");
    }
    field->set(config, value, key);
  }
}

}  // namespace

rig_sim::Msp25Config ParseRigConfig(const std::string& yaml_text, const std::string& source) {
  return ParseRigConfig(ParseYaml(yaml_text, source), source);
}

rig_sim::Msp25Config ParseRigConfig(const YAML::Node& root, const std::string& source) {
  Msp25Config config;
  try {
    if (!root.IsMap()) throw std::invalid_argument("expected a map of rig parameters");
    RequireUniqueKeys(root);
    Walk(config, root, "");
    std::string error;
    if (!config.Validate(&error)) throw std::invalid_argument(error);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  return config;
}

bool SetRigConfigKey(rig_sim::Msp25Config& config, const std::string& key,
                     const YAML::Node& value) {
  const Field* field = FindField(key);
  if (field == nullptr) return false;
  field->set(config, value, key);
  return true;
}

rig_sim::Msp25Config LoadRigConfig(const std::string& path) {
  return ParseRigConfig(io::ReadTextFile(path, "rig config"), path);
}

rig_sim::Msp25Config LoadRecordedRigConfig(const std::string& path, bool* completed) {
  // The integrator's settings in code before they were keys (issue 17, sixth and eighth passes).
  constexpr int kOlderMaxOrder = 5;
  constexpr int kOlderSpoolSubsteps = 2;
  constexpr bool kOlderLibmFunctions = true;
  const YAML::Node root = ParseYaml(io::ReadTextFile(path, "rig config"), path);
  Msp25Config config = ParseRigConfig(root, path);
  const YAML::Node solver = root["solver"];
  const auto absent = [&solver](const char* key) { return !solver.IsMap() || !solver[key]; };
  bool filled = false;
  if (absent("max_order")) {
    config.solver.max_order = kOlderMaxOrder;
    filled = true;
  }
  if (absent("spool_substeps")) {
    config.solver.spool_substeps = kOlderSpoolSubsteps;
    filled = true;
  }
  if (absent("libm_functions")) {
    config.solver.libm_functions = kOlderLibmFunctions;
    filled = true;
  }
  if (completed != nullptr) *completed = filled;
  return config;
}

std::vector<std::pair<std::string, std::string>> RigConfigValues(
    const rig_sim::Msp25Config& config) {
  std::vector<std::pair<std::string, std::string>> values;
  for (const Field& f : Fields()) values.emplace_back(f.key, f.get(config));
  return values;
}

std::string RigConfigYaml(const rig_sim::Msp25Config& config) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::vector<std::string> open;  // the sections the emitter is inside
  for (const auto& [key, value] : RigConfigValues(config)) {
    std::vector<std::string> path;
    std::string::size_type from = 0, dot;
    while ((dot = key.find('.', from)) != std::string::npos) {
      path.push_back(key.substr(from, dot - from));
      from = dot + 1;
    }
    std::size_t common = 0;
    while (common < open.size() && common < path.size() && open[common] == path[common]) ++common;
    for (std::size_t i = open.size(); i > common; --i) out << YAML::EndMap;
    open.resize(common);
    for (std::size_t i = common; i < path.size(); ++i) {
      out << YAML::Key << path[i] << YAML::Value << YAML::BeginMap;
      open.push_back(path[i]);
    }
    out << YAML::Key << key.substr(from) << YAML::Value << value;
  }
  for (std::size_t i = 0; i < open.size(); ++i) out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string RigConfigDifference(const rig_sim::Msp25Config& a, const rig_sim::Msp25Config& b) {
  const auto va = RigConfigValues(a), vb = RigConfigValues(b);
  std::string differences;
  for (std::size_t i = 0; i < va.size(); ++i) {
    if (va[i].second != vb[i].second) {
      differences += (differences.empty() ? "" : "; ") + va[i].first + " is " + va[i].second +
                     " in one and " + vb[i].second + " in the other";
    }
  }
  return differences;
}

std::vector<std::string> RigConfigKeys() {
  std::vector<std::string> keys;
  for (const Field& f : Fields()) keys.push_back(f.key);
  return keys;
}

}  // namespace rigloop::services
