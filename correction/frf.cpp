#include "correction/frf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace rigloop::correction {
namespace {

// Linear interpolation of a table on a uniform grid 0 .. (bins-1) df, clamped at the ends.
template <typename Vector>
Vector Interpolate(const Vector& table, double df, const Eigen::VectorXd& f) {
  Vector out(f.size());
  const Eigen::Index last = table.size() - 1;
  for (Eigen::Index i = 0; i < f.size(); ++i) {
    const double x = std::clamp(f[i] / df, 0.0, static_cast<double>(last));
    const Eigen::Index k = std::min<Eigen::Index>(static_cast<Eigen::Index>(x), last);
    const double t = x - static_cast<double>(k);
    out[i] = k < last ? table[k] * (1.0 - t) + table[k + 1] * t : table[last];
  }
  return out;
}

}  // namespace

bool WelchOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (segment_length < 8 || segment_length % 4 != 0) {
    return fail("segment_length must be a multiple of 4 and >= 8");
  }
  if (!(overlap >= 0 && overlap < 1)) return fail("overlap must lie in [0, 1)");
  return true;
}

Eigen::Index WelchOptions::Hop() const {
  return std::max<Eigen::Index>(
      1, static_cast<Eigen::Index>(std::lround(segment_length * (1.0 - overlap))));
}

Eigen::VectorXd WelchOptions::Window() const {
  Eigen::VectorXd window(segment_length);
  for (Eigen::Index i = 0; i < segment_length; ++i) {
    window[i] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                      static_cast<double>(segment_length)));
  }
  return window;
}

FrfEstimate EstimateFrfH1(const Eigen::Ref<const Eigen::VectorXd>& u,
                          const Eigen::Ref<const Eigen::VectorXd>& y, double sample_rate_hz,
                          const WelchOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("Welch options: " + error);
  if (u.size() != y.size()) {
    throw std::invalid_argument("FRF: input (" + std::to_string(u.size()) + ") and output (" +
                                std::to_string(y.size()) + ") differ in length");
  }
  if (!u.allFinite() || !y.allFinite()) throw std::invalid_argument("FRF: data hold NaN or inf");
  if (!(sample_rate_hz > 0)) throw std::invalid_argument("FRF: sample rate must be > 0");
  const Eigen::Index m = options.segment_length;
  if (u.size() < m) {
    throw std::invalid_argument("FRF: " + std::to_string(u.size()) +
                                " samples are fewer than one segment of " + std::to_string(m));
  }
  const Eigen::Index hop = options.Hop();
  const Eigen::VectorXd window = options.Window();
  const Eigen::Index bins = m / 2 + 1;
  Eigen::VectorXd suu = Eigen::VectorXd::Zero(bins);
  Eigen::VectorXd syy = Eigen::VectorXd::Zero(bins);
  Eigen::VectorXcd syu = Eigen::VectorXcd::Zero(bins);
  Eigen::Index count = 0;
  for (Eigen::Index start = 0; start + m <= u.size(); start += hop) {
    const Eigen::VectorXcd uf = RealFft(u.segment(start, m).cwiseProduct(window), m);
    const Eigen::VectorXcd yf = RealFft(y.segment(start, m).cwiseProduct(window), m);
    suu += uf.cwiseAbs2();
    syy += yf.cwiseAbs2();
    syu += yf.cwiseProduct(uf.conjugate());
    ++count;
  }
  if (!(suu.maxCoeff() > 0)) throw std::invalid_argument("FRF: the input has no power");
  FrfEstimate frf;
  frf.sample_rate_hz = sample_rate_hz;
  frf.segments = count;
  frf.frequency_hz = Eigen::VectorXd::LinSpaced(bins, 0.0, 0.5 * sample_rate_hz);
  frf.response.resize(bins);
  frf.coherence.resize(bins);
  const double tiny = 1e-300;
  for (Eigen::Index k = 0; k < bins; ++k) {
    frf.response[k] = suu[k] > tiny ? syu[k] / suu[k] : std::complex<double>(0.0, 0.0);
    const double denominator = suu[k] * syy[k];
    frf.coherence[k] = denominator > tiny ? std::min(1.0, std::norm(syu[k]) / denominator) : 0.0;
  }
  return frf;
}

FrequencyResponseFn TabulatedResponse(const FrfEstimate& frf) {
  if (frf.response.size() < 2) throw std::invalid_argument("FRF table has fewer than 2 bins");
  const double df = frf.frequency_hz[1] - frf.frequency_hz[0];
  const double fs = frf.sample_rate_hz;
  Eigen::VectorXcd table = frf.response;
  return [table, df, fs](const Eigen::VectorXd& omega) {
    const Eigen::VectorXd f = omega * (fs / (2.0 * std::numbers::pi));
    return Interpolate(table, df, f);
  };
}

WeightFn CoherenceWeight(const FrfEstimate& frf, double threshold) {
  if (!(threshold > 0 && threshold < 1)) {
    throw std::invalid_argument("coherence threshold must lie in (0, 1)");
  }
  if (frf.coherence.size() < 2) throw std::invalid_argument("FRF table has fewer than 2 bins");
  const double df = frf.frequency_hz[1] - frf.frequency_hz[0];
  const double fs = frf.sample_rate_hz;
  Eigen::VectorXd good = (frf.coherence.array() >= threshold).cast<double>();
  return [good, df, fs](const Eigen::VectorXd& omega) {
    const Eigen::VectorXd f = omega * (fs / (2.0 * std::numbers::pi));
    return Interpolate(good, df, f);
  };
}

}  // namespace rigloop::correction
