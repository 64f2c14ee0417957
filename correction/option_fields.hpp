// The fields of CorrectionOptions, listed once. Everything that reads or writes the options by
// name visits them here: the campaign settings reader (YAML `correction.<name>`,
// services/config/campaign_config.cpp) and the session state text (`options.<name>`,
// SerializeSessionState / DeserializeSessionState). A new option is one line in VisitFields (its
// default, unit and check stay in CorrectionOptions); the static_asserts below stop the build if
// a member is added to CorrectionOptions or DriveSafetyOptions and not listed.
#pragma once

#include <concepts>
#include <string>
#include <type_traits>

#include "correction/correction_session.hpp"
#include "correction/drive_safety.hpp"

namespace rigloop::correction {

// Calls visit(name, field) once per field of `options`, in this fixed order (the order of the
// session state text). `name` is a const char* ("gain", nested options dotted: "safety.policy");
// `field` is a reference (const if `options` is) to a double, an int, an InitialDrive, a
// SafetyPolicy, a LearningMode, a LearningOrigin or a NonlinearLinearPart. Units and ranges: CorrectionOptions and DriveSafetyOptions.
template <typename Options, typename Visitor>
  requires std::same_as<std::remove_const_t<Options>, CorrectionOptions>
void VisitFields(Options& options, Visitor&& visit) {
  visit("gain", options.gain);
  visit("tolerance_percent", options.tolerance_percent);
  visit("stall_threshold", options.stall_threshold);
  visit("max_iterations", options.max_iterations);
  visit("max_consecutive_rollbacks", options.max_consecutive_rollbacks);
  visit("gain_reduction", options.gain_reduction);
  visit("scatter_band", options.scatter_band);
  visit("floor_replays", options.floor_replays);
  visit("initial_drive", options.initial_drive);
  visit("evaluation_begin_s", options.evaluation_begin_s);
  visit("evaluation_end_s", options.evaluation_end_s);
  visit("safety.taper_s", options.safety.taper_s);
  visit("safety.margin", options.safety.margin);
  visit("safety.policy", options.safety.policy);
  visit("learning.mode", options.learning.mode);
  visit("learning.forgetting", options.learning.forgetting);
  visit("learning.smoothing_bins", options.learning.smoothing_bins);
  visit("learning.prior_std", options.learning.prior_std);
  visit("learning.step_gain", options.learning.step_gain);
  visit("learning.origin", options.learning.origin);
  visit("learning.origin_drift_limit", options.learning.origin_drift_limit);
  visit("learning.origin_step_gain", options.learning.origin_step_gain);
  visit("learning.frames", options.learning.frames);
  visit("learning.frame_s", options.learning.frame_s);
  visit("learning.frame_smoothing_bins", options.learning.frame_smoothing_bins);
  visit("learning.frame_floor", options.learning.frame_floor);
  visit("learning.measured_step", options.learning.measured_step);
  visit("learning.measured_step_target", options.learning.measured_step_target);
  visit("learning.measured_window_s", options.learning.measured_window_s);
  visit("nonlinear.use", options.nonlinear.use);
  visit("nonlinear.taps", options.nonlinear.taps);
  visit("nonlinear.velocity_1_m_s", options.nonlinear.velocity_1_m_s);
  visit("nonlinear.velocity_2_m_s", options.nonlinear.velocity_2_m_s);
  visit("nonlinear.iterations", options.nonlinear.iterations);
  visit("nonlinear.step_gain", options.nonlinear.step_gain);
  visit("nonlinear.ridge", options.nonlinear.ridge);
  visit("nonlinear.linear", options.nonlinear.linear);
  visit("nonlinear.corrections", options.nonlinear.corrections);
  visit("change.use", options.change.use);
  visit("change.taps_before", options.change.taps_before);
  visit("change.taps_after", options.change.taps_after);
  visit("change.velocity_1_m_s", options.change.velocity_1_m_s);
  visit("change.velocity_2_m_s", options.change.velocity_2_m_s);
  visit("change.knee_1_m_s", options.change.knee_1_m_s);
  visit("change.knee_2_m_s", options.change.knee_2_m_s);
  visit("change.ridge", options.change.ridge);
  visit("change.step_gain", options.change.step_gain);
  visit("change.corrections", options.change.corrections);
}

// The enum fields by name, one spelling for every reader: *value = the enum named `name`.
// @throws std::invalid_argument for an unknown name (the message lists the known ones).
inline void FromString(const std::string& name, InitialDrive* value) {
  *value = InitialDriveFromString(name);
}
inline void FromString(const std::string& name, SafetyPolicy* value) {
  *value = SafetyPolicyFromString(name);
}
inline void FromString(const std::string& name, LearningMode* value) {
  *value = LearningModeFromString(name);
}
inline void FromString(const std::string& name, LearningOrigin* value) {
  *value = LearningOriginFromString(name);
}
inline void FromString(const std::string& name, NonlinearLinearPart* value) {
  *value = NonlinearLinearPartFromString(name);
}

namespace internal {
// The number of members of an aggregate: the most initialisers T{...} accepts (an AnyField
// converts to any member type, a nested aggregate included, so nothing is brace-elided).
struct AnyField {
  template <typename T>
  operator T() const;  // declared only: used in unevaluated contexts
};
template <typename T, typename... Fields>
consteval int AggregateFieldCount() {
  if constexpr (requires { T{Fields{}..., AnyField{}}; }) {
    return AggregateFieldCount<T, Fields..., AnyField>();
  } else {
    return static_cast<int>(sizeof...(Fields));
  }
}
}  // namespace internal

// 11 fields of CorrectionOptions + `safety`, `learning`, `nonlinear` and `change`, whose fields
// are listed as safety.*, learning.*, nonlinear.* and change.*.
static_assert(internal::AggregateFieldCount<CorrectionOptions>() == 15,
              "CorrectionOptions changed: list every field in VisitFields (option_fields.hpp)");
static_assert(internal::AggregateFieldCount<DriveSafetyOptions>() == 3,
              "DriveSafetyOptions changed: list every field in VisitFields (option_fields.hpp)");
static_assert(internal::AggregateFieldCount<LearningOptions>() == 15,
              "LearningOptions changed: list every field in VisitFields (option_fields.hpp)");
static_assert(internal::AggregateFieldCount<NonlinearModelOptions>() == 9,
              "NonlinearModelOptions changed: list every field in VisitFields (option_fields.hpp)");
static_assert(internal::AggregateFieldCount<ChangeBranchOptions>() == 10,
              "ChangeBranchOptions changed: list every field in VisitFields (option_fields.hpp)");

}  // namespace rigloop::correction
