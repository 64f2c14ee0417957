// Seeded measurement noise and quantisation for the simulated transducers. The Gaussian generator
// is written out (Marsaglia's polar method on std::mt19937_64, whose sequence the standard fixes)
// so that a (seed, stream) pair gives the same realisation with every standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace rigloop::rig_sim {

// SplitMix64 finaliser: a bijective 64-bit mix, used to combine seeds and streams.
std::uint64_t MixSeed(std::uint64_t a, std::uint64_t b);

class GaussianNoise {
 public:
  // Standard deviation `std_dev` (>= 0; 0 gives exact zeros without drawing).
  GaussianNoise(std::uint64_t seed, double std_dev);
  double Next();

 private:
  std::mt19937_64 engine_;
  double std_dev_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// std::round (halves away from zero) bit for bit, signed zeros included, without libm's call
// (x86-64's baseline has no rounding instruction; two per controller tick in Msp25Rig): below
// 2^52 the truncation by conversion and the fraction |v| - trunc|v| are exact; from 2^52 on every
// double is an integer, and ±inf and NaN come back as they are (a signalling NaN quietened, as
// libm's: the + 0.0).
inline double RoundHalfAway(double v) {
  const double a = std::abs(v);
  if (!(a < 0x1p52)) return v + 0.0;
  double t = static_cast<double>(static_cast<std::int64_t>(a));
  if (a - t >= 0.5) t += 1.0;
  return std::copysign(t, v);
}

// A bipolar ADC channel: q = 2 range / 2^bits; value -> q round(value / q), clipped to the
// codes -2^(bits-1) .. 2^(bits-1) - 1.
class Quantiser {
 public:
  Quantiser(double range, int bits);
  double operator()(double value) const;
  double step() const { return q_; }

 private:
  double q_;
  double lowest_code_, highest_code_;
};

}  // namespace rigloop::rig_sim
