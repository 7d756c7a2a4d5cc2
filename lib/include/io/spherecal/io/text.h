// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The io room's text toolkit: numbers that read back exactly, CSV fields (RFC 4180) and YAML
// scalars and flow sequences, for every writer of files (result, dataset, simulator truth,
// batch summary, plan, vendor programs). Message numbers: spherecal/text.h, which this extends.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spherecal/text.h"

namespace spherecal {

/// The shortest of printf's "%.{min_digits}g" .. "%.17g" that reads back (strtod) to exactly
/// `value`; no locale. nan/inf as printf writes them ("nan", "-inf").
std::string formatRoundTrip(double value, int min_digits = 12);

/// A YAML 1.2 float: formatRoundTrip(value, 15), or .nan, .inf, -.inf.
std::string yamlNumber(double value);

/// A YAML scalar for `text`: plain when it cannot be read as anything but this string (paths,
/// names), else double-quoted with \" \\ \n \t \r \xNN escapes. The empty string is "".
std::string yamlScalar(const std::string& text);

/// A YAML flow sequence of already formatted items: "[a, b, c]".
std::string yamlFlowSequence(const std::vector<std::string>& items);

/// "[x, y, z]" with each coordinate written by `number`.
std::string yamlFlowSequence(const Eigen::Vector3d& v, const std::function<std::string(double)>& number);

/// One CSV field per RFC 4180: as is, or double-quoted with "" for " when it holds a comma,
/// a quote, CR or LF.
std::string csvField(const std::string& text);

/// Appends `fields` (each through csvField), comma-separated, and "\n".
void appendCsvRow(std::string& out, const std::vector<std::string>& fields);

}  // namespace spherecal
