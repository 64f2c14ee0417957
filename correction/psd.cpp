#include "correction/psd.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "correction/spectral.hpp"

namespace rigloop::correction {

PsdEstimate EstimatePsdWelch(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                             const WelchOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("Welch options: " + error);
  if (!x.allFinite()) throw std::invalid_argument("PSD: the signal holds NaN or inf");
  if (!(sample_rate_hz > 0)) throw std::invalid_argument("PSD: sample rate must be > 0");
  const Eigen::Index m = options.segment_length;
  if (x.size() < m) {
    throw std::invalid_argument("PSD: " + std::to_string(x.size()) +
                                " samples are fewer than one segment of " + std::to_string(m));
  }
  const Eigen::Index hop = options.Hop();
  const Eigen::VectorXd window = options.Window();
  const Eigen::Index bins = m / 2 + 1;
  PsdEstimate psd;
  psd.density = Eigen::VectorXd::Zero(bins);
  for (Eigen::Index start = 0; start + m <= x.size(); start += hop) {
    psd.density += RealFft(x.segment(start, m).cwiseProduct(window), m).cwiseAbs2();
    ++psd.segments;
  }
  psd.density /= static_cast<double>(psd.segments) * sample_rate_hz * window.squaredNorm();
  psd.density.segment(1, bins - 2) *= 2.0;
  psd.frequency_hz = Eigen::VectorXd::LinSpaced(bins, 0.0, 0.5 * sample_rate_hz);
  return psd;
}

}  // namespace rigloop::correction
