#include "services/config/campaign_config.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "correction/option_fields.hpp"
#include "services/config/yaml_keys.hpp"
#include "services/io/file_bytes.hpp"

namespace rigloop::services {
namespace {

using Setter = std::function<void(CampaignSettings&, const YAML::Node&, const std::string& key)>;

template <typename Fn>
Setter Number(Fn field) {
  return [field](CampaignSettings& s, const YAML::Node& n, const std::string& k) {
    field(s) = GetSetting<double>(n, k, "a number");
  };
}

template <typename Fn>
Setter Integer(Fn field) {
  return [field](CampaignSettings& s, const YAML::Node& n, const std::string& k) {
    field(s) = GetSetting<long long>(n, k, "an integer");
  };
}

template <typename Fn>
Setter Flag(Fn field) {
  return [field](CampaignSettings& s, const YAML::Node& n, const std::string& k) {
    field(s) = GetSetting<bool>(n, k, "true or false");
  };
}

// An enum from its name, through the type's FromString (which throws on unknown names).
template <typename Fn, typename Parse>
Setter Named(Fn field, Parse parse) {
  return [field, parse](CampaignSettings& s, const YAML::Node& n, const std::string& k) {
    const std::string text = GetSetting<std::string>(n, k, "a name");
    try {
      field(s) = parse(text);
    } catch (const std::invalid_argument& e) {
      BadSetting(n, k, e.what());
    }
  };
}

const std::map<std::string, Setter>& Setters() {
  using S = CampaignSettings;
  static const std::map<std::string, Setter> setters = {
      {"method", Named([](S& s) -> auto& { return s.method; }, CorrectionMethodFromString)},
      {"candidates",
       [](S& s, const YAML::Node& n, const std::string& k) {
         if (!n.IsSequence() || n.size() == 0) {
           BadSetting(n, k, "expected a non-empty list of specs");
         }
         s.candidates.clear();
         for (const auto& item : n) {
           s.candidates.push_back(GetSetting<std::string>(item, k, "a spec"));
         }
       }},
      {"noise_seed", Integer([](S& s) -> auto& { return s.noise_seed; })},
      {"measurement_noise_rms_m",
       Number([](S& s) -> auto& { return s.measurement_noise_rms_m; })},
      {"update_model", Flag([](S& s) -> auto& { return s.update_model; })},
      // identification run
      {"identification.excitation",
       Named([](S& s) -> auto& { return s.excitation.kind; }, correction::ExcitationKindFromString)},
      {"identification.duration_s", Number([](S& s) -> auto& { return s.excitation.duration_s; })},
      {"identification.level_m", Number([](S& s) -> auto& { return s.excitation.level_m; })},
      {"identification.level_kind",
       Named([](S& s) -> auto& { return s.excitation.level_kind; }, correction::LevelKindFromString)},
      {"identification.band_low_hz",
       Number([](S& s) -> auto& { return s.excitation.band_low_hz; })},
      {"identification.band_high_hz",
       Number([](S& s) -> auto& { return s.excitation.band_high_hz; })},
      {"identification.transition_hz",
       Number([](S& s) -> auto& { return s.excitation.transition_hz; })},
      {"identification.taper_s", Number([](S& s) -> auto& { return s.excitation.taper_s; })},
      {"identification.seed", Integer([](S& s) -> auto& { return s.excitation.seed; })},
      {"identification.prbs_order", Integer([](S& s) -> auto& { return s.excitation.prbs_order; })},
      {"identification.prbs_clock_divider",
       Integer([](S& s) -> auto& { return s.excitation.prbs_clock_divider; })},
      {"identification.trajectory",
       Named([](S& s) -> auto& { return s.trajectory; }, TrajectoryIdentificationFromString)},
      {"identification.trajectory_level_m",
       Number([](S& s) -> auto& { return s.trajectory_level_m; })},
      {"identification.trajectory_drift_limit",
       Number([](S& s) -> auto& { return s.trajectory_drift_limit; })},
      {"identification.estimation_fraction",
       Number([](S& s) -> auto& { return s.estimation_fraction; })},
      {"identification.detrend",
       [](S& s, const YAML::Node& n, const std::string& k) {
         s.detrend = GetSetting<std::string>(n, k, "none, mean or linear");
         if (s.detrend != "none" && s.detrend != "mean" && s.detrend != "linear") {
           BadSetting(n, k, "expected none, mean or linear");
         }
       }},
      // inverse
      {"inverse.band_low_hz", Number([](S& s) -> auto& { return s.inverse.band_low_hz; })},
      {"inverse.band_high_hz", Number([](S& s) -> auto& { return s.inverse.band_high_hz; })},
      {"inverse.transition_hz", Number([](S& s) -> auto& { return s.inverse.transition_hz; })},
      {"inverse.regularisation", Number([](S& s) -> auto& { return s.inverse.regularisation; })},
      {"inverse.q_high_hz", Number([](S& s) -> auto& { return s.inverse.q_high_hz; })},
      {"inverse.q_transition_hz", Number([](S& s) -> auto& { return s.inverse.q_transition_hz; })},
      {"inverse.pad_samples", Integer([](S& s) -> auto& { return s.inverse.pad_samples; })},
      {"inverse.harmonics.use",
       Named([](S& s) -> auto& { return s.harmonics; }, correction::LearningOriginFromString)},
      {"inverse.harmonics.ratio", Number([](S& s) -> auto& { return s.harmonic_band.ratio; })},
      {"inverse.harmonics.band_width_hz",
       Number([](S& s) -> auto& { return s.harmonic_band.band_width_hz; })},
      {"inverse.harmonics.max_hz", Number([](S& s) -> auto& { return s.harmonic_band.max_hz; })},
      {"inverse.harmonics.level_m", Number([](S& s) -> auto& { return s.harmonics_level_m; })},
      {"inverse.harmonics.from_hz", Number([](S& s) -> auto& { return s.harmonics_from_hz; })},
      // the FRF of the identification run (frf method, convergence check)
      {"frf.segment_length", Integer([](S& s) -> auto& { return s.welch.segment_length; })},
      {"frf.overlap", Number([](S& s) -> auto& { return s.welch.overlap; })},
      {"frf.coherence_threshold", Number([](S& s) -> auto& { return s.coherence_threshold; })},
  };
  return setters;
}

// A correction option from YAML, by its kind (the fields: correction::VisitFields).
void ReadOption(const YAML::Node& n, const std::string& k, double& field) {
  field = GetSetting<double>(n, k, "a number");
}
void ReadOption(const YAML::Node& n, const std::string& k, int& field) {
  const long long value = GetSetting<long long>(n, k, "an integer");
  if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
    BadSetting(n, k, "out of range");
  }
  field = static_cast<int>(value);
}
template <typename Enum>
  requires std::is_enum_v<Enum>
void ReadOption(const YAML::Node& n, const std::string& k, Enum& field) {
  const std::string text = GetSetting<std::string>(n, k, "a name");
  try {
    correction::FromString(text, &field);
  } catch (const std::invalid_argument& e) {
    BadSetting(n, k, e.what());
  }
}

// `correction.<name>` for every field of correction::VisitFields; false if `key` is none.
bool SetCorrectionOption(CampaignSettings& settings, const YAML::Node& node,
                         const std::string& key) {
  constexpr std::string_view kPrefix = "correction.";
  if (key.compare(0, kPrefix.size(), kPrefix) != 0) return false;
  const std::string_view name = std::string_view(key).substr(kPrefix.size());
  bool found = false;
  correction::VisitFields(settings.correction, [&](const char* field_name, auto& field) {
    if (found || name != field_name) return;
    found = true;
    ReadOption(node, key, field);
  });
  return found;
}

void Walk(const YAML::Node& node, const std::string& prefix, CampaignSettings& settings) {
  for (const auto& entry : node) {
    const std::string key = prefix + entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    if (auto it = Setters().find(key); it != Setters().end()) {
      it->second(settings, value, key);
    } else if (SetCorrectionOption(settings, value, key)) {
      // a correction option, by correction::VisitFields' list
    } else if (value.IsMap()) {
      Walk(value, key + ".", settings);
    } else {
      throw std::invalid_argument("unknown campaign setting '" + key + "' (line " +
                                  std::to_string(entry.first.Mark().line + 1) + ")");
    }
  }
}

}  // namespace

