#include "services/io/g12_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>

#include <gtest/gtest.h>

namespace rigloop::services::io {
namespace {

std::string G12(double value) {
  char text[kG12MaxChars + 1];
  return std::string(text, WriteG12(text, text + kG12MaxChars, value));
}

// The definition WriteG12 must equal: the standard library's %.12g.
std::string Reference(double value) {
  char text[64];
  return std::string(text, std::to_chars(text, text + sizeof text, value,
                                         std::chars_format::general, 12).ptr);
}

TEST(G12TextTest, WritesAsPrintf) {
  EXPECT_EQ(G12(0.0), "0");
  EXPECT_EQ(G12(-0.0), "-0");
  EXPECT_EQ(G12(1.0), "1");
  EXPECT_EQ(G12(0.1), "0.1");
  EXPECT_EQ(G12(-2.5e-3), "-0.0025");
  EXPECT_EQ(G12(1e-4), "0.0001");
  EXPECT_EQ(G12(1e-5), "1e-05");
  EXPECT_EQ(G12(123456789012.0), "123456789012");
  EXPECT_EQ(G12(1e12), "1e+12");
  EXPECT_EQ(G12(1.0 / 3.0), "0.333333333333");
  EXPECT_EQ(G12(21000000.0), "21000000");
  EXPECT_EQ(G12(9.9999999999995), "10");  // rounds into the next decade
}

TEST(G12TextTest, TiesRoundToEven) {
  // Exact binary values whose 13th significant digit is a 5 followed by zeros.
  EXPECT_EQ(G12(12345678901.25), "12345678901.2");
  EXPECT_EQ(G12(12345678901.75), "12345678901.8");
  EXPECT_EQ(G12(0.5 + 2048.0 * 1e8), Reference(0.5 + 2048.0 * 1e8));
}

TEST(G12TextTest, MatchesTheLibraryOnSeededValues) {
  std::mt19937_64 engine(17);
  std::uniform_real_distribution<double> decade(-14.0, 14.0);
  int differing = 0;
  const auto check = [&differing](double v) {
    if (G12(v) != Reference(v) && ++differing <= 5) {
      ADD_FAILURE() << "value " << Reference(v) << ": WriteG12 wrote " << G12(v);
    }
  };
  for (int i = 0; i < 200000; ++i) {
    const double v = std::pow(10.0, decade(engine));  // log-uniform over the fast range and past it
    check(v);
    check(-v);
    std::uint64_t bits = engine();  // any bit pattern: subnormals, infinities, NaN too
    double any = 0.0;
    std::memcpy(&any, &bits, sizeof any);
    check(any);
    check(static_cast<double>(i) / 1024.0);  // the time column
    check(12345678901.0 + 0.25 * i);         // ties and near-ties at the 13th digit
  }
  // Around every power of ten: the neighbours on each side, and the values that round up.
  for (int e = -15; e <= 15; ++e) {
    const double p = std::pow(10.0, e);
    double below = p, above = p;
    for (int k = 0; k < 20; ++k) {
      check(below);
      check(above);
      below = std::nextafter(below, 0.0);
      above = std::nextafter(above, 1e300);
    }
    check(p * 9.9999999999995);
    check(p * 9.999999999995);
  }
  EXPECT_EQ(differing, 0);
}

TEST(G12TextTest, MatchesTheLibraryOnShortDigitStrings) {
  // 1-12 significant digits (the last nonzero) at every decade of the fast range and one past
  // each end: every count of trailing zeros in every output form (d.ddde-XX, 0.000ddd, ddd.ddd).
  std::mt19937_64 engine(29);
  int differing = 0;
  for (int digits = 1; digits <= 12; ++digits) {
    std::uniform_int_distribution<std::uint64_t> leading(1, 9), other(0, 9), last(1, 9);
    for (int e = -13; e <= 13; ++e) {
      for (int i = 0; i < 6000; ++i) {
        std::string text(1, static_cast<char>('0' + leading(engine)));
        for (int d = 1; d < digits; ++d) {
          text += static_cast<char>('0' + (d == digits - 1 ? last(engine) : other(engine)));
        }
        text += "e" + std::to_string(e - digits + 1);  // d.dd..d 10^e
        const double v = std::stod(text);
        for (const double w : {v, -v}) {
          if (G12(w) != Reference(w) && ++differing <= 5) {
            ADD_FAILURE() << "value " << text << ": WriteG12 wrote " << G12(w) << ", %.12g is "
                          << Reference(w);
          }
        }
      }
    }
  }
  EXPECT_EQ(differing, 0);
}

TEST(G12TextTest, WritesNothingPastItsMaximum) {
  // WriteG12 may use [end, first + kG12MaxChars) as scratch, never a byte past it.
  std::mt19937_64 engine(31);
  std::uniform_real_distribution<double> decade(-14.0, 14.0);
  for (int i = 0; i < 100000; ++i) {
    char text[kG12MaxChars + 8];
    std::memset(text, '#', sizeof text);
    const double v = (i % 2 ? -1.0 : 1.0) * std::pow(10.0, decade(engine));
    char* const end = WriteG12(text, text + kG12MaxChars, v);
    ASSERT_EQ(std::string(text, end), Reference(v));
    for (int k = kG12MaxChars; k < kG12MaxChars + 8; ++k) ASSERT_EQ(text[k], '#') << Reference(v);
  }
}

}  // namespace
}  // namespace rigloop::services::io
