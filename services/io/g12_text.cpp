#include "services/io/g12_text.hpp"

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>

namespace rigloop::services::io {
namespace {

// A GCC and Clang extension (__extension__: no -Wpedantic warning for it).
__extension__ typedef unsigned __int128 Uint128;

constexpr std::uint64_t kPow10[] = {1ULL,
                                    10ULL,
                                    100ULL,
                                    1000ULL,
                                    10000ULL,
                                    100000ULL,
                                    1000000ULL,
                                    10000000ULL,
                                    100000000ULL,
                                    1000000000ULL,
                                    10000000000ULL,
                                    100000000000ULL,
                                    1000000000000ULL,
                                    10000000000000ULL,
                                    100000000000000ULL,
                                    1000000000000000ULL,
                                    10000000000000000ULL,
                                    100000000000000000ULL,
                                    1000000000000000000ULL,
                                    10000000000000000000ULL};

// 10^k for 0 <= k <= 22 (10^22 < 2^74).
Uint128 Pow10Wide(int k) {
  return k <= 19 ? Uint128{kPow10[k]} : Uint128{kPow10[19]} * kPow10[k - 19];
}

// round(m 2^-s 10^k) to nearest, ties to even; m < 2^53, 0 < s < 128, 0 <= k <= 22, so
// m 10^k < 2^127. The s bits shifted out, moved to the top of a 128-bit word, are the fraction:
// above 2^127 rounds up, 2^127 is the tie (two variable shifts, not three).
std::uint64_t ScaledRounded(std::uint64_t m, int s, int k) {
  const Uint128 p = Uint128{m} * Pow10Wide(k);
  const Uint128 n = p >> s;
  const Uint128 fraction = p << (128 - s);
  const Uint128 half = Uint128{1} << 127;
  const bool up = fraction > half || (fraction == half && (n & 1) != 0);
  return static_cast<std::uint64_t>(n) + (up ? 1 : 0);
}

// "00" "01" ... "99".
constexpr char kPairs[201] =
    "0001020304050607080910111213141516171819202122232425262728293031323334353637383940414243444546"
    "4748495051525354555657585960616263646566676869707172737475767778798081828384858687888990919293"
    "949596979899";

// The 12 decimal digits of n < 10^12 (leading zeros included), two at a time.
void WriteTwelveDigits(std::uint64_t n, char* out) {
  std::uint32_t parts[2] = {static_cast<std::uint32_t>(n / 1000000),
                            static_cast<std::uint32_t>(n % 1000000)};
  for (int h = 0; h < 2; ++h) {
    std::uint32_t v = parts[h];
    char* o = out + 6 * h;
    for (int k = 2; k >= 0; --k) {
      const std::uint32_t pair = v % 100;
      v /= 100;
      o[2 * k] = kPairs[2 * pair];
      o[2 * k + 1] = kPairs[2 * pair + 1];
    }
  }
}

// The number of digits up to the last nonzero one of 12 digits whose first is not '0': the
// highest byte that differs from '0' in little-endian loads of digits 4-11 and 0-3.
int SignificantCount(const char* digits) {
  if constexpr (std::endian::native == std::endian::little) {
    std::uint64_t tail = 0;
    std::memcpy(&tail, digits + 4, sizeof tail);
    tail ^= 0x3030303030303030ULL;
    if (tail != 0) return 4 + (63 - std::countl_zero(tail)) / 8 + 1;
    std::uint32_t head = 0;
    std::memcpy(&head, digits, sizeof head);
    head ^= 0x30303030U;
    return (31 - std::countl_zero(head)) / 8 + 1;
  } else {
    int count = 12;
    while (count > 1 && digits[count - 1] == '0') --count;
    return count;
  }
}

char* Fallback(char* first, char* last, double value) {
  return std::to_chars(first, last, value, std::chars_format::general, 12).ptr;
}

}  // namespace

char* WriteG12(char* first, char* last, double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  const int biased = static_cast<int>((bits >> 52) & 0x7FF);
  // Zero, subnormals, infinities and NaN: the library.
  if (biased == 0 || biased == 0x7FF) return Fallback(first, last, value);
  const std::uint64_t m = (bits & ((1ULL << 52) - 1)) | (1ULL << 52);  // |value| = m 2^(b - 52)
  const int b = biased - 1023;                                          // 2^b <= |value| < 2^(b+1)
  // floor(b log10 2) (78913 / 2^18 = 0.30102997: exact for |b| < 1000); the decimal exponent X of
  // |value| is that or one more, since [2^b, 2^(b+1)) spans less than one decade.
  int x = (b * 78913) >> 18;
  if (x < -11 || x > 11) return Fallback(first, last, value);
  const int s = 52 - b;  // > 0: |value| < 2^53 here
  // The 12 significant digits: round(|value| 10^(11 - X)) in [10^11, 10^12].
  std::uint64_t n = ScaledRounded(m, s, 11 - x);
  if (n >= kPow10[12]) {
    // X is one more: unless that leaves the range, scale by one decade less.
    if (x == 11) return Fallback(first, last, value);
    ++x;
    n = ScaledRounded(m, s, 11 - x);
  }
  if (n == kPow10[12]) {  // rounded up to the next decade (9.999999999995 -> 10)
    n = kPow10[11];
    ++x;
  }
  // The digits twice over, so that a fixed 12-byte copy from any of the first 12 stays inside.
  char digits[24];
  WriteTwelveDigits(n, digits);
  std::memcpy(digits + 12, digits, 12);
  const int count = SignificantCount(digits);  // without the trailing zeros

  // The text is composed in `text` by fixed-size copies (bytes past its end are scratch) and
  // moved to `first` by one fixed 20-byte copy: no variable-length memcpy calls.
  char text[32];
  char* out = text;
  if (bits >> 63) *out++ = '-';
  if (x < -4) {  // d.ddde-XX
    out[0] = digits[0];
    out[1] = '.';
    std::memcpy(out + 2, digits + 1, 12);
    out += count > 1 ? count + 1 : 1;
    out[0] = 'e';
    out[1] = '-';
    out[2] = static_cast<char>('0' + (-x) / 10);
    out[3] = static_cast<char>('0' + (-x) % 10);
    out += 4;
  } else if (x < 0) {  // 0.000ddd: "0." and -X - 1 zeros
    std::memcpy(out, "0.000", 5);
    std::memcpy(out + 1 - x, digits, 12);
    out += 1 - x + count;
  } else {  // ddd.ddd (X <= 11: every integer digit is among the 12)
    std::memcpy(out, digits, 12);
    out[x + 1] = '.';
    std::memcpy(out + x + 2, digits + x + 1, 12);
    out += count > x + 1 ? count + 1 : x + 1;
  }
  static_assert(sizeof text >= 1 + 11 + 2 + 12, "the integer form's fraction copy");
  std::memcpy(first, text, kG12MaxChars);
  (void)last;
  return first + (out - text);
}

}  // namespace rigloop::services::io
