#include "services/io/decimal_to_double.hpp"

#include <array>
#include <bit>
#include <cassert>

namespace rigloop::services::io {
namespace {

// A GCC and Clang extension (__extension__: no -Wpedantic warning for it).
__extension__ typedef unsigned __int128 Uint128;

// P = hi 2^64 + lo = floor(5^q 2^-b), 2^127 <= P < 2^128.
struct PowerOfFive {
  std::uint64_t hi, lo;
  int b;
};

constexpr int kWords = 7;  // 448 bits: 2^447 / 5^100 still has 214 significant bits
using Wide = std::array<std::uint64_t, kWords>;  // little-endian words

constexpr int TopBit(const Wide& x) {
  for (int i = kWords - 1; i >= 0; --i) {
    if (x[i] != 0) return 64 * i + 63 - std::countl_zero(x[i]);
  }
  return -1;
}

// floor(x / 2^shift) (shift >= 0) or x 2^-shift, as the top 128 bits; x < 2^(128 + shift).
constexpr PowerOfFive Top128(const Wide& x, int b) {
  auto bit_word = [&](int from) {  // the 64 bits of x starting at bit `from` (may be negative)
    std::uint64_t w = 0;
    for (int j = 0; j < 64; ++j) {
      const int bit = from + j;
      if (bit >= 0 && bit < 64 * kWords && ((x[bit / 64] >> (bit % 64)) & 1)) {
        w |= std::uint64_t{1} << j;
      }
    }
    return w;
  };
  return {bit_word(b + 64), bit_word(b), b};
}

constexpr std::array<PowerOfFive, kDecimalMaxExponent - kDecimalMinExponent + 1> MakeTable() {
  std::array<PowerOfFive, kDecimalMaxExponent - kDecimalMinExponent + 1> table{};
  // q >= 0: 5^q exactly, multiplied up.
  Wide p{};
  p[0] = 1;
  for (int q = 0; q <= kDecimalMaxExponent; ++q) {
    if (q > 0) {
      std::uint64_t carry = 0;
      for (int i = 0; i < kWords; ++i) {
        const Uint128 t = Uint128{p[i]} * 5 + carry;
        p[i] = static_cast<std::uint64_t>(t);
        carry = static_cast<std::uint64_t>(t >> 64);
      }
    }
    table[q - kDecimalMinExponent] = Top128(p, TopBit(p) - 127);
  }
  // q < 0: F = floor(2^447 / 5^-q), divided down (floor(floor(a / 5) / 5) = floor(a / 25));
  // its top 128 bits are floor(2^(447 - s) / 5^-q) = floor(5^q 2^(447 - s)), s = top bit - 127.
  Wide f{};
  f[kWords - 1] = std::uint64_t{1} << 63;
  for (int q = -1; q >= kDecimalMinExponent; --q) {
    std::uint64_t rem = 0;
    for (int i = kWords - 1; i >= 0; --i) {
      const Uint128 cur = (Uint128{rem} << 64) | f[i];
      f[i] = static_cast<std::uint64_t>(cur / 5);
      rem = static_cast<std::uint64_t>(cur % 5);
    }
    const int s = TopBit(f) - 127;
    PowerOfFive e = Top128(f, s);
    e.b = s - 447;
    table[q - kDecimalMinExponent] = e;
  }
  return table;
}

constexpr auto kPowersOfFive = MakeTable();

}  // namespace

bool DecimalToDouble(std::uint64_t m, int q, double* value) {
  assert(m != 0 && q >= kDecimalMinExponent && q <= kDecimalMaxExponent);
  const PowerOfFive& p = kPowersOfFive[q - kDecimalMinExponent];
  const int lz = std::countl_zero(m);
  const std::uint64_t w = m << lz;
  // Y = w (hi 2^64 + lo) = y2 2^128 + y1 2^64 + y0.
  const Uint128 high = Uint128{w} * p.hi;
  const Uint128 low = Uint128{w} * p.lo;
  const Uint128 mid = (low >> 64) + static_cast<std::uint64_t>(high);
  const std::uint64_t y0 = static_cast<std::uint64_t>(low);
  const std::uint64_t y1 = static_cast<std::uint64_t>(mid);
  const std::uint64_t y2 =
      static_cast<std::uint64_t>(high >> 64) + static_cast<std::uint64_t>(mid >> 64);
  // Y's top bit is 191 or 190 (W, P normalised): the significand is y2's top 53 bits, the
  // remainder R = (y2's low 11 or 10 bits, y1, y0) and half = 2^(s - 1) of s = 139 or 138 bits.
  const int low_bits = static_cast<int>(y2 >> 63) + 10;
  const std::uint64_t r2 = y2 & ((std::uint64_t{1} << low_bits) - 1);
  const std::uint64_t half = std::uint64_t{1} << (low_bits - 1);
  // The exact X is in [Y, Y + 2^64): R_X = R_Y + d, 0 <= d < 2^64. Open where R_Y < half <=
  // R_Y + d can be (R_Y within 2^64 below half) or R_Y is half itself (a tie if X = Y).
  if (r2 == half - 1 && y1 == ~std::uint64_t{0} && y0 != 0) return false;
  if (r2 == half && y1 == 0 && y0 == 0) return false;
  // Above half stays above; a carry of d out of R (R_Y near 2^s) makes the significand one
  // larger with a small remainder, which rounds to the same value as rounding R_Y up does.
  const bool up = r2 > half || (r2 == half && (y1 | y0) != 0);
  std::uint64_t significand = (y2 >> low_bits) + (up ? 1 : 0);
  // v = m 5^q 2^q = Y 2^(b + q - lz) rounded: significand 2^(s + b + q - lz).
  int exponent = low_bits + 128 + p.b + q - lz;
  if (significand == (std::uint64_t{1} << 53)) {
    significand >>= 1;
    ++exponent;
  }
  const std::uint64_t biased = static_cast<std::uint64_t>(exponent + 52 + 1023);
  *value = std::bit_cast<double>((biased << 52) | (significand & ((std::uint64_t{1} << 52) - 1)));
  return true;
}

}  // namespace rigloop::services::io