std::vector<std::string> CampaignSettingKeys() {
  std::vector<std::string> keys;
  for (const auto& [key, setter] : Setters()) keys.push_back(key);
  correction::CorrectionOptions options;
  correction::VisitFields(options, [&keys](const char* name, auto&) {
    keys.push_back(std::string("correction.") + name);
  });
  return keys;
}

CampaignSettings ParseCampaignSettings(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = ParseYaml(yaml_text);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  CampaignSettings settings;
  if (root.IsNull()) return settings;
  if (!root.IsMap()) throw std::invalid_argument(source + ": expected a mapping of settings");
  try {
    RequireUniqueKeys(root);
    Walk(root, "", settings);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  std::string error;
  if (!settings.Validate(&error)) {
    throw std::invalid_argument(source + ": " + WithKeyLine(root, error));
  }
  // The excitation's checks that do not depend on the rig's rate (the campaign sets it), here so
  // that they name the file: identification.duration_s: 0.5 was refused by the campaign as
  // "excitation options: taper_s must be ...", naming neither the file nor the section.
  correction::ExcitationOptions excitation = settings.excitation;
  excitation.sample_rate_hz = 1e9;  // no rate-dependent bound fails here; the campaign checks them
  if (!excitation.Validate(&error)) {
    throw std::invalid_argument(source + ": " + WithKeyLine(root, "identification: " + error));
  }
  return settings;
}

CampaignSettings LoadCampaignSettings(const std::string& path) {
  return ParseCampaignSettings(io::ReadTextFile(path, "campaign config"), path);
}

}  // namespace rigloop::services
