#include "core/resample.hpp"

#include <cmath>
#include <stdexcept>

namespace rigloop::core {

Eigen::VectorXd ResampleLinear(const Eigen::Ref<const Eigen::VectorXd>& x, double from_hz,
                               double to_hz) {
  if (x.size() == 0) throw std::invalid_argument("cannot resample an empty signal");
  if (!(from_hz > 0 && std::isfinite(from_hz)) || !(to_hz > 0 && std::isfinite(to_hz))) {
    throw std::invalid_argument("resampling rates must be finite and > 0");
  }
  const double ratio = from_hz / to_hz;  // input samples per output sample
  const auto last = static_cast<Eigen::Index>(
      std::floor(static_cast<double>(x.size() - 1) / ratio + 1e-9));
  Eigen::VectorXd y(last + 1);
  for (Eigen::Index k = 0; k <= last; ++k) {
    const double position = static_cast<double>(k) * ratio;
    const auto i = std::min(static_cast<Eigen::Index>(position), x.size() - 1);
    const double frac = position - static_cast<double>(i);
    y[k] = i + 1 < x.size() ? x[i] + frac * (x[i + 1] - x[i]) : x[i];
  }
  return y;
}

}  // namespace rigloop::core
