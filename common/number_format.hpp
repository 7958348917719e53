#pragma once
/// @file
/// The program's number formatting for text meant to be read back or quoted in messages
/// (reports use their own fixed-precision formats for tables).

#include <cmath>
#include <string>

#include <fmt/format.h>

namespace shakedown {

/// Shortest decimal text that reads back to the same double ("0.1", "1e-07", "inf", "nan").
inline std::string number_text(double v) {
  return fmt::format("{}", v);
}

/// The same as a TOML float: always with a '.' or an exponent ("1.0", "-0.0", "1e-07", "inf",
/// "nan"), so that it reads back as a float, −0 included ("-0" would read as the integer 0).
inline std::string toml_number(double v) {
  std::string text = number_text(v);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // 'n': inf, nan
  return text;
}

/// A term of a sum after the first, its sign as the operator, with `digits` significant
/// digits: signed_term(-5040) is " − 5040" (U+2212), signed_term(2.5) " + 2.5", so that a
/// sum reads "arctan(102.9 N − 5040)" and not "arctan(102.9 N + -5040)".
inline std::string signed_term(double v, int digits = 4) {
  return fmt::format("{} {:.{}g}", std::signbit(v) ? " −" : " +", std::abs(v), digits);
}

}  // namespace shakedown
