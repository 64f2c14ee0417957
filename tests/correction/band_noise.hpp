// Test helper for the correction tests: seeded noise band-limited like a drive, on an inverse's
// record (tests/correction/nonlinear_model_test.cpp, change_branch_test.cpp).
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>
#include <random>

#include <Eigen/Core>

#include "correction/drive_safety.hpp"
#include "correction/inverse.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction::testing {

// Seeded noise band-limited to 0-`high_hz` Hz (5 Hz cosine edge) at `rms_m`, tapered like a
// drive (0.5 s), on the record of `inv` sampled at `fs` Hz.
inline Eigen::VectorXd BandNoise(std::uint64_t seed, double high_hz, double rms_m,
                                 const correction::FrequencyDomainInverse& inv, double fs) {
  const Eigen::Index n = inv.grid().record_length;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = normal(rng);
  const Eigen::VectorXd mask = correction::CosineBandMask(inv.grid().FrequenciesHz(fs), 0.0, high_hz, 5.0);
  x = correction::FilterOnGrid(x, mask.cast<std::complex<double>>(), inv.grid().fft_length);
  correction::ApplyCosineTaper(x, correction::TaperSamples(0.5, fs));
  return x * (rms_m / std::sqrt(x.squaredNorm() / static_cast<double>(n)));
}

}  // namespace rigloop::correction::testing
