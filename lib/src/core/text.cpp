// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/text.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace spherecal {
namespace {

template <class... Args>
std::string printed(const char* format, Args... args) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, format, args...);
  if (n < 0) return std::string();
  if (static_cast<std::size_t>(n) < sizeof buf) return std::string(buf, static_cast<std::size_t>(n));
  std::string out(static_cast<std::size_t>(n) + 1, '\0');  // e.g. "%.3f" of 1e300
  std::snprintf(&out[0], out.size(), format, args...);
  out.resize(static_cast<std::size_t>(n));
  return out;
}

}  // namespace

std::string formatNumber(double value, const char* format) { return printed(format, value); }

std::string formatFixed(double value, int decimals) { return printed("%.*f", decimals, value); }

std::string formatSignificant(double value, int digits) { return printed("%.*g", digits, value); }

std::string formatAgainst(double value, double bound, int digits) {
  while (digits < 17 && value != bound && formatSignificant(value, digits) == formatSignificant(bound, digits)) ++digits;
  return formatSignificant(value, digits);
}

std::string formatShortest(double value) {
  const double magnitude = std::fabs(value);
  const bool plain = magnitude == 0 || (magnitude >= 1e-4 && magnitude < 1e17);
  char buf[64];  // the longest shortest form, "-2.2250738585072014e-308" or 17 digits and a point
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, value,
                                               plain ? std::chars_format::fixed : std::chars_format::scientific);
  return std::string(buf, r.ptr);
}

std::uint64_t fnv1a64(std::string_view text) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace spherecal
