// A decimal m 10^q correctly rounded to a double from one 64 x 128-bit product (the Eisel-Lemire
// method): the CSV reader's path for the 17-19-digit numbers whose mantissas exceed 2^53, which
// Clinger's fast path cannot take (docs/performance.md, "Issue 17, sixth pass").
#pragma once

#include <cstdint>

namespace rigloop::services::io {

// The decimal exponents DecimalToDouble takes (a table of 2 x 64-bit words per power of five).
inline constexpr int kDecimalMinExponent = -100;
inline constexpr int kDecimalMaxExponent = 100;

// Writes m 10^q rounded to nearest, ties to even (the value std::from_chars gives for the
// decimal text of m 10^q, bit for bit) to *value and returns true; returns false, writing
// nothing, where the product cannot decide the rounding: the exact value within m 2^-64 of its
// truncation-free product lies on or next to a halfway point between two doubles (a tie, or a
// truncated power of five that leaves the side open; about 2^-73 of random inputs and every
// exact tie). Then the caller reads the text with std::from_chars.
// How: W = m 2^lz normalised to [2^63, 2^64), P = floor(5^q 2^-b) in [2^127, 2^128) from the
// table (exact for 0 <= q <= 55), Y = W P (192 bits) <= X = W 5^q 2^-b < Y + 2^64; the 53 bits
// below Y's top bit are the significand, the 138-139 bits under them decide the rounding unless
// [Y, Y + 2^64) can hold the halfway point. The result is normal and finite for every such
// m and q (1e-100 <= m 10^q < 2e119).
// @pre 1 <= m and kDecimalMinExponent <= q <= kDecimalMaxExponent.
bool DecimalToDouble(std::uint64_t m, int q, double* value);

}  // namespace rigloop::services::io
