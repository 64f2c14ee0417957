// Linear-interpolation resampling of a uniformly sampled signal, for a drive file written at
// another rate than the rig's when the user asks for it (`rigloop simulate --resample`). The
// resampled signal is what the drive check then sees: nothing is resampled silently.
//   y_k = x(t_k), t_k = k / to_hz, k = 0 .. floor((N - 1) to_hz / from_hz),
// with x(t) the straight line between the neighbouring samples of x (no overshoot: y stays in
// the convex hull of x, and its one-sided differences never exceed those of x in m/s).
#pragma once

#include <Eigen/Core>

namespace rigloop::core {

// @throws std::invalid_argument if x is empty or either rate is not finite and > 0.
Eigen::VectorXd ResampleLinear(const Eigen::Ref<const Eigen::VectorXd>& x, double from_hz,
                               double to_hz);

}  // namespace rigloop::core
