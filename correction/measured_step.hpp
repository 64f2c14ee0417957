// The gain of the next learned correction per time window, measured from the last step
// (docs/correction.md, "A step gain measured per time window"): a line search on the measured
// pair instead of the fixed learning.step_gain.
//
// A step du computed from the learned response G changed the response by the measured dy; the
// learned response predicts p = G du for it (after learning the pair, so the prediction the next
// step will rely on). Per window w of `window_samples` samples
//   rho_w = <dy, p>_w / <p, p>_w,      g_w = clamp(target / rho_w, kMinMeasuredGain, 1),
// rho_w being how much more (> 1) or less the rig responded to the step than G says: the next
// step, computed from G, in window w scaled by g_w removes `target` of the error there if the
// rig responds to it as it did to this one. A window whose predicted response is weaker than
// kMeasuredPowerFloor times the strongest window's, or whose rho_w is not > 0, gets `fallback`
// (learning.step_gain). On a logarithmic sweep a time window is a frequency window, so g_w is a
// step gain per band as well. Units: m, samples.
#pragma once

#include <Eigen/Core>

namespace rigloop::correction {

inline constexpr double kMinMeasuredGain = 0.25;
inline constexpr double kMeasuredPowerFloor = 1e-4;

// g_w for the windows [w * window_samples, (w + 1) * window_samples) covering the record (the
// last one shorter).
// @throws std::invalid_argument if the records differ in length or are empty or not finite,
//         window_samples < 1, or target / fallback do not lie in (0, 1].
Eigen::VectorXd MeasuredStepGains(const Eigen::Ref<const Eigen::VectorXd>& predicted,
                                  const Eigen::Ref<const Eigen::VectorXd>& measured,
                                  Eigen::Index window_samples, double target, double fallback);

// The per-sample gain of `gains` (one per window as above, of a record of `length` samples):
// linear between the windows' centres, constant beyond the first and the last centre, so that a
// weighted error has no step at a window's edge.
// @throws std::invalid_argument if gains is empty, window_samples < 1 or the windows do not cover
//         `length` samples exactly as MeasuredStepGains made them.
Eigen::VectorXd GainProfile(const Eigen::VectorXd& gains, Eigen::Index window_samples,
                            Eigen::Index length);

}  // namespace rigloop::correction
