// Identification drives (step 1 of docs/architecture.md, "A campaign"), seeded and band-limited:
//  - uniform noise: i.i.d. U(-1, 1) samples (as in the seed paper), band-limited by a zero-phase
//    raised-cosine mask over the record, then scaled to the level;
//  - PRBS: a maximum-length sequence (Fibonacci LFSR of order n, period 2^n - 1) held for a clock
//    divider of samples, +/-1, band-limited the same way (a displacement drive cannot step);
//  - multisine: sum of cosines on every FFT bin of the record inside the band, equal amplitude,
//    phases uniform in [0, 2 pi) (random-phase multisine, periodic over the record).
// All are given a cosine ramp-in/out (taper_s) and scaled so that max|u| (kPeak) or rms(u) (kRms)
// equals level_m. Units: m, Hz, s.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rigloop::correction {

enum class ExcitationKind { kUniformNoise, kPrbs, kMultisine };
std::string ToString(ExcitationKind kind);  // "uniform_noise", "prbs", "multisine"
ExcitationKind ExcitationKindFromString(const std::string& name);

enum class LevelKind { kPeak, kRms };
std::string ToString(LevelKind kind);  // "peak", "rms"
LevelKind LevelKindFromString(const std::string& name);

struct ExcitationOptions {
  ExcitationKind kind = ExcitationKind::kUniformNoise;
  double duration_s = 20.0;
  double sample_rate_hz = 1024.0;
  double band_low_hz = 0.0;      // <= 0 keeps DC
  double band_high_hz = 100.0;
  double transition_hz = 10.0;   // raised-cosine band edges (noise, PRBS)
  double level_m = 0.005;
  LevelKind level_kind = LevelKind::kPeak;
  double taper_s = 0.5;
  std::uint64_t seed = 1;
  int prbs_order = 0;            // 0: the smallest order whose period covers the record (<= 20)
  int prbs_clock_divider = 0;    // 0: max(1, floor(0.4 fs / band_high_hz))
  bool Validate(std::string* error) const;
};

// @throws std::invalid_argument if the options are invalid (naming the field).
Eigen::VectorXd GenerateExcitation(const ExcitationOptions& options);

// One period of the maximum-length sequence of the given order (2..20), values +/-1.
// @throws std::invalid_argument for an unsupported order.
std::vector<int> MaximumLengthSequence(int order);

}  // namespace rigloop::correction
