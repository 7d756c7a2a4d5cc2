// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/yaml_writer.h"

#include <algorithm>

namespace spherecal {

std::string yamlBool(bool value) { return value ? "true" : "false"; }

std::string yamlQuoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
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
