#include "correction/measured_step.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace rigloop::correction {
namespace {

Eigen::Index Windows(Eigen::Index length, Eigen::Index window_samples) {
  return (length + window_samples - 1) / window_samples;
}

}  // namespace

Eigen::VectorXd MeasuredStepGains(const Eigen::Ref<const Eigen::VectorXd>& predicted,
                                  const Eigen::Ref<const Eigen::VectorXd>& measured,
                                  Eigen::Index window_samples, double target, double fallback) {
  const Eigen::Index n = predicted.size();
  if (n == 0 || measured.size() != n) {
    throw std::invalid_argument("measured step: the predicted and measured changes differ in length");
  }
  if (!predicted.allFinite() || !measured.allFinite()) {
    throw std::invalid_argument("measured step: a change is not finite");
  }
  if (window_samples < 1) throw std::invalid_argument("measured step: a window needs >= 1 sample");
  if (!(target > 0 && target <= 1) || !(fallback > 0 && fallback <= 1)) {
    throw std::invalid_argument("measured step: target and fallback must lie in (0, 1]");
  }
  const Eigen::Index windows = Windows(n, window_samples);
  Eigen::VectorXd power(windows), cross(windows);
  for (Eigen::Index w = 0; w < windows; ++w) {
    const Eigen::Index begin = w * window_samples;
    const Eigen::Index size = std::min(window_samples, n - begin);
    power[w] = predicted.segment(begin, size).squaredNorm();
    cross[w] = predicted.segment(begin, size).dot(measured.segment(begin, size));
  }
  const double strongest = power.maxCoeff();
  Eigen::VectorXd gains = Eigen::VectorXd::Constant(windows, fallback);
  for (Eigen::Index w = 0; w < windows; ++w) {
    if (!(power[w] > kMeasuredPowerFloor * strongest)) continue;
    const double rho = cross[w] / power[w];
    if (!(rho > 0)) continue;
    gains[w] = std::clamp(target / rho, kMinMeasuredGain, 1.0);
  }
  return gains;
}

Eigen::VectorXd GainProfile(const Eigen::VectorXd& gains, Eigen::Index window_samples,
                            Eigen::Index length) {
  if (gains.size() == 0 || window_samples < 1 || Windows(length, window_samples) != gains.size()) {
    throw std::invalid_argument("measured step: " + std::to_string(gains.size()) +
                                " window gains do not cover " + std::to_string(length) +
                                " samples in windows of " + std::to_string(window_samples));
  }
  const Eigen::Index windows = gains.size();
  auto centre = [&](Eigen::Index w) {
    const Eigen::Index begin = w * window_samples;
    return static_cast<double>(begin) +
           0.5 * static_cast<double>(std::min(window_samples, length - begin) - 1);
  };
  Eigen::VectorXd profile(length);
  Eigen::Index w = 0;
  for (Eigen::Index i = 0; i < length; ++i) {
    const double t = static_cast<double>(i);
    while (w + 1 < windows && centre(w + 1) <= t) ++w;
    if (t <= centre(0)) {
      profile[i] = gains[0];
    } else if (w + 1 >= windows) {
      profile[i] = gains[windows - 1];
    } else {
      const double a = (t - centre(w)) / (centre(w + 1) - centre(w));
      profile[i] = (1.0 - a) * gains[w] + a * gains[w + 1];
    }
  }
  return profile;
}

}  // namespace rigloop::correction
