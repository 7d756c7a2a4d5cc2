// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The one writer of spherecal's YAML files (calibration result, dataset manifest, simulator
// truth, cell description, plan prediction): block mappings and sequences, flow mappings and
// sequences, comments. Numbers go through yamlNumber (formatShortest: they read back to the
// same double), strings through yamlScalar (quoted and escaped when a reader could take them
// for anything else), so no file needs its own policy. The layout of each file is its writer's
// (docs/formats.md); this class only keeps the indentation and the comment column.
//
//   YamlWriter y(28);
//   y.number("spherecal_calibration", 1);
//   y.beginMap("transform", "scanner frame into base");  // transform:   ...   # scanner ...
//   y.text("parent", "base");                            //   parent: base
//   y.end();
//   writeFileAtomic(path, y.str());
#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spherecal/io/text.h"

namespace spherecal {

/// "true" or "false".
std::string yamlBool(bool value);

/// A double-quoted YAML scalar, whatever `text` holds (\" \\ \n \t \r \xNN escapes).
std::string yamlQuoted(const std::string& text);
/// Whether `text` is well-formed UTF-8 throughout (RFC 3629), so yamlQuoted keeps its bytes:
/// a byte that is not is written as \xNN, which a YAML reader reads back as another character.
bool isWellFormedUtf8(const std::string& text);

/// A flow sequence of numbers, each through yamlNumber: "[1, 0.5, -2]".
std::string yamlNumbers(std::initializer_list<double> values);
std::string yamlNumbers(const std::vector<double>& values);
std::string yamlNumbers(const Eigen::Vector3d& v);

/// A flow mapping, "{a: 1, b: text}", its values through the same policies as YamlWriter's.
class YamlFlowMap {
public:
  /// `yaml` is already YAML text (a flow sequence, another flow map, an integer).
  YamlFlowMap& value(const std::string& key, const std::string& yaml);
  YamlFlowMap& number(const std::string& key, double v) { return value(key, yamlNumber(v)); }
  YamlFlowMap& integer(const std::string& key, long long v) { return value(key, std::to_string(v)); }
  YamlFlowMap& text(const std::string& key, const std::string& s) { return value(key, yamlScalar(s)); }
  YamlFlowMap& flag(const std::string& key, bool b) { return value(key, yamlBool(b)); }
  std::string str() const { return "{" + body_ + "}"; }

private:
  std::string body_;
};

/// Block YAML, one line per call. A comment after a value starts at `comment_column`, and at
/// least `comment_gap` spaces after the value.
class YamlWriter {
public:
  explicit YamlWriter(int comment_column = 0, int comment_gap = 2)
      : comment_column_(comment_column), comment_gap_(comment_gap) {}

  /// "# text" on its own line at the current indentation.
  void comment(const std::string& text);

  /// "key: yaml", `yaml` already YAML text (a flow collection, an integer, "[]").
  void value(const std::string& key, const std::string& yaml, const std::string& comment = "");
  void number(const std::string& key, double v, const std::string& comment = "") {
    value(key, yamlNumber(v), comment);
  }
  void integer(const std::string& key, long long v) { value(key, std::to_string(v)); }
  void text(const std::string& key, const std::string& s, const std::string& comment = "") {
    value(key, yamlScalar(s), comment);
  }
  void flag(const std::string& key, bool b) { value(key, yamlBool(b)); }

  /// "key:" then the nested block (a mapping's keys or a sequence's items) until end().
  void begin(const std::string& key, const std::string& comment = "");
  /// "- yaml": one item of the block sequence begun last.
  void item(const std::string& yaml);
  /// "- " and a mapping as the next item: its first key goes on the same line, until end().
  void beginItem();
  void end();

  const std::string& str() const { return out_; }

private:
  void line(const std::string& text, const std::string& comment);

  std::string out_;
  std::vector<int> indents_;
  int indent_ = 0;
  bool item_pending_ = false;
  int comment_column_;
  int comment_gap_;
};

}  // namespace spherecal
