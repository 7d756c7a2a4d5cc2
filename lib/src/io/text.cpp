// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/text.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>

namespace spherecal {
namespace {

/// Would a YAML reader take `s`, unquoted, for something other than a string?
bool looksLikeNonString(const std::string& s) {
  static const std::set<std::string> kReserved = {"y", "n", "yes", "no", "true", "false", "on", "off", "null", "~"};
  std::string lower;
  for (char c : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (kReserved.count(lower)) return true;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  if (end != s.c_str() && *end == '\0') return true;  // a number
  return lower == ".nan" || lower == ".inf" || lower == "-.inf" || lower == "+.inf";
}

}  // namespace

std::string formatRoundTrip(double value, int min_digits) {
  std::string text;
  for (int digits = min_digits; digits <= 17; ++digits) {
    text = formatSignificant(value, digits);
    if (std::strtod(text.c_str(), nullptr) == value) break;
  }
  return text;
}

std::string yamlNumber(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  return formatRoundTrip(value, 15);
}

std::string yamlScalar(const std::string& s) {
  bool plain = !s.empty() && !looksLikeNonString(s);
  for (std::size_t i = 0; plain && i < s.size(); ++i) {
    const char c = s[i];
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '/' ||
                    (i > 0 && (c == '-' || c == '+')) ||
                    (i == 0 && (c == '-' || c == '+') && s.size() > 1 && std::isalpha(static_cast<unsigned char>(s[1])));
    plain = ok;
  }
  if (plain) return s;
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          static const char kHex[] = "0123456789abcdef";
          out += "\\x";
          out += kHex[static_cast<unsigned char>(c) >> 4];
          out += kHex[static_cast<unsigned char>(c) & 0xf];
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string yamlFlowSequence(const std::vector<std::string>& items) {
  std::string out = "[";
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
  return out + "]";
}

std::string yamlFlowSequence(const Eigen::Vector3d& v, const std::function<std::string(double)>& number) {
  return yamlFlowSequence({number(v.x()), number(v.y()), number(v.z())});
}

std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

void appendCsvRow(std::string& out, const std::vector<std::string>& fields) {
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i) out += ',';
    out += csvField(fields[i]);
  }
  out += '\n';
}

}  // namespace spherecal
