#include "correction/error_metrics.hpp"

#include <stdexcept>
#include <string>

namespace rigloop::correction {

EvaluationWindow WindowWithoutTaper(Eigen::Index record_length, Eigen::Index taper_samples) {
  EvaluationWindow w{taper_samples, record_length - taper_samples};
  if (taper_samples < 0 || w.size() <= 0) {
    throw std::invalid_argument("evaluation window is empty: record of " +
                                std::to_string(record_length) + " samples, taper of " +
                                std::to_string(taper_samples) + " per end");
  }
  return w;
}

IterationMetrics ComputeMetrics(const Eigen::Ref<const Eigen::VectorXd>& reference,
                                const Eigen::Ref<const Eigen::VectorXd>& response,
                                const Eigen::Ref<const Eigen::VectorXd>& drive,
                                const EvaluationWindow& window) {
  const Eigen::Index n = reference.size();
  if (response.size() != n || drive.size() != n) {
    throw std::invalid_argument("metrics: reference (" + std::to_string(n) + "), response (" +
                                std::to_string(response.size()) + ") and drive (" +
                                std::to_string(drive.size()) + ") differ in length");
  }
  if (window.begin < 0 || window.end > n || window.size() <= 0) {
    throw std::invalid_argument("metrics: evaluation window outside the record");
  }
  if (!response.allFinite()) throw std::invalid_argument("metrics: response holds NaN or inf");
  const auto r = reference.segment(window.begin, window.size());
  const Eigen::VectorXd e = r - response.segment(window.begin, window.size());
  const double r_norm = r.norm();
  if (!(r_norm > 0)) throw std::invalid_argument("metrics: the reference is zero over the window");
  IterationMetrics m;
  m.rel_rms_error_percent = 100.0 * e.norm() / r_norm;
  m.peak_error_m = e.cwiseAbs().maxCoeff();
  m.drive_peak_m = drive.size() > 0 ? drive.cwiseAbs().maxCoeff() : 0.0;
  return m;
}

}  // namespace rigloop::correction
