// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/error.h"

#include <cstdio>

#include "spherecal/text.h"

namespace spherecal {

namespace {

/// Appends `text` escaped (control characters as \n, \0, \xNN) to `out`, at most
/// `max_chars` characters of it; returns false when it was cut.
bool appendEscaped(std::string& out, std::string_view text, std::size_t max_chars) {
  std::size_t shown = 0;
  for (const char ch : text) {
    if (shown == max_chars) return false;
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == 0) {
      out += "\\0";
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += ch;  // UTF-8 bytes pass through (a cut may split a code point: still one line)
    }
    ++shown;
  }
  return true;
}

}  // namespace

std::string quoteInput(std::string_view text) {
  std::string out = "'";
  const bool whole = appendEscaped(out, text, kMaxQuotedChars);
  return out + (whole ? "'" : "'...");
}

std::string escapeInput(std::string_view text, std::size_t max_chars) {
  std::string out;
  if (!appendEscaped(out, text, max_chars)) out += "...";
  return out;
}

std::string oneLineMessage(std::string_view message) {
  std::string out;
  out.reserve(message.size());
  appendEscaped(out, message, message.size());
  return out;
}

std::string messageNumber(double value) { return formatSignificant(value, 6); }

}  // namespace spherecal
