// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file What every vendor reader shares: reading an input file defensively, strict numbers,
/// and line numbers for messages. No PCL here: the vendor grammars are plain text.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace spherecal::cell_io {

/// Input files larger than this are refused: a profile of 1e5 points in text is ~4 MB, a robot
/// program of 10,000 positions ~2 MB; the YAML reader holds a node per number in memory.
constexpr std::uintmax_t kMaxInputBytes = 16u << 20;
/// Deeper bracket nesting ([ { ) is refused before parsing: the recursive YAML parser would
/// exhaust the stack on hostile input; real files nest 3 deep at most.
constexpr int kMaxNesting = 32;
/// A RAPID robtarget aggregate longer than this is refused (real ones are < 300 characters):
/// bounds the work per declaration on hostile input.
constexpr std::size_t kMaxAggregateChars = 4096;
/// |coordinate| above this (in the file's length unit: 1e6 mm = 1 km) is refused as absurd.
constexpr double kMaxAbsLength = 1e6;
/// |angle| above this (degrees) is refused: every vendor writes angles within +-180 or +-360.
constexpr double kMaxAbsAngleDeg = 720.0;

/// Whole file as text, through io's readInputFile (regular files only, at most `max_bytes`,
/// no NUL byte), without a leading UTF-8 byte order mark; `what` names the file's role in
/// messages ("poses file", "profile"). \throws IoError (missing, unreadable, not a regular
/// file), InvalidInput (too large; NUL byte: `file:line: NUL byte in profile ...`).
std::string readInputText(const std::filesystem::path& path, const std::string& what,
                          std::uintmax_t max_bytes = kMaxInputBytes);

/// Strict decimal number: the whole token (no surrounding blanks) is a decimal number
/// ("-.384", "4.1e+01", "42."). Hexadecimal, "inf", "nan", overflow: false. `not_finite`
/// tells nan/inf spellings (including YAML's .nan, .inf) from garbage.
bool parseDecimal(const std::string& token, double& value, bool& not_finite);

/// Whether every token is a number (parseDecimal, or a nan/inf spelling): a row of data, not
/// a header row naming columns. Both the profile and the pose CSV readers decide so.
bool allNumbers(const std::vector<std::string>& tokens);

/// 1-based line number of byte `offset` in `text`.
int lineOfOffset(const std::string& text, std::size_t offset);

/// Text without leading and trailing blanks (space, tab, CR, LF).
std::string trimBlanks(const std::string& text);

/// Lower-case ASCII copy.
std::string toLowerAscii(std::string text);

/// The last run of decimal digits in `name` ("P[12]" -> 12, "p7_b" -> 7), or -1 when none.
long lastInteger(const std::string& name);

}  // namespace spherecal::cell_io

namespace spherecal::cell_io {

/// Field separator of a delimited text (CSV/TXT): one character, or whitespace runs.
struct Delimiter {
  char ch = ',';             ///< used unless `whitespace`
  bool whitespace = false;   ///< fields separated by runs of blanks/tabs
};

/// The separator of a data line: ',' if it has one, else ';', else tab, else blank runs.
Delimiter detectDelimiter(const std::string& line);
/// "," ";" "tab" "space" (blank runs) or "auto" (empty optional). \throws InvalidInput.
bool parseDelimiterName(const std::string& name, Delimiter& out);

/// Split one line: blank runs for a whitespace delimiter, else splitCsvLine (io/text.h: fields
/// trimmed, double-quoted "a,b" with "" for a quote).
/// Returns false on an unterminated quote.
bool splitDelimited(const std::string& line, const Delimiter& delimiter,
                    std::vector<std::string>& fields);

}  // namespace spherecal::cell_io
