// Decimal text of a double as printf's "%.12g" writes it, the format of the response CSVs that
// `rigloop simulate` and the time-history writer produce, at a fraction of std::to_chars' cost
// with a precision (the digits of most values come from one 128-bit product).
#pragma once

namespace rigloop::services::io {

// The longest text WriteG12 writes: sign, 12 digits, point, "e-308".
inline constexpr int kG12MaxChars = 20;

// Writes `value` at [first, ...) exactly as std::to_chars(first, last, value,
// std::chars_format::general, 12) does (the C standard's %.12g: 12 significant digits rounded
// to nearest, ties to even, on the exact binary value; trailing zeros and a bare point dropped;
// exponent form below 1e-4 and from 1e12), and returns the end of the text.
// @pre last - first >= kG12MaxChars. The bytes from the returned end to first + kG12MaxChars
// are overwritten with scratch (the text is moved there by one fixed-size copy).
// For 1e-11 <= |value| < 1e12 the digits are computed here (exact integer arithmetic); zero,
// infinities, NaN and other magnitudes are passed to std::to_chars.
char* WriteG12(char* first, char* last, double value);

}  // namespace rigloop::services::io
