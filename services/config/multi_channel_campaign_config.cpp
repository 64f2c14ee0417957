#include "services/config/multi_channel_campaign_config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "services/config/yaml_keys.hpp"

namespace rigloop::services {
namespace {

using Config = MultiChannelCampaignConfig;
using Setter = std::function<void(Config&, const YAML::Node&, const std::string& key)>;

template <typename Fn>
Setter Number(Fn field) {
  return [field](Config& c, const YAML::Node& n, const std::string& k) {
    field(c) = GetSetting<double>(n, k, "a number");
  };
}

// An integer field of any width, range-checked against it.
template <typename Fn>
Setter Integer(Fn field) {
  return [field](Config& c, const YAML::Node& n, const std::string& k) {
    auto& target = field(c);
    using T = std::remove_reference_t<decltype(target)>;
    if constexpr (std::is_unsigned_v<T>) {
      const long long value = GetSetting<long long>(n, k, "an integer >= 0");
      if (value < 0) BadSetting(n, k, "expected an integer >= 0");
      target = static_cast<T>(value);
    } else {
      const long long value = GetSetting<long long>(n, k, "an integer");
      if (value < static_cast<long long>(std::numeric_limits<T>::min()) ||
          value > static_cast<long long>(std::numeric_limits<T>::max())) {
        BadSetting(n, k, "out of range");
      }
      target = static_cast<T>(value);
    }
  };
}

template <typename Fn>
Setter Flag(Fn field) {
  return [field](Config& c, const YAML::Node& n, const std::string& k) {
    field(c) = GetSetting<bool>(n, k, "true or false");
  };
}

// An enum from its name, through the type's FromString (which throws on unknown names).
template <typename Fn, typename Parse>
Setter Named(Fn field, Parse parse) {
  return [field, parse](Config& c, const YAML::Node& n, const std::string& k) {
    const std::string text = GetSetting<std::string>(n, k, "a name");
    try {
      field(c) = parse(text);
    } catch (const std::invalid_argument& e) {
      BadSetting(n, k, e.what());
    }
  };
}

// A list of channel names; [] is allowed (the rig's default, ResolveMultiChannelChannels).
template <typename Fn>
Setter Names(Fn field) {
  return [field](Config& c, const YAML::Node& n, const std::string& k) {
    if (!n.IsSequence()) BadSetting(n, k, "expected a list of channel names");
    std::vector<std::string>& names = field(c);
    names.clear();
    for (const auto& item : n) names.push_back(GetSetting<std::string>(item, k, "a channel name"));
  };
}

// A text value (a file name).
template <typename Fn>
Setter Text(Fn field) {
  return [field](Config& c, const YAML::Node& n, const std::string& k) {
    field(c) = GetSetting<std::string>(n, k, "a file name");
  };
}

const std::map<std::string, Setter>& Setters() {
  static const std::map<std::string, Setter> setters = {
      {"method",
       Named(
           [](Config & c) -> auto& { return c.settings.method; }, MultiChannelMethodFromString)},
      {"drives", Names([](Config & c) -> auto& { return c.drives; })},
      {"controlled", Names([](Config & c) -> auto& { return c.settings.controlled; })},
      {"orders",
       [](Config& c, const YAML::Node& n, const std::string& k) {
         if (!n.IsSequence()) BadSetting(n, k, "expected a list of state-space orders");
         c.settings.orders.clear();
         for (const auto& item : n) {
           const long long order = GetSetting<long long>(item, k, "an integer order >= 0");
           if (order < 0 || order > 200) BadSetting(item, k, "expected an order in [0, 200]");
           c.settings.orders.push_back(static_cast<Eigen::Index>(order));
         }
       }},
      {"weighting", Named(
                        [](Config & c) -> auto& { return c.settings.weighting; },
                        [](const std::string& t) { return core::SubspaceWeightingFromString(t); })},
      {"coupling", Named(
                       [](Config & c) -> auto& { return c.settings.coupling; },
                       correction::CouplingModeFromString)},
      {"noise_seed", Integer([](Config & c) -> auto& { return c.settings.noise_seed; })},
      // identification run (every drive channel)
      {"identification.excitation",
       Named(
           [](Config & c) -> auto& { return c.settings.excitation.kind; },
           correction::ExcitationKindFromString)},
      {"identification.duration_s",
       Number([](Config & c) -> auto& { return c.settings.excitation.duration_s; })},
      {"identification.level_m",
       Number([](Config & c) -> auto& { return c.settings.excitation.level_m; })},
      {"identification.level_kind",
       Named(
           [](Config & c) -> auto& { return c.settings.excitation.level_kind; },
           correction::LevelKindFromString)},
      {"identification.band_low_hz",
       Number([](Config & c) -> auto& { return c.settings.excitation.band_low_hz; })},
      {"identification.band_high_hz",
       Number([](Config & c) -> auto& { return c.settings.excitation.band_high_hz; })},
      {"identification.transition_hz",
       Number([](Config & c) -> auto& { return c.settings.excitation.transition_hz; })},
      {"identification.taper_s",
       Number([](Config & c) -> auto& { return c.settings.excitation.taper_s; })},
      {"identification.seed",
       Integer([](Config & c) -> auto& { return c.settings.excitation.seed; })},
      {"identification.spectrum",
       Named(
           [](Config & c) -> auto& { return c.settings.excitation_shape.spectrum; },
           correction::ExcitationSpectrumFromString)},
      {"identification.corner_hz",
       Number([](Config & c) -> auto& { return c.settings.excitation_shape.corner_hz; })},
      {"identification.low_band_hz",
       Number([](Config & c) -> auto& { return c.settings.low_band_hz; })},
      {"identification.low_band_decimation",
       Integer([](Config & c) -> auto& { return c.settings.low_band_decimation; })},
      {"identification.low_band_orders",
       [](Config& c, const YAML::Node& n, const std::string& k) {
         if (!n.IsSequence()) BadSetting(n, k, "expected a list of state-space orders");
         c.settings.low_band_orders.clear();
         for (const auto& item : n) {
           const long long order = GetSetting<long long>(item, k, "an integer order >= 1");
           if (order < 1 || order > 200) BadSetting(item, k, "expected an order in [1, 200]");
           c.settings.low_band_orders.push_back(static_cast<Eigen::Index>(order));
         }
       }},
      // inverse
      {"inverse.band_low_hz",
       Number([](Config & c) -> auto& { return c.settings.inverse.band_low_hz; })},
      {"inverse.band_high_hz",
       Number([](Config & c) -> auto& { return c.settings.inverse.band_high_hz; })},
      {"inverse.transition_hz",
       Number([](Config & c) -> auto& { return c.settings.inverse.transition_hz; })},
      {"inverse.regularisation",
       Number([](Config & c) -> auto& { return c.settings.inverse.regularisation; })},
      {"inverse.q_high_hz",
       Number([](Config & c) -> auto& { return c.settings.inverse.q_high_hz; })},
      {"inverse.q_transition_hz",
       Number([](Config & c) -> auto& { return c.settings.inverse.q_transition_hz; })},
      {"inverse.pad_samples",
       Integer([](Config & c) -> auto& { return c.settings.inverse.pad_samples; })},
      // the H1 matrix of the identification run (frf method, convergence check)
      {"frf.segment_length",
       Integer([](Config & c) -> auto& { return c.settings.welch.segment_length; })},
      {"frf.overlap", Number([](Config & c) -> auto& { return c.settings.welch.overlap; })},
      {"frf.coherence_threshold",
       Number([](Config & c) -> auto& { return c.settings.coherence_threshold; })},
      // the session (correction::MultiChannelOptions)
      {"correction.gain", Number([](Config & c) -> auto& { return c.settings.correction.gain; })},
      {"correction.tolerance_percent",
       Number([](Config & c) -> auto& { return c.settings.correction.tolerance_percent; })},
      {"correction.stall_threshold",
       Number([](Config & c) -> auto& { return c.settings.correction.stall_threshold; })},
      {"correction.max_iterations",
       Integer([](Config & c) -> auto& { return c.settings.correction.max_iterations; })},
      {"correction.max_consecutive_rollbacks", Integer([](Config & c) -> auto& {
         return c.settings.correction.max_consecutive_rollbacks;
       })},
      {"correction.gain_reduction",
       Number([](Config & c) -> auto& { return c.settings.correction.gain_reduction; })},
      {"correction.initial_drive",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.initial_drive; },
           correction::InitialDriveFromString)},
      {"correction.initial_around_reference",
       Flag([](Config & c) -> auto& { return c.settings.correction.initial_around_reference; })},
      {"correction.evaluation_begin_s",
       Number([](Config & c) -> auto& { return c.settings.correction.evaluation_begin_s; })},
      {"correction.evaluation_end_s",
       Number([](Config & c) -> auto& { return c.settings.correction.evaluation_end_s; })},
      {"correction.safety.taper_s",
       Number([](Config & c) -> auto& { return c.settings.correction.safety.taper_s; })},
      {"correction.safety.margin",
       Number([](Config & c) -> auto& { return c.settings.correction.safety.margin; })},
      {"correction.safety.policy",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.safety.policy; },
           correction::SafetyPolicyFromString)},
      {"correction.model", Named(
                               [](Config & c) -> auto& { return c.settings.vehicle_model.model; },
                               CorrectionModelFromString)},
      {"correction.vehicle_model.file",
       Text([](Config & c) -> auto& { return c.settings.vehicle_model.file; })},
      {"correction.vehicle_model.fit_linearisations",
       Integer([](Config & c) -> auto& { return c.settings.vehicle_model.fit_linearisations; })},
      {"correction.vehicle_model.fit_duration_s",
       Number([](Config & c) -> auto& { return c.settings.vehicle_model.fit_duration_s; })},
      {"correction.vehicle_model.fit_threads",
       Integer([](Config & c) -> auto& { return c.settings.vehicle_model.fit_threads; })},
      {"correction.vehicle_model.inner_iterations",
       Integer([](Config & c) -> auto& { return c.settings.vehicle_model.inner_iterations; })},
      {"correction.vehicle_model.refit",
       Named(
           [](Config & c) -> auto& { return c.settings.vehicle_model.refit; },
           VehicleRefitFromString)},
      {"correction.vehicle_model.refit_linearisations",
       Integer([](Config & c) -> auto& { return c.settings.vehicle_model.refit_linearisations; })},
      {"correction.learning.mode",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.learning.mode; },
           correction::MatrixLearningModeFromString)},
      {"correction.learning.forgetting",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.forgetting; })},
      {"correction.learning.smoothing_bins",
       Integer([](Config & c) -> auto& { return c.settings.correction.learning.smoothing_bins; })},
      {"correction.learning.prior_std",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.prior_std; })},
      {"correction.learning.prior",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.learning.prior; },
           correction::MatrixLearningPriorFromString)},
      {"correction.learning.prior_std_min",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.prior_std_min; })},
      {"correction.learning.noise",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.learning.noise; },
           correction::MatrixLearningNoiseFromString)},
      {"correction.learning.step_gain",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.step_gain; })},
      {"correction.learning.step_gain_low",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.step_gain_low; })},
      {"correction.learning.step_gain_low_hz",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.step_gain_low_hz; })},
      {"correction.learning.step_gain_high",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.step_gain_high; })},
      {"correction.learning.step_gain_high_hz", Number([](Config & c) -> auto& {
         return c.settings.correction.learning.step_gain_high_hz;
       })},
      {"correction.learning.origin",
       Named(
           [](Config & c) -> auto& { return c.settings.correction.learning.origin; },
           correction::MatrixLearningOriginFromString)},
      {"correction.learning.origin_step_gain",
       Number([](Config & c) -> auto& { return c.settings.correction.learning.origin_step_gain; })},
      {"correction.learning.origin_error_limit_percent", Number([](Config & c) -> auto& {
         return c.settings.correction.learning.origin_error_limit_percent;
       })},
  };
  return setters;
}

