// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/cell_io/text_input.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"

namespace spherecal::cell_io {

namespace fs = std::filesystem;

std::string readInputText(const fs::path& path, const std::string& what, std::uintmax_t max_bytes) {
  // io's defences (regular files only, size bound, no NUL), shared with every other reader.
  std::string text = readInputFile(path, what, max_bytes, InputText::Yes);
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // UTF-8 byte order mark
  return text;
}

bool parseDecimal(const std::string& token, double& value, bool& not_finite) {
  not_finite = false;
  if (token.empty()) return false;
  static const std::set<std::string> kSpecial = {".nan", ".inf", "+.inf", "-.inf", "nan",
                                                 "+nan", "-nan", "inf",  "+inf", "-inf",
                                                 "infinity", "+infinity", "-infinity"};
  std::string lower = toLowerAscii(token);
  if (kSpecial.count(lower)) {
    not_finite = true;
    return false;
  }
  // Only digits, one sign at the start or after the exponent, '.', and e/E.
  if (token.find_first_not_of("0123456789+-.eE") != std::string::npos) return false;
  const char* begin = token.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0') return false;
  if (!std::isfinite(v)) {  // an overflow such as 1e999
    not_finite = true;
    return false;
  }
  value = v;
  return true;
}

bool allNumbers(const std::vector<std::string>& tokens) {
  for (const std::string& token : tokens) {
    double v = 0;
    bool not_finite = false;
    if (!parseDecimal(token, v, not_finite) && !not_finite) return false;
  }
  return true;
}

int lineOfOffset(const std::string& text, std::size_t offset) {
  offset = std::min(offset, text.size());
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
}

std::string trimBlanks(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  const auto end = text.find_last_not_of(" \t\r\n");
  return text.substr(begin, end - begin + 1);
}

std::string toLowerAscii(std::string text) {
  for (char& c : text)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return text;
}

long lastInteger(const std::string& name) {
  const auto last = name.find_last_of("0123456789");
  if (last == std::string::npos) return -1;
  auto first = last;
  while (first > 0 && name[first - 1] >= '0' && name[first - 1] <= '9') --first;
  const std::string digits = name.substr(first, last - first + 1);
  if (digits.size() > 9) return -1;  // not a sample number
  return std::strtol(digits.c_str(), nullptr, 10);
}

}  // namespace spherecal::cell_io

namespace spherecal::cell_io {

Delimiter detectDelimiter(const std::string& line) {
  Delimiter d;
  if (line.find(',') != std::string::npos) return d;
  if (line.find(';') != std::string::npos) {
    d.ch = ';';
    return d;
  }
  if (line.find('\t') != std::string::npos) {
    d.ch = '\t';
    return d;
  }
  d.whitespace = true;
  return d;
}

bool parseDelimiterName(const std::string& name, Delimiter& out) {
  out = Delimiter{};
  if (name == "," || name == "comma") return true;
  if (name == ";" || name == "semicolon") {
    out.ch = ';';
    return true;
  }
  if (name == "tab" || name == "\t") {
    out.ch = '\t';
    return true;
  }
  if (name == "space" || name == "whitespace") {
    out.whitespace = true;
    return true;
  }
  return false;
}

bool splitDelimited(const std::string& line, const Delimiter& delimiter,
                    std::vector<std::string>& fields) {
  fields.clear();
  if (delimiter.whitespace) {
    std::istringstream in(line);
    for (std::string w; in >> w;) fields.push_back(w);
    return true;
  }
  return splitCsvLine(line, fields, delimiter.ch);
}

}  // namespace spherecal::cell_io
