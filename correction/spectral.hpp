// The frequency-domain plumbing of the correction library: real FFTs of zero-padded records, the
// grid of bins the inverse is built on, and smooth band masks. Everything off-line works on one
// grid: a record of N samples is zero-padded to M >= N + pad samples (M a multiple of 4 whose only
// prime factors are 2, 3, 5) and described by the M/2 + 1 bins
//   omega_k = 2 pi k / M  [rad/sample],  f_k = k fs / M  [Hz],  k = 0 .. M/2.
// Filtering on this grid is circular over M samples; the padding keeps the causal and anti-causal
// tails of a (non-causal, off-line) filter out of the record.
#pragma once

#include <functional>

#include <Eigen/Core>

namespace rigloop::correction {

// G(e^{j omega}) sampled at the given normalised frequencies (rad/sample, 0 .. pi). This is how
// every model enters the correction library: a polynomial model's FrequencyResponseG, a state-space
// model's response, or an interpolated FRF table. Must return one value per frequency.
using FrequencyResponseFn = std::function<Eigen::VectorXcd(const Eigen::VectorXd& omega_rad_per_sample)>;

// The smallest M >= min_length with M % 4 == 0 and no prime factor other than 2, 3, 5.
// @throws std::invalid_argument if min_length < 1.
Eigen::Index FastFftLength(Eigen::Index min_length);

// The grid for a record of `record_length` samples padded by at least `pad_samples` zeros.
struct FrequencyGrid {
  Eigen::Index record_length = 0;  // N
  Eigen::Index fft_length = 0;     // M
  Eigen::VectorXd omega;           // M/2 + 1 bins, rad/sample

  // @throws std::invalid_argument if record_length < 2 or pad_samples < 0.
  static FrequencyGrid ForRecord(Eigen::Index record_length, Eigen::Index pad_samples);
  Eigen::Index bins() const { return omega.size(); }
  // Bin frequencies in Hz for the sample rate fs.
  Eigen::VectorXd FrequenciesHz(double sample_rate_hz) const;
};

// X_k = sum_{n<N} x_n e^{-j 2 pi k n / M}, k = 0 .. M/2 (x zero-padded to M).
// @pre x.size() <= fft_length, fft_length % 4 == 0. @throws std::invalid_argument otherwise.
Eigen::VectorXcd RealFft(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index fft_length);

// The first `output_length` samples of the inverse of a half spectrum X (M/2 + 1 bins):
// x_n = (1/M) sum_{k<M} X_k e^{j 2 pi k n / M} with X_{M-k} = conj(X_k).
// @throws std::invalid_argument if X.size() != M/2 + 1 or output_length > M.
Eigen::VectorXd InverseRealFft(const Eigen::VectorXcd& spectrum, Eigen::Index fft_length,
                               Eigen::Index output_length);

// Filters x by the zero-padded circular convolution with the frequency response H on the grid of
// (x.size(), fft_length): y = IFFT(H .* FFT(x)), first x.size() samples.
// @throws std::invalid_argument if H.size() != fft_length/2 + 1.
Eigen::VectorXd FilterOnGrid(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXcd& h,
                             Eigen::Index fft_length);

// A real, zero-phase band mask on frequencies f (Hz): 1 inside [low_hz, high_hz], 0 outside
// [low_hz - transition_hz, high_hz + transition_hz], raised-cosine in between. low_hz <= 0 keeps DC.
// @throws std::invalid_argument if high_hz <= max(low_hz, 0) or transition_hz < 0.
Eigen::VectorXd CosineBandMask(const Eigen::VectorXd& frequencies_hz, double low_hz, double high_hz,
                               double transition_hz);

}  // namespace rigloop::correction
