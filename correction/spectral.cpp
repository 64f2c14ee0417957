#include "correction/spectral.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <unsupported/Eigen/FFT>

namespace rigloop::correction {
namespace {

bool IsFastLength(Eigen::Index m) {
  if (m % 4 != 0) return false;
  for (Eigen::Index p : {2, 3, 5}) {
    while (m % p == 0) m /= p;
  }
  return m == 1;
}

void RequireFftLength(Eigen::Index fft_length) {
  if (fft_length < 4 || fft_length % 4 != 0) {
    throw std::invalid_argument("FFT length must be a positive multiple of 4, got " +
                                std::to_string(fft_length));
  }
}

}  // namespace

Eigen::Index FastFftLength(Eigen::Index min_length) {
  if (min_length < 1) throw std::invalid_argument("FFT length must be >= 1");
  Eigen::Index m = std::max<Eigen::Index>(4, min_length);
  while (!IsFastLength(m)) ++m;
  return m;
}

FrequencyGrid FrequencyGrid::ForRecord(Eigen::Index record_length, Eigen::Index pad_samples) {
  if (record_length < 2) {
    throw std::invalid_argument("record length must be >= 2 samples, got " +
                                std::to_string(record_length));
  }
  if (pad_samples < 0) throw std::invalid_argument("pad_samples must be >= 0");
  FrequencyGrid grid;
  grid.record_length = record_length;
  grid.fft_length = FastFftLength(record_length + pad_samples);
  const Eigen::Index bins = grid.fft_length / 2 + 1;
  grid.omega = Eigen::VectorXd::LinSpaced(bins, 0.0, std::numbers::pi);
  return grid;
}

Eigen::VectorXd FrequencyGrid::FrequenciesHz(double sample_rate_hz) const {
  return omega * (sample_rate_hz / (2.0 * std::numbers::pi));
}

Eigen::VectorXcd RealFft(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index fft_length) {
  RequireFftLength(fft_length);
  if (x.size() > fft_length) {
    throw std::invalid_argument("signal of " + std::to_string(x.size()) +
                                " samples is longer than the FFT length " +
                                std::to_string(fft_length));
  }
  std::vector<double> padded(static_cast<std::size_t>(fft_length), 0.0);
  for (Eigen::Index i = 0; i < x.size(); ++i) padded[static_cast<std::size_t>(i)] = x[i];
  Eigen::VectorXcd spectrum(fft_length / 2 + 1);
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  fft.fwd(spectrum.data(), padded.data(), fft_length);
  return spectrum;
}

Eigen::VectorXd InverseRealFft(const Eigen::VectorXcd& spectrum, Eigen::Index fft_length,
                               Eigen::Index output_length) {
  RequireFftLength(fft_length);
  if (spectrum.size() != fft_length / 2 + 1) {
    throw std::invalid_argument("half spectrum must have M/2 + 1 = " +
                                std::to_string(fft_length / 2 + 1) + " bins, got " +
                                std::to_string(spectrum.size()));
  }
  if (output_length < 0 || output_length > fft_length) {
    throw std::invalid_argument("output length out of range");
  }
  // The real inverse ignores the imaginary parts of the DC and Nyquist bins, as it should.
  std::vector<double> out(static_cast<std::size_t>(fft_length));
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  fft.inv(out.data(), spectrum.data(), fft_length);
  return Eigen::Map<const Eigen::VectorXd>(out.data(), output_length);
}

Eigen::VectorXd FilterOnGrid(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXcd& h,
                             Eigen::Index fft_length) {
  if (h.size() != fft_length / 2 + 1) {
    throw std::invalid_argument("filter response must have M/2 + 1 bins");
  }
  const Eigen::VectorXcd spectrum = RealFft(x, fft_length).cwiseProduct(h);
  return InverseRealFft(spectrum, fft_length, x.size());
}

Eigen::VectorXd CosineBandMask(const Eigen::VectorXd& frequencies_hz, double low_hz, double high_hz,
                               double transition_hz) {
  if (!(transition_hz >= 0) || !std::isfinite(transition_hz)) {
    throw std::invalid_argument("band transition must be finite and >= 0 Hz");
  }
  if (!(high_hz > std::max(low_hz, 0.0)) || !std::isfinite(high_hz)) {
    throw std::invalid_argument("band upper edge " + std::to_string(high_hz) +
                                " Hz must exceed the lower edge " + std::to_string(low_hz) + " Hz");
  }
  auto edge = [transition_hz](double distance_outside) {
    // 1 at the edge, 0 at transition_hz outside it.
    if (distance_outside <= 0) return 1.0;
    if (transition_hz <= 0 || distance_outside >= transition_hz) return 0.0;
    return 0.5 * (1.0 + std::cos(std::numbers::pi * distance_outside / transition_hz));
  };
  Eigen::VectorXd mask(frequencies_hz.size());
  for (Eigen::Index i = 0; i < frequencies_hz.size(); ++i) {
    const double f = frequencies_hz[i];
    double w = edge(f - high_hz);
    if (low_hz > 0) w *= edge(low_hz - f);
    mask[i] = w;
  }
  return mask;
}

}  // namespace rigloop::correction
