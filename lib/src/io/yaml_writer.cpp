// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/yaml_writer.h"

#include <algorithm>

namespace spherecal {

std::string yamlBool(bool value) { return value ? "true" : "false"; }

namespace {

/// The length of the well-formed UTF-8 sequence at text[i] (RFC 3629: no overlong forms, no
/// surrogates, at most U+10FFFF), 0 when there is none.
std::size_t utf8Length(const std::string& text, std::size_t i) {
  const auto at = [&](std::size_t k) { return k < text.size() ? static_cast<unsigned char>(text[k]) : 0u; };
  const unsigned b = at(i);
  const auto cont = [&](std::size_t k, unsigned lo = 0x80, unsigned hi = 0xBF) { return at(k) >= lo && at(k) <= hi; };
  if (b < 0x80) return 1;
  if (b >= 0xC2 && b <= 0xDF) return cont(i + 1) ? 2 : 0;
  if (b >= 0xE0 && b <= 0xEF) {
    const unsigned lo = b == 0xE0 ? 0xA0 : 0x80, hi = b == 0xED ? 0x9F : 0xBF;
    return cont(i + 1, lo, hi) && cont(i + 2) ? 3 : 0;
  }
  if (b >= 0xF0 && b <= 0xF4) {
    const unsigned lo = b == 0xF0 ? 0x90 : 0x80, hi = b == 0xF4 ? 0x8F : 0xBF;
    return cont(i + 1, lo, hi) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  }
  return 0;
}

}  // namespace

bool isWellFormedUtf8(const std::string& text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t len = utf8Length(text, i);
    if (len == 0) return false;
    i += len;
  }
  return true;
}

std::string yamlQuoted(const std::string& text) {
  std::string out = "\"";
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (static_cast<unsigned char>(c) >= 0x80) {
      // A file is UTF-8 (YAML 1.2): a byte that is not part of a well-formed sequence (a path
      // named in Latin-1) is written as the escape \xNN, which readers take as U+00NN.
      const std::size_t len = utf8Length(text, i);
      if (len > 0) {
        out.append(text, i, len);
        i += len - 1;
      } else {
        static const char kHex[] = "0123456789abcdef";
        out += "\\x";
        out += kHex[static_cast<unsigned char>(c) >> 4];
        out += kHex[static_cast<unsigned char>(c) & 0xf];
      }
      continue;
    }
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

std::string yamlNumbers(const std::vector<double>& values) {
  std::vector<std::string> items;
  for (double v : values) items.push_back(yamlNumber(v));
  return yamlFlowSequence(items);
}

std::string yamlNumbers(std::initializer_list<double> values) { return yamlNumbers(std::vector<double>(values)); }

std::string yamlNumbers(const Eigen::Vector3d& v) { return yamlNumbers({v.x(), v.y(), v.z()}); }

YamlFlowMap& YamlFlowMap::value(const std::string& key, const std::string& yaml) {
  body_ += (body_.empty() ? "" : ", ") + key + ": " + yaml;
  return *this;
}

void YamlWriter::line(const std::string& text, const std::string& comment) {
  std::string l(static_cast<std::size_t>(indent_), ' ');
  if (item_pending_) {
    l.replace(l.size() - 2, 2, "- ");
    item_pending_ = false;
  }
  l += text;
  if (!comment.empty()) {
    const int pad = std::max(comment_gap_, comment_column_ - static_cast<int>(l.size()));
    l += std::string(static_cast<std::size_t>(pad), ' ') + "# " + comment;
  }
  out_ += l + '\n';
}

void YamlWriter::comment(const std::string& text) { line("# " + text, ""); }

void YamlWriter::value(const std::string& key, const std::string& yaml, const std::string& comment) {
  line(key + ": " + yaml, comment);
}

void YamlWriter::begin(const std::string& key, const std::string& comment) {
  line(key + ":", comment);
  indents_.push_back(indent_);
  indent_ += 2;
}

void YamlWriter::item(const std::string& yaml) { line("- " + yaml, ""); }

void YamlWriter::beginItem() {
  indents_.push_back(indent_);
  indent_ += 2;
  item_pending_ = true;
}

void YamlWriter::end() {
  if (indents_.empty()) return;
  indent_ = indents_.back();
  indents_.pop_back();
  item_pending_ = false;
}

}  // namespace spherecal
