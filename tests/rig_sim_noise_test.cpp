// rig_sim/noise: RoundHalfAway against std::round bit for bit (the quantiser's rounding; the
// replays are compared byte for byte, so "close" is not enough), on seeded bit patterns of every
// magnitude, the halves and their neighbours, the ends of the exact range and the special values.
#include "rig_sim/noise.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

namespace rigloop::rig_sim {
namespace {

// The same bits, so that -0 against +0 and NaN against NaN are told apart and matched.
void ExpectSameAsStdRound(double v) {
  EXPECT_EQ(std::bit_cast<std::uint64_t>(RoundHalfAway(v)),
            std::bit_cast<std::uint64_t>(std::round(v)))
      << "v = " << v << " (bits " << std::bit_cast<std::uint64_t>(v) << ")";
}

// Four million seeded doubles: half random bit patterns (every exponent, sign, NaN payloads and
// the infinities among them), half of magnitude up to 2^60 with a uniform exponent, where the
// fractions are.
TEST(RoundHalfAway, IsStdRoundOnSeededDoubles) {
  std::mt19937_64 g(20261217);
  std::uniform_real_distribution<double> exponent(-60.0, 60.0);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 2'000'000; ++i) {
    ExpectSameAsStdRound(std::bit_cast<double>(g()));
    ExpectSameAsStdRound(unit(g) * std::exp2(exponent(g)));
    if (HasFailure()) return;
  }
}

// k + 1/2 for k up to 2^52 (exact halves) and the doubles next to them either way, with either
// sign; the largest double below 1/2; the ends of the range where the conversion is used.
TEST(RoundHalfAway, IsStdRoundAtHalvesAndTheRangeEnds) {
  std::mt19937_64 g(5);
  std::uniform_int_distribution<std::int64_t> k(0, (std::int64_t{1} << 52) - 1);
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 200'000; ++i) {
    const double half = static_cast<double>(i < 1000 ? i : k(g)) + 0.5;
    for (const double v : {half, std::nextafter(half, 0.0), std::nextafter(half, inf)}) {
      ExpectSameAsStdRound(v);
      ExpectSameAsStdRound(-v);
    }
    if (HasFailure()) return;
  }
  for (const double v : {0.0, 0.49999999999999994, 0.5, 1.5, 2.5, 0x1p52, 0x1p53, 0x1p63, 1e300,
                         std::nextafter(0x1p52, 0.0), std::nextafter(0x1p52, inf),
                         std::numeric_limits<double>::denorm_min(),
                         std::numeric_limits<double>::min(), std::numeric_limits<double>::max(),
                         inf, std::numeric_limits<double>::quiet_NaN()}) {
    ExpectSameAsStdRound(v);
    ExpectSameAsStdRound(-v);
  }
}

// The quantiser through it: codes clip at both ends, -0 comes out as +0.
TEST(Quantiser, RoundsToTheNearestCodeAndClips) {
  const Quantiser q(0.125, 16);  // q = 2 0.125 / 65536
  const double step = q.step();
  EXPECT_EQ(step, 0.25 / 65536.0);
  EXPECT_EQ(q(2.5 * step), 3.0 * step);
  EXPECT_EQ(q(-2.5 * step), -3.0 * step);
  EXPECT_EQ(q(2.4999 * step), 2.0 * step);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(q(-0.3 * step)), std::bit_cast<std::uint64_t>(0.0));
  EXPECT_EQ(q(1.0), 32767.0 * step);
  EXPECT_EQ(q(-1.0), -32768.0 * step);
}

}  // namespace
}  // namespace rigloop::rig_sim
