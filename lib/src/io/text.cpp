// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/text.h"

#include "spherecal/io/yaml_writer.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string_view>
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

std::string yamlNumber(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  return formatShortest(value);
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
  return yamlQuoted(s);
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

bool splitCsvLine(const std::string& line, std::vector<std::string>& fields, char delimiter) {
  const auto trim = [](const std::string& s) {
    const auto begin = s.find_first_not_of(" \t\r\n");
    if (begin == std::string::npos) return std::string();
    return s.substr(begin, s.find_last_not_of(" \t\r\n") - begin + 1);
  };
  fields.clear();
  std::string field;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        field += ch;
      }
    } else if (ch == '"' && trim(field).empty()) {
      quoted = was_quoted = true;
      field.clear();
    } else if (ch == delimiter) {
      fields.push_back(was_quoted ? field : trim(field));
      field.clear();
      was_quoted = false;
    } else if (was_quoted) {
      if (ch != ' ' && ch != '\t' && ch != '\r' && ch != '\n') field += ch;  // text after a closing quote
    } else {
      field += ch;
    }
  }
  if (quoted) return false;
  fields.push_back(was_quoted ? field : trim(field));
  return true;
}

std::size_t yamlDocumentCount(const std::string& text) {
  std::size_t markers = 0, bare = 0;
  bool content_first = false, ended = false;
  const auto marker = [](std::string_view line, const char* m) {
    return line.compare(0, 3, m) == 0 && (line.size() == 3 || std::isspace(static_cast<unsigned char>(line[3])));
  };
  // A UTF-8 byte order mark is no content (yaml-cpp skips it): before a %YAML directive it
  // made the directive's line a document of its own.
  std::size_t begin = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  while (begin <= text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string_view line(text.data() + begin, end - begin);
    const std::size_t b = line.find_first_not_of(" \t\r");
    const bool content = b != std::string_view::npos && line[b] != '%' && line[b] != '#';
    if (marker(line, "---")) {
      ++markers;
      ended = false;
    } else if (marker(line, "...")) {
      ended = true;  // the document ends here; yaml-cpp reads no further
    } else if (content && ended) {
      ++bare;  // a bare document after `...`
      ended = false;
    } else if (markers == 0 && !content_first) {
      content_first = content;
    }
    begin = end + 1;
  }
  return markers + bare + (content_first ? 1 : 0);
}

}  // namespace spherecal
