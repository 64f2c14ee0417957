// Test helpers for correction/option_fields: a CorrectionOptions with every field valid and
// different from its default, and the options as (name, text) pairs in VisitFields' order, so
// that two options compare field by field with the field's name in the failure message.
#pragma once

#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "correction/option_fields.hpp"

namespace rigloop::testing {

inline correction::CorrectionOptions NonDefaultCorrectionOptions() {
  correction::CorrectionOptions o;
  o.gain = 0.7;
  o.tolerance_percent = 0.35;
  o.stall_threshold = 0.05;
  o.max_iterations = 7;
  o.max_consecutive_rollbacks = 3;
  o.gain_reduction = 0.25;
  o.scatter_band = 2.5;
  o.floor_replays = 3;
  o.initial_drive = correction::InitialDrive::kReference;
  o.evaluation_begin_s = 1.5;
  o.evaluation_end_s = 12.25;
  o.safety.taper_s = 0.75;
  o.safety.margin = 0.05;
  o.safety.policy = correction::SafetyPolicy::kScale;  // not the default (clip)
  o.learning.mode = correction::LearningMode::kNone;
  o.learning.forgetting = 0.6;
  o.learning.smoothing_bins = 4;
  o.learning.prior_std = 0.25;
  o.learning.step_gain = 0.9;
  o.learning.origin = correction::LearningOrigin::kAlways;
  o.learning.origin_drift_limit = 6.0;
  o.learning.origin_step_gain = 0.8;
  o.learning.frames = correction::LearningOrigin::kAlways;
  o.learning.frame_s = 3.0;
  o.learning.frame_smoothing_bins = 1;
  o.learning.frame_floor = 0.05;
  o.learning.measured_step = correction::LearningOrigin::kSteady;
  o.learning.measured_step_target = 0.9;
  o.learning.measured_window_s = 0.5;
  o.nonlinear.use = correction::LearningOrigin::kAlways;
  o.nonlinear.taps = 2;
  o.nonlinear.velocity_1_m_s = 0.004;
  o.nonlinear.velocity_2_m_s = 0.05;
  o.nonlinear.iterations = 5;
  o.nonlinear.step_gain = 0.6;
  o.nonlinear.ridge = 1e-4;
  o.nonlinear.linear = correction::NonlinearLinearPart::kLearned;
  o.nonlinear.corrections = 2;
  o.change.use = correction::LearningOrigin::kSteady;
  o.change.taps_before = 2;
  o.change.taps_after = 16;
  o.change.velocity_1_m_s = 0.003;
  o.change.velocity_2_m_s = 0.03;
  o.change.knee_1_m_s = 0.07;
  o.change.knee_2_m_s = 0.3;
  o.change.ridge = 0.1;
  o.change.step_gain = 0.8;
  o.change.corrections = 3;
  return o;
}

// Doubles to 17 significant digits (exact for a round trip), enums by ToString.
inline std::vector<std::pair<std::string, std::string>> FieldTexts(
    const correction::CorrectionOptions& options) {
  std::vector<std::pair<std::string, std::string>> out;
  correction::VisitFields(options, [&out](const char* name, const auto& field) {
    std::ostringstream text;
    text.precision(17);
    if constexpr (std::is_enum_v<std::decay_t<decltype(field)>>) {
      text << correction::ToString(field);
    } else {
      text << field;
    }
    out.emplace_back(name, text.str());
  });
  return out;
}

}  // namespace rigloop::testing
