// tanh from one exponential computed inline, for the model's laws (servo_hydraulics.hpp): libm's
// tanh (through expm1) and exp are calls of 88 and 56 instructions; this is about 35, within a
// few ulp of 1 of std::tanh (below).
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

namespace rigloop::rig_sim {

// How the simulator evaluates its tanh: libm's (std::tanh bit for bit) or ExpTanh.
enum class TanhForm { kLibrary, kExp };

namespace exp_tanh_detail {

// 2^(j/16), j = 0..15, correctly rounded (from 60-digit decimal arithmetic; rig_sim_exp_tanh_test
// checks each against std::exp2).
inline constexpr double kExp2Sixteenths[16] = {
    0x1.0000000000000p+0, 0x1.0b5586cf9890fp+0, 0x1.172b83c7d517bp+0, 0x1.2387a6e756238p+0,
    0x1.306fe0a31b715p+0, 0x1.3dea64c123422p+0, 0x1.4bfdad5362a27p+0, 0x1.5ab07dd485429p+0,
    0x1.6a09e667f3bcdp+0, 0x1.7a11473eb0187p+0, 0x1.8ace5422aa0dbp+0, 0x1.9c49182a3f090p+0,
    0x1.ae89f995ad3adp+0, 0x1.c199bdd85529cp+0, 0x1.d5818dcfba487p+0, 0x1.ea4afa2a490dap+0};
// ln2 / 16 as hi + lo, hi with 24 trailing zero bits (k hi is exact for k < 2^24), and 16 / ln2.
inline constexpr double kLn2By16Hi = 0x1.62e42fe000000p-5;
inline constexpr double kLn2By16Lo = 0x1.f473de6af278fp-34;
inline constexpr double kSixteenByLn2 = 0x1.71547652b82fep+4;

// e^x for 0 <= x < 64: x = k ln2/16 + r, |r| <= ln2/32 (+ the rounding of k), e^x = 2^(k/16) e^r
// with e^r to degree 7 (the remainder r^8/8! < 1.3e-18), so e^x to about 2 ulp.
inline double Exp(double x) {
  const int k = static_cast<int>(x * kSixteenByLn2 + 0.5);
  const double r = (x - k * kLn2By16Hi) - k * kLn2By16Lo;
  double p = 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  const double two_to_e = std::bit_cast<double>(static_cast<std::uint64_t>(1023 + (k >> 4)) << 52);
  return kExp2Sixteenths[k & 15] * p * two_to_e;
}

}  // namespace exp_tanh_detail

// tanh z = sign(z) (1 - 2 / (e^{2|z|} + 1)). Its absolute error is a few ulp of 1 (at most
// 4.4e-16; measured 3.3e-16 from std::tanh on 20 million seeded arguments, rig_sim_exp_tanh_test
// checks 2 million), so its relative
// error grows as |z| goes to 0. Every tanh of the model is scaled by a fixed coefficient and
// added to terms of that coefficient's size (r_max tanh(.) - w_v, the friction's and the damper's
// F tanh(v / v_k)), so the absolute error is what reaches a state: ~1e-13 N of force, twelve
// orders below the integrator's tolerance. Exactly odd, 0 at 0, ±1 for |z| >= 20 (as std::tanh,
// servo_hydraulics.hpp's Tanh); NaN for NaN.
inline double ExpTanh(double z) {
  const double a = std::abs(z);
  if (!(a < 20.0)) return a >= 20.0 ? (z > 0.0 ? 1.0 : -1.0) : z;
  return std::copysign(1.0 - 2.0 / (exp_tanh_detail::Exp(2.0 * a) + 1.0), z);
}

}  // namespace rigloop::rig_sim
