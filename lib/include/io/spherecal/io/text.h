// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The io room's text toolkit: numbers that read back exactly, CSV fields (RFC 4180, written
// and split) and YAML scalars and flow sequences, for every writer and CSV reader of files
// (result, dataset, simulator truth, batch summary, plan, cell programs). Numbers:
// spherecal/text.h, which this extends; YAML documents: spherecal/io/yaml_writer.h.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spherecal/text.h"

namespace spherecal {

/// A YAML 1.2 float: formatShortest(value) (spherecal/text.h), or .nan, .inf, -.inf.
std::string yamlNumber(double value);

/// A YAML scalar for `text`: plain when it cannot be read as anything but this string (paths,
/// names), else double-quoted with \" \\ \n \t \r \xNN escapes. The empty string is "".
std::string yamlScalar(const std::string& text);

/// How many YAML documents `text` holds, counted on the text (yaml-cpp's LoadAll does not
/// return on some malformed input, found by fuzz_import): the content before the first `---`
/// line, if any, each `---` line after it, and content after a `...` (document end) line
/// before the next `---` (a bare document); `%` directives and `#` comments are no content.
/// yaml-cpp's Load reads the first only, so a reader of one document refuses more.
std::size_t yamlDocumentCount(const std::string& text);

/// A YAML flow sequence of already formatted items: "[a, b, c]".
std::string yamlFlowSequence(const std::vector<std::string>& items);

/// "[x, y, z]" with each coordinate written by `number`.
std::string yamlFlowSequence(const Eigen::Vector3d& v, const std::function<std::string(double)>& number);

/// One CSV field per RFC 4180: as is, or double-quoted with "" for " when it holds a comma,
/// a quote, CR or LF.
std::string csvField(const std::string& text);

/// Appends `fields` (each through csvField), comma-separated, and "\n".
void appendCsvRow(std::string& out, const std::vector<std::string>& fields);

/// Splits one CSV line into `fields` on `delimiter` (RFC 4180 quoting: "a,b", "" for a quote).
/// Unquoted fields lose surrounding blanks (space, tab, CR, LF); a quoted one is kept as
/// quoted, with any text after its closing quote appended but blanks there dropped. Returns
/// false when a quoted field is not closed by the end of `line` (`fields` then undefined).
bool splitCsvLine(const std::string& line, std::vector<std::string>& fields, char delimiter = ',');

}  // namespace spherecal