void Walk(const YAML::Node& node, const std::string& prefix, Config& config) {
  for (const auto& entry : node) {
    const std::string key = prefix + entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    if (auto it = Setters().find(key); it != Setters().end()) {
      it->second(config, value, key);
    } else if (value.IsMap()) {
      Walk(value, key + ".", config);
    } else {
      throw std::invalid_argument(
          "unknown multi-channel campaign setting '" + key + "' (line " +
          std::to_string(entry.first.Mark().line + 1) +
          "; a road simulator's keys: config/campaigns/multi_axis_default.yaml)");
    }
  }
}

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

void RequireNoRepeat(const std::vector<std::string>& names, const char* what) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (names[i] == names[j]) {
        throw std::invalid_argument(std::string(what) + ": '" + names[i] + "' is named twice");
      }
    }
  }
}

}  // namespace

std::vector<std::string> MultiChannelCampaignSettingKeys() {
  std::vector<std::string> keys;
  for (const auto& [key, setter] : Setters()) keys.push_back(key);
  return keys;
}

MultiChannelCampaignConfig ParseMultiChannelCampaignConfig(const std::string& yaml_text,
                                                           const std::string& source) {
  YAML::Node root;
  try {
    root = ParseYaml(yaml_text);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  MultiChannelCampaignConfig config;
  // The rig decides the default channels; an empty list is "not given".
  config.settings.controlled.clear();
  if (root.IsNull()) return config;
  if (!root.IsMap()) throw std::invalid_argument(source + ": expected a mapping of settings");
  try {
    RequireUniqueKeys(root);
    Walk(root, "", config);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  // Every check that does not need the rig, here so that it names the file and the key's line
  // (a value out of range was "correction: gain must ..." without either).
  const auto refuse = [&](const std::string& error) {
    throw std::invalid_argument(source + ": " + WithKeyLine(root, error));
  };
  std::string error;
  if (!config.settings.correction.Validate(&error)) refuse("correction: " + error);
  if (!config.settings.welch.Validate(&error)) refuse("frf: " + error);
  if (!(config.settings.coherence_threshold > 0 && config.settings.coherence_threshold < 1)) {
    refuse("frf.coherence_threshold must lie in (0, 1)");
  }
  if (config.settings.method != MultiChannelMethod::kFrf && config.settings.orders.empty()) {
    refuse("orders: no state-space order given for method " + ToString(config.settings.method));
  }
  // The rest of the settings' own checks, with the controlled channels (the rig's when none are
  // named) stood in for; their names are the settings' fields, mapped to the file's sections.
  MultiChannelCampaignSettings checked = config.settings;
  if (checked.controlled.empty()) checked.controlled = {"the rig's"};
  // The vehicle model's file is read by the front end (LoadVehicleModel): here only named.
  if (checked.vehicle_model.model == CorrectionModel::kNonlinear) {
    if (checked.vehicle_model.file.empty()) {
      refuse(
          "correction.vehicle_model.file: correction.model nonlinear needs the vehicle model "
          "(a road-simulator rig YAML)");
    }
    checked.vehicle_model.start = rig_sim::RoadSimulatorConfig{};
  }
  if (!checked.Validate(&error)) {
    const std::string_view shape = "excitation_shape: ";
    if (error.compare(0, shape.size(), shape) == 0) {
      error = "identification: " + error.substr(shape.size());
    }
    refuse(error);
  }
  // The excitation's rate-independent checks (the campaign checks the rest at the rig's rate).
  correction::ExcitationOptions excitation = config.settings.excitation;
  excitation.sample_rate_hz = 1e9;
  if (!excitation.Validate(&error)) refuse("identification: " + error);
  return config;
}

void ResolveMultiChannelChannels(const rig_sim::MultiChannelPlant& plant,
                                 MultiChannelCampaignConfig* config) {
  std::vector<std::string> rig_drives, rig_responses;
  for (const auto& d : plant.drive_channels()) rig_drives.push_back(d.name);
  for (const auto& r : plant.response_channels()) rig_responses.push_back(r.name);
  if (config->drives.empty()) config->drives = rig_drives;
  RequireNoRepeat(config->drives, "drives");
  for (const std::string& name : config->drives) {
    if (std::find(rig_drives.begin(), rig_drives.end(), name) == rig_drives.end()) {
      throw std::invalid_argument("drives: the rig " + plant.rig_id() + " has no drive channel '" +
                                  name + "' (it has " + Join(rig_drives) + ")");
    }
  }
  std::vector<std::string>& controlled = config->settings.controlled;
  if (controlled.empty()) {
    constexpr std::string_view kDrive = ".drive";
    for (const std::string& d : config->drives) {
      const bool suffixed = d.size() > kDrive.size() &&
                            d.compare(d.size() - kDrive.size(), kDrive.size(), kDrive) == 0;
      controlled.push_back((suffixed ? d.substr(0, d.size() - kDrive.size()) : d) +
                           ".displacement");
    }
  }
  RequireNoRepeat(controlled, "controlled");
  for (const std::string& name : controlled) {
    if (std::find(rig_responses.begin(), rig_responses.end(), name) == rig_responses.end()) {
      throw std::invalid_argument("controlled: the rig " + plant.rig_id() +
                                  " has no response channel '" + name + "' (it has " +
                                  Join(rig_responses) + ")");
    }
  }
  std::string error;
  if (!config->settings.Validate(&error)) throw std::invalid_argument(error);
}

}  // namespace rigloop::services
