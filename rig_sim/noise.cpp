#include "rig_sim/noise.hpp"

#include <cmath>

namespace rigloop::rig_sim {

std::uint64_t MixSeed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ULL * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

GaussianNoise::GaussianNoise(std::uint64_t seed, double std_dev)
    : engine_(seed), std_dev_(std_dev) {}

double GaussianNoise::Next() {
  if (std_dev_ == 0.0) return 0.0;
  if (has_spare_) {
    has_spare_ = false;
    return std_dev_ * spare_;
  }
  // Uniform in (-1, 1) from the top 53 bits.
  auto uniform = [this] {
    return static_cast<double>(engine_() >> 11) * (2.0 / 9007199254740992.0) - 1.0;
  };
  double a, b, s;
  do {
    a = uniform();
    b = uniform();
    s = a * a + b * b;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = b * f;
  has_spare_ = true;
  return std_dev_ * a * f;
}

Quantiser::Quantiser(double range, int bits) {
  const double codes = std::ldexp(1.0, bits);
  q_ = 2.0 * range / codes;
  lowest_code_ = -0.5 * codes;
  highest_code_ = 0.5 * codes - 1.0;
}

double Quantiser::operator()(double value) const {
  double code = RoundHalfAway(value / q_);
  if (code < lowest_code_) code = lowest_code_;
  if (code > highest_code_) code = highest_code_;
  return q_ * code + 0.0;  // + 0.0 turns -0 into 0
}

}  // namespace rigloop::rig_sim
