// Tracking-error metrics of one replay, over an evaluation window [begin, end) of the record:
//   e_rel = 100 ||r - y|| / ||r||  (percent, 2-norms over the window),
//   peak error = max |r - y| over the window, drive peak = max |u| over the whole drive. SI units.
#pragma once

#include <Eigen/Core>

namespace rigloop::correction {

struct EvaluationWindow {
  Eigen::Index begin = 0;
  Eigen::Index end = 0;  // exclusive
  Eigen::Index size() const { return end - begin; }
};

// Everything but `taper_samples` at each end. @throws std::invalid_argument if nothing is left.
EvaluationWindow WindowWithoutTaper(Eigen::Index record_length, Eigen::Index taper_samples);

struct IterationMetrics {
  double rel_rms_error_percent = 0.0;
  double peak_error_m = 0.0;
  double drive_peak_m = 0.0;
};

// @throws std::invalid_argument if r, y, u differ in length, the window is outside the record or
//         empty, y is not finite, or ||r|| over the window is 0.
IterationMetrics ComputeMetrics(const Eigen::Ref<const Eigen::VectorXd>& reference,
                                const Eigen::Ref<const Eigen::VectorXd>& response,
                                const Eigen::Ref<const Eigen::VectorXd>& drive,
                                const EvaluationWindow& window);

}  // namespace rigloop::correction
