#include "services/io/decimal_to_double.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "services/io/csv.hpp"

namespace rigloop::services::io {
namespace {

// The definition both must equal, bit for bit: std::from_chars, general format.
double FromChars(const std::string& text) {
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  EXPECT_TRUE(ec == std::errc() && ptr == text.data() + text.size()) << text;
  return value;
}

std::uint64_t Bits(double v) { return std::bit_cast<std::uint64_t>(v); }

std::string Text(std::uint64_t m, int q) { return std::to_string(m) + "e" + std::to_string(q); }

// DecimalToDouble(m, q) is from_chars's value where it decides; returns whether it did.
bool ExpectAsFromChars(std::uint64_t m, int q) {
  double v = 0.0;
  if (!DecimalToDouble(m, q, &v)) return false;
  EXPECT_EQ(Bits(v), Bits(FromChars(Text(m, q)))) << Text(m, q);
  return true;
}

// Whether m 10^q is within 10^(q-21) (relative 1e-21 / m, below 2^-69) of a rounding boundary of
// doubles: from_chars rounds m 10^q - 10^(q-21) and m 10^q + 10^(q-21) to different doubles. What
// DecimalToDouble may leave open, and nothing else.
bool AtRoundingBoundary(std::uint64_t m, int q) {
  const double below =
      FromChars(std::to_string(m - 1) + "999999999999999999999e" + std::to_string(q - 21));
  const double above =
      FromChars(std::to_string(m) + "000000000000000000001e" + std::to_string(q - 21));
  return Bits(below) != Bits(above);
}

// A CSV of one column `x` holding `texts`; ParseCsv must read each as from_chars does.
void ExpectCsvAsFromChars(const std::vector<std::string>& texts) {
  std::string csv = "x\n";
  for (const std::string& t : texts) csv += t + "\n";
  const CsvTable table = ParseCsv(csv, "decimals.csv");
  ASSERT_EQ(table.rows(), static_cast<Eigen::Index>(texts.size()));
  long differ = 0;
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const std::string& t = texts[i];
    const double expected = FromChars(t.front() == '+' ? t.substr(1) : t);
    if (Bits(table.values(static_cast<Eigen::Index>(i), 0)) != Bits(expected)) {
      if (++differ <= 10) ADD_FAILURE() << "'" << t << "'";
    }
  }
  EXPECT_EQ(differ, 0);
}

std::uint64_t RandomMantissa(std::mt19937_64& rng, int digits) {
  std::uint64_t m = std::uniform_int_distribution<std::uint64_t>(1, 9)(rng);
  for (int d = 1; d < digits; ++d) m = 10 * m + rng() % 10;
  return m;
}

TEST(DecimalToDoubleTest, PowersOfTenAndKnownValues) {
  for (int q = kDecimalMinExponent; q <= kDecimalMaxExponent; ++q) {
    // 1e23 = 5^23 2^23 is an exact tie (5^23 is odd and 54 bits long): from_chars decides it.
    for (std::uint64_t m :
         {std::uint64_t{1}, std::uint64_t{9999999999999999999u}, std::uint64_t{1} << 63}) {
      if (!ExpectAsFromChars(m, q)) {
        EXPECT_TRUE(q == 23 && AtRoundingBoundary(m, q)) << m << " " << q;
      }
    }
  }
  double tie = 0.0;
  EXPECT_FALSE(DecimalToDouble(1, 23, &tie));
  double v = 0.0;
  ASSERT_TRUE(DecimalToDouble(123, -2, &v));
  EXPECT_EQ(Bits(v), Bits(1.23));
  ASSERT_TRUE(DecimalToDouble(31415926535897932, -16, &v));
  EXPECT_EQ(Bits(v), Bits(3.1415926535897932));
  // A 17-digit number of `rigloop reference` (mantissa above 2^53).
  EXPECT_TRUE(ExpectAsFromChars(12345678901234567, -18));
}

// Exact ties and the halfway points of an inexact power of five are left to from_chars; their
// neighbours are decided.
TEST(DecimalToDoubleTest, LeavesHalfwayPointsOpenAndDecidesTheirNeighbours) {
  double v = 0.0;
  EXPECT_FALSE(DecimalToDouble(9007199254740993, 0, &v));    // 2^53 + 1: between 2^53 and 2^53 + 2
  EXPECT_FALSE(DecimalToDouble(45035996273704965, -1, &v));  // 2^52 + 0.5, 1/5 inexact
  EXPECT_TRUE(ExpectAsFromChars(9007199254740992, 0));
  EXPECT_TRUE(ExpectAsFromChars(9007199254740994, 0));
  EXPECT_TRUE(ExpectAsFromChars(45035996273704964, -1));
  EXPECT_TRUE(ExpectAsFromChars(45035996273704966, -1));
  // Integer halfway points of doubles in [2^54, 1e19) (19 digits at most), as integers and as
  // m 10^-k with k trailing zeros taken into the exponent's other side (m 10^k / 10^k).
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> range(std::ldexp(1.0, 54), 9.9e18);
  int open = 0;
  for (int i = 0; i < 20000; ++i) {
    const double d = range(rng);
    const double next = std::nextafter(d, 2 * d);
    const auto mid = static_cast<std::uint64_t>(d) +
                     (static_cast<std::uint64_t>(next) - static_cast<std::uint64_t>(d)) / 2;
    open += DecimalToDouble(mid, 0, &v) ? 0 : 1;
    EXPECT_TRUE(ExpectAsFromChars(mid - 1, 0));
    EXPECT_TRUE(ExpectAsFromChars(mid + 1, 0));
    if (mid % 10 == 0) {
      EXPECT_FALSE(DecimalToDouble(mid / 10, 1, &v)) << mid;
    }
  }
  EXPECT_EQ(open, 20000);
  // The halfway points with one decimal of [2^52, 2^53): x.5 with x odd or even.
  std::uniform_int_distribution<std::uint64_t> big(std::uint64_t{1} << 52,
                                                   (std::uint64_t{1} << 53) - 1);
  for (int i = 0; i < 20000; ++i) {
    const std::uint64_t x = big(rng);
    EXPECT_FALSE(DecimalToDouble(10 * x + 5, -1, &v)) << x;
    EXPECT_TRUE(ExpectAsFromChars(10 * x + 4, -1));
    EXPECT_TRUE(ExpectAsFromChars(10 * x + 6, -1));
  }
}

// The property: seeded random decimals of 1-19 digits at every exponent of the table.
TEST(DecimalToDoubleTest, RandomDecimalsAsFromChars) {
  std::mt19937_64 rng(20261217);
  std::uniform_int_distribution<int> digits(1, 19);
  std::uniform_int_distribution<int> exponent(kDecimalMinExponent, kDecimalMaxExponent);
  long open = 0;
  constexpr long kCount = 2'000'000;
  for (long i = 0; i < kCount; ++i) {
    const std::uint64_t m = RandomMantissa(rng, digits(rng));
    const int q = exponent(rng);
    if (!ExpectAsFromChars(m, q)) {
      // Left open: exact ties (m 10^q = an odd 54-bit number times a power of two, for q >= 0
      // and for q < 0 where 5^-q divides m) and the values within 2^-64 relative of one.
      ++open;
      EXPECT_TRUE(AtRoundingBoundary(m, q)) << Text(m, q);
    }
    if (HasFailure()) break;
  }
  // About 0.2 % of these inputs are exact ties, nearly all of them at 0 <= q <= 27.
  EXPECT_LT(open, kCount / 100);
  std::printf("RandomDecimalsAsFromChars: %ld of %ld at a rounding boundary, left to from_chars\n",
              open, kCount);
}

// The whole path of the CSV reader (Clinger's fast path, the product, from_chars for the rest):
// seeded random decimal texts in the forms a CSV holds, every value from_chars's.
TEST(DecimalToDoubleTest, CsvReadsRandomDecimalTextsAsFromChars) {
  std::mt19937_64 rng(4242);
  std::uniform_int_distribution<int> digits(1, 19);
  std::uniform_int_distribution<int> exponent(-130, 130);  // past the table: from_chars
  std::vector<std::string> texts;
  constexpr int kCount = 1'000'000;
  texts.reserve(kCount);
  for (int i = 0; i < kCount; ++i) {
    const int n = digits(rng);
    std::string d = std::to_string(RandomMantissa(rng, n));
    const int form = static_cast<int>(rng() % 5);
    std::string t;
    if (form == 0) {  // digits, no point: an integer
      t = d;
    } else if (form == 1) {  // a point somewhere in the digits (or after them)
      const auto at = static_cast<std::size_t>(rng() % (d.size() + 1));
      t = d.substr(0, at) + "." + d.substr(at);
      if (at == 0) t = "0" + t;
    } else if (form == 2) {  // 0.000ddd: leading zeros after the point
      t = "0." + std::string(rng() % 25, '0') + d;
    } else {  // d.ddd e±k
      t = d.substr(0, 1) + (d.size() > 1 ? "." + d.substr(1) : "") + (rng() % 2 ? "e" : "E") +
          std::to_string(exponent(rng));
    }
    const int sign = static_cast<int>(rng() % 4);
    texts.push_back(sign == 0 ? "-" + t : sign == 1 ? "+" + t : t);
  }
  ExpectCsvAsFromChars(texts);
}

TEST(DecimalToDoubleTest, CsvEdgeCasesAsFromChars) {
  ExpectCsvAsFromChars({
      "9007199254740993",  // 2^53 + 1: a tie, from_chars
      "9007199254740992",
      "9007199254740994",
      "9007199254740995",
      "4503599627370496.5",  // 2^52 + 0.5: a tie behind an inexact 1/5
      "4503599627370497.5",
      "4503599627370496.4999999",
      "4503599627370496.5000001",
      "9999999999999999999",
      "9999999999999999999e-100",
      "9999999999999999999e100",
      "1e-100",
      "1e100",
      "1e-101",
      "1e101",  // the table's ends and past them
      "1.7976931348623157e308",
      "2.2250738585072014e-308",
      "0.0000000000000000000000012345678901234567",
      "18446744073709551615",
      "-0.012345678901234567",
      "+0.98765432109876543",
      "0.10000000000000001",
      "0.1",
      "0.3",
      "123456789012345678e-20",
      "1234567890123456789e-5",
      "00000000000000000001234567890123456789",
      "0e-200",
      "-0.0",
  });
}

// The drive `rigloop reference` writes: 17 significant digits of doubles in the road's range.
TEST(DecimalToDoubleTest, SeventeenDigitRoundTripsAreExact) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> value(-0.05, 0.05);
  std::vector<std::string> texts;
  std::vector<double> values;
  for (int i = 0; i < 200000; ++i) {
    const double v = value(rng);
    char buf[40];
    const auto end = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17).ptr;
    texts.emplace_back(buf, end);
    values.push_back(v);
  }
  ExpectCsvAsFromChars(texts);
  std::string csv = "x\n";
  for (const std::string& t : texts) csv += t + "\n";
  const CsvTable table = ParseCsv(csv, "drive.csv");
  long differ = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    differ += Bits(table.values(static_cast<Eigen::Index>(i), 0)) != Bits(values[i]) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0);
}

}  // namespace
}  // namespace rigloop::services::io
