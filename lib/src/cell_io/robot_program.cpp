// SPDX-License-Identifier: BSD-3-Clause
// Robot programs: formats by name and extension, RobotTarget, the shared checks, the pose CSV
// reader and writer, readRobotTargets (Fanuc: fanuc_ls.cpp, ABB: abb_rapid.cpp, KUKA: kuka_krl.cpp).
#include "spherecal/cell_io/robot_program.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/io/text.h"
#include "spherecal/cell_io/text_input.h"
#include "robot_program_internal.h"

namespace spherecal::cell_io {

namespace fs = std::filesystem;

namespace detail {

void checkName(const std::string& name, const std::string& where) {
  bool control = false;
  for (const char c : name) control |= static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
  if (name.size() > kMaxNameChars || control)
    throw InvalidInput(where + "position name " + quoteInput(name) + " is not a name (at most " +
                       std::to_string(kMaxNameChars) + " characters, no control characters)");
}

std::string at(const std::string& shown, int line) { return shown + ":" + std::to_string(line) + ": "; }

/// `decimals` fixed decimals, as controllers write them; a value that rounds to zero is
/// written "0.000", never "-0.000".
std::string fixed(double v, int decimals) {
  const std::string s = formatFixed(v, decimals);
  const bool all_zero = s.find_first_not_of("-0.") == std::string::npos;
  return all_zero && s[0] == '-' ? s.substr(1) : s;
}

/// Number of a vendor file: strict decimal, finite; `what` names the value.
double number(const std::string& token, const std::string& where, const std::string& what) {
  double v = 0;
  bool not_finite = false;
  const std::string t = trimBlanks(token);
  if (t.empty()) throw InvalidInput(where + what + ": empty, expected a number");
  if (!parseDecimal(t, v, not_finite))
    throw InvalidInput(where + what + ": " + quoteInput(t) + " is not " + (not_finite ? "finite" : "a number"));
  return v;
}

namespace {

/// Range checks and the rotation's own validation, with the target's place in messages.
void checkTarget(const RobotTarget& t, const std::string& where) {
  static const char* kAxes[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i)
    if (std::abs(t.position[i]) > kMaxAbsLength)
      throw InvalidInput(where + t.name + ": " + kAxes[i] + " = " + formatShortest(t.position[i]) +
                         " is absurd (|value| > " + formatShortest(kMaxAbsLength) + ")");
  if (t.convention != PoseConvention::Quaternion && t.convention != PoseConvention::QuaternionXyzw &&
      t.convention != PoseConvention::Matrix && t.convention != PoseConvention::Ur) {
    const std::vector<std::string> cols = rotationColumns(t.convention);
    for (std::size_t i = 0; i < t.rotation.size(); ++i)
      if (std::abs(t.rotation[i]) > kMaxAbsAngleDeg)
        throw InvalidInput(where + t.name + ": " + cols[i] + " = " + formatShortest(t.rotation[i]) +
                           " deg is absurd (|angle| > " + formatShortest(kMaxAbsAngleDeg) + ")");
  }
  // UR's rotation vector is in radians: its angle (the norm) has the same 720 deg limit.
  if (t.convention == PoseConvention::Ur && t.rotation.size() == 3) {
    const double deg = std::sqrt(t.rotation[0] * t.rotation[0] + t.rotation[1] * t.rotation[1] +
                                 t.rotation[2] * t.rotation[2]) * 180.0 / 3.14159265358979323846;
    if (deg > kMaxAbsAngleDeg)
      throw InvalidInput(where + t.name + ": rotation vector of " + formatShortest(deg) + " deg is absurd (|angle| > " +
                         formatShortest(kMaxAbsAngleDeg) + ")");
  }
  try {
    (void)t.pose();
  } catch (const InvalidInput& e) {
    throw InvalidInput(where + t.name + ": " + e.what());
  }
}

}  // namespace

/// Adds `t` unless its name is taken (names compare case-insensitively: RAPID and KRL do).
void addTarget(std::vector<RobotTarget>& out, std::map<std::string, int>& seen, RobotTarget t,
               const std::string& shown) {
  checkTarget(t, at(shown, t.line));
  const auto [it, fresh] = seen.emplace(toLowerAscii(t.name), t.line);
  if (!fresh)
    throw InvalidInput(at(shown, t.line) + "position " + t.name + " defined twice (first at line " +
                       std::to_string(it->second) + ")");
  out.push_back(std::move(t));
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

/// Split on `sep` outside single/double quotes, brackets and braces.
std::vector<std::string> splitTopLevel(const std::string& s, char sep, std::size_t max_parts) {
  std::vector<std::string> parts;
  std::string cur;
  int depth = 0;
  char quote = 0;
  for (char c : s) {
    if (quote) {
      if (c == quote) quote = 0;
      cur += c;
      continue;
    }
    if (c == '\'' || c == '"') quote = c;
    if (c == '[' || c == '{' || c == '(') ++depth;
    if (c == ']' || c == '}' || c == ')') --depth;
    if (c == sep && depth == 0 && parts.size() + 1 < max_parts) {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

/// A RAPID/KRL identifier from `name` (letters, digits, '_', starting with a letter).
std::string identifier(const std::string& name, const std::string& fallback) {
  if (name.empty() || !std::isalpha(static_cast<unsigned char>(name[0]))) return fallback;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return fallback;
  return name;
}

std::string joinNames(const std::vector<std::string>& names, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < max; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > max) out += ", ... (" + std::to_string(names.size() - max) + " more)";
  return out;
}

std::vector<double> valuesIn(const RobotTarget& t, PoseConvention convention) {
  if (t.convention == convention) return t.rotation;
  return rotationToValues(convention, t.pose().linear());
}
}  // namespace detail

using namespace detail;

namespace {

// --- pose CSV ------------------------------------------------------------------------------

std::vector<RobotTarget> poseCsv(const std::string& text, const std::string& shown, PoseConvention convention) {
  const std::vector<std::string> lines = linesOf(text);
  const std::vector<std::string> rot = rotationColumns(convention);
  std::vector<std::string> required = {"x", "y", "z"};
  required.insert(required.end(), rot.begin(), rot.end());
  std::string listed;  // "x,y,z,qw,qx,qy,qz"
  for (const std::string& c : required) listed += (listed.empty() ? "" : ",") + c;
  const std::string expected = listed + " (optional: name, or scan)";
  std::map<std::string, std::size_t> col;
  std::size_t nfields = 0;
  bool header = false;    // the column layout is known (from a header row or the convention)
  bool headerless = false;
  Delimiter delim;
  std::vector<std::string> f;
  std::vector<RobotTarget> out;
  std::map<std::string, int> seen;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int line_no = static_cast<int>(i + 1);
    const std::string t = trimBlanks(lines[i]);
    if (t.empty() || t[0] == '#') continue;
    if (!header) delim = detectDelimiter(t);
    if (!splitDelimited(lines[i], delim, f)) throw InvalidInput(at(shown, line_no) + "unterminated quoted field");
    if (!header && allNumbers(f)) {
      // No header row (the common export, `x y z w p r` per line): the convention's columns
      // in formats.md's order, x, y, z then the rotation columns; this row is data.
      for (std::size_t k = 0; k < required.size(); ++k) col[required[k]] = k;
      nfields = required.size();
      header = headerless = true;
    } else if (!header) {
      for (std::size_t k = 0; k < f.size(); ++k) {
        std::string name = toLowerAscii(f[k]);
        if (name == "scan") name = "name";
        const bool known = name == "name" || std::find(required.begin(), required.end(), name) != required.end();
        if (!known)
          throw InvalidInput(at(shown, line_no) + "unknown column " + quoteInput(f[k]) + " for convention " +
                             toString(convention) + ", expected " + expected);
        if (!col.emplace(name, k).second)
          throw InvalidInput(at(shown, line_no) + "column " + quoteInput(f[k]) + " appears twice in the header");
      }
      for (const std::string& c : required)
        if (!col.count(c))
          throw InvalidInput(at(shown, line_no) + "missing column " + quoteInput(c) + " for convention " +
                             toString(convention) + ", expected " + expected);
      nfields = f.size();
      header = true;
      continue;
    }
    if (f.size() != nfields)
      throw InvalidInput(at(shown, line_no) + std::to_string(f.size()) + " fields, expected " +
                         std::to_string(nfields) +
                         (headerless ? " (" + listed + " of convention " + toString(convention) +
                                           "; the file has no header row)"
                                     : std::string(" as in the header")));
    RobotTarget target;
    target.line = line_no;
    target.convention = convention;
    target.name = col.count("name") ? f[col["name"]] : std::to_string(out.size() + 1);
    if (target.name.empty()) throw InvalidInput(at(shown, line_no) + "column 'name': empty");
    checkName(target.name, at(shown, line_no));
    for (int k = 0; k < 3; ++k) target.position[k] = number(f[col[required[k]]], at(shown, line_no), "column " + quoteInput(required[k]));
    for (const std::string& c : rot) target.rotation.push_back(number(f[col[c]], at(shown, line_no), "column " + quoteInput(c)));
    addTarget(out, seen, std::move(target), shown);
  }
  if (!header)
    throw InvalidInput(shown + ": empty, expected a header row " + expected + ", or rows of the " +
                       std::to_string(required.size()) + " numbers " + listed + " without one");
  if (out.empty()) throw InvalidInput(shown + ": no pose rows after the header");
  return out;
}

}  // namespace

RobotProgramFormat parseRobotProgramFormat(const std::string& name, const std::string& what) {
  if (name == "fanuc-ls" || name == "fanuc") return RobotProgramFormat::FanucLs;
  if (name == "abb-rapid" || name == "abb") return RobotProgramFormat::AbbRapid;
  if (name == "kuka-krl" || name == "kuka") return RobotProgramFormat::KukaDat;
  if (name == "csv") return RobotProgramFormat::PoseCsv;
  throw InvalidInput(what + ": unknown pose format " + quoteInput(name) + ", expected fanuc-ls, abb-rapid, kuka-krl or csv");
}

std::string toString(RobotProgramFormat format) {
  switch (format) {
    case RobotProgramFormat::FanucLs: return "fanuc-ls";
    case RobotProgramFormat::AbbRapid: return "abb-rapid";
    case RobotProgramFormat::KukaDat: return "kuka-krl";
    case RobotProgramFormat::PoseCsv: return "csv";
  }
  SPHERECAL_ASSERT(false);
}

std::optional<RobotProgramFormat> robotProgramFormatFromPath(const fs::path& path) {
  const std::string ext = toLowerAscii(path.extension().string());
  if (ext == ".ls") return RobotProgramFormat::FanucLs;
  if (ext == ".mod" || ext == ".modx" || ext == ".prg" || ext == ".sys") return RobotProgramFormat::AbbRapid;
  if (ext == ".dat" || ext == ".src") return RobotProgramFormat::KukaDat;
  if (ext == ".csv" || ext == ".txt") return RobotProgramFormat::PoseCsv;
  return std::nullopt;
}

Eigen::Isometry3d RobotTarget::pose() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotationFromValues(convention, rotation);
  T.translation() = position;
  return T;
}

RobotTarget RobotTarget::fromPose(const std::string& name, const Eigen::Isometry3d& pose,
                                  PoseConvention convention) {
  RobotTarget t;
  t.name = name;
  t.position = pose.translation();
  t.convention = convention;
  t.rotation = rotationToValues(convention, pose.linear());
  return t;
}

std::vector<RobotTarget> parsePoseCsv(const std::string& text, const std::string& shown, PoseConvention convention) {
  return poseCsv(text, shown, convention);
}

std::string formatPoseCsv(const std::vector<RobotTarget>& targets, PoseConvention convention) {
  std::ostringstream o;
  o << "name,x,y,z";
  for (const std::string& c : rotationColumns(convention)) o << ',' << c;
  o << '\n';
  for (const RobotTarget& t : targets) {
    o << csvField(t.name) << ',' << formatShortest(t.position.x()) << ',' << formatShortest(t.position.y()) << ','
      << formatShortest(t.position.z());
    for (double v : valuesIn(t, convention)) o << ',' << formatShortest(v);
    o << '\n';
  }
  return o.str();
}

bool isNullFrame(const std::string& name) {
  const std::string n = toLowerAscii(name);
  return n == "utool 0" || n == "uframe 0" || n == "tool0" || n == "wobj0" || n == "$nullframe";
}

namespace {
const FrameDefinition* findFrame(const std::vector<FrameDefinition, Eigen::aligned_allocator<FrameDefinition>>& list,
                                 const std::string& name) {
  const std::string n = toLowerAscii(name);
  for (const FrameDefinition& f : list)
    if (toLowerAscii(f.name) == n) return &f;
  return nullptr;
}
}  // namespace

const FrameDefinition* RobotProgram::tool(const std::string& name) const { return findFrame(tools, name); }
const FrameDefinition* RobotProgram::frame(const std::string& name) const { return findFrame(frames, name); }

RobotProgram parseRobotProgram(const std::string& text, const std::string& shown, RobotProgramFormat format,
                               PoseConvention csv_convention, bool require_targets) {
  switch (format) {
    case RobotProgramFormat::FanucLs: return fanucLsProgram(text, shown, require_targets);
    case RobotProgramFormat::AbbRapid: return abbRapidProgram(text, shown, require_targets);
    case RobotProgramFormat::KukaDat: return kukaDatProgram(text, shown, require_targets);
    case RobotProgramFormat::PoseCsv: {
      RobotProgram p;
      p.targets = poseCsv(text, shown, csv_convention);
      return p;
    }
  }
  SPHERECAL_ASSERT(false);
}

RobotProgram readRobotProgram(const fs::path& path, RobotProgramFormat format, PoseConvention csv_convention,
                              bool require_targets) {
  return parseRobotProgram(readInputText(path, "poses file"), path.string(), format, csv_convention, require_targets);
}

std::vector<RobotTarget> readRobotTargets(const fs::path& path, RobotProgramFormat format,
                                          PoseConvention csv_convention) {
  return readRobotProgram(path, format, csv_convention).targets;
}

}  // namespace spherecal::cell_io
