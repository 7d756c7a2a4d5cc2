// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Numbers as text for messages, in the core room so that every room can use them (io's
// text toolkit, spherecal/io/text.h, builds on these for files). Thread-safe, no locale:
// printf in the "C" locale, which the library never changes.
#include <cstdint>
#include <string>
#include <string_view>

namespace spherecal {

/// `value` as printf writes it with `format`, a single double conversion ("%.4g", "%.3f").
std::string formatNumber(double value, const char* format);

/// `decimals` digits after the point (printf "%.*f", as std::fixed streams it).
std::string formatFixed(double value, int decimals);

/// `digits` significant digits (printf "%.*g", as an ostream's default notation streams it).
std::string formatSignificant(double value, int digits);

/// formatSignificant of `value` held against `bound` in a message: with more digits (up to
/// 17) while both would print alike but differ, so that "1.0002 R outside [0.8667, 1] R"
/// does not read "1 R outside [0.8667, 1] R".
std::string formatAgainst(double value, double bound, int digits);

/// The one number policy of files: the fewest significant digits that read back (strtod) to
/// exactly `value` (std::to_chars), in plain decimals where printf's "%.17g" would use them
/// (1e-4 <= |value| < 1e17, and 0), else as "1.5e-05"; "nan", "inf", "-inf". No locale.
std::string formatShortest(double value);

/// FNV-1a, 64 bit (offset basis 14695981039346656037, prime 1099511628211), over the bytes
/// of `text`: a hash that is the same on every platform and build (batch --shard, the names
/// of long temporaries).
std::uint64_t fnv1a64(std::string_view text);

}  // namespace spherecal
