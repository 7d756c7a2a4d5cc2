// SPDX-License-Identifier: BSD-3-Clause
// KUKA KRL data list: E6POS/POS/FRAME positions, read and written.
#include "spherecal/cell_io/robot_program.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/cell_io/text_input.h"
#include "robot_program_internal.h"

namespace spherecal::cell_io {

using namespace detail;

namespace {

/// The FDAT of a point: the tool and base it was taught in (KUKA: `XP1` goes with `FP1`).
struct KukaFdat {
  long tool = -1, base = -1;
  bool external_tcp = false;
};

std::string kukaFrameName(const char* table, long n) {
  return n == 0 ? std::string("$NULLFRAME") : std::string(table) + "[" + std::to_string(n) + "]";
}

long fdatNumber(const std::map<std::string, std::string>& fields, const char* key, const std::string& where) {
  const auto it = fields.find(key);
  if (it == fields.end()) return -1;
  const double v = number(it->second, where, key);
  if (v < 0 || v > 999 || v != std::floor(v)) throw InvalidInput(where + key + " " + it->second + ": expected 0..999");
  return static_cast<long>(v);
}

}  // namespace

namespace detail {

RobotProgram kukaDatProgram(const std::string& text, const std::string& shown, bool require_targets) {
  const std::vector<std::string> lines = linesOf(text);
  RobotProgram program;
  std::vector<RobotTarget>& out = program.targets;
  std::map<std::string, int> seen;
  std::map<std::string, KukaFdat> fdats;   // lower-case FDAT name
  std::set<std::string> frame_arrays = {"tool_data", "base_data"};
  std::size_t joint_positions = 0, table_elements = 0, system_frames = 0;
  bool system_list = false;  // DEFDAT $CONFIG and the like: FRAME variables are system frames
  bool in_routine = false;   // between DEF / DEFFCT and END / ENDFCT of a .src
  std::size_t assignments = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int line_no = static_cast<int>(i + 1);
    // Without the comment (';' outside strings).
    std::string s;
    bool in_string = false;
    for (char c : lines[i]) {
      if (c == '"') in_string = !in_string;
      if (c == ';' && !in_string) break;
      s += c;
    }
    s = trimBlanks(s);
    const std::string ls = toLowerAscii(s);
    {
      std::istringstream w(ls);
      std::string w0, w1;
      w >> w0 >> w1;
      if (w0 == "global") w0 = w1;
      if (w0 == "def" || w0 == "deffct") in_routine = true;
      if (w0 == "end" || w0 == "endfct") in_routine = false;
    }
    if (ls.rfind("defdat", 0) == 0) {
      std::istringstream w(s);
      std::string kw, module;
      w >> kw >> module;
      system_list = !module.empty() && module[0] == '$';
      continue;
    }
    const std::size_t brace = s.find('{');
    const std::size_t eq = s.find('=');
    if (eq == std::string::npos && (ls.rfind("decl ", 0) == 0 || ls.rfind("frame ", 0) == 0)) {
      // `DECL FRAME TOOL_DATA[16]`: an array of frames (a frame table, never positions).
      std::istringstream left(ls);
      std::vector<std::string> words;
      for (std::string w; left >> w;) words.push_back(w);
      if (words.size() >= 2 && words[words.size() - 2] == "frame") {
        const std::string& n = words.back();
        if (n.find('[') != std::string::npos) frame_arrays.insert(n.substr(0, n.find('[')));
      }
      continue;
    }
    if (brace == std::string::npos || eq == std::string::npos || eq > brace) continue;
    if (trimBlanks(s.substr(eq + 1, brace - eq - 1)) != "") continue;
    // Left of '=': [GLOBAL] [DECL] [TYPE] NAME
    std::istringstream left(s.substr(0, eq));
    std::vector<std::string> words;
    for (std::string w; left >> w;) words.push_back(w);
    if (words.empty()) continue;
    const std::string name = words.back();
    if (name[0] == '$') continue;  // system variables ($BASE={...}, $TOOL=...) are not positions
    // `xTmp={X 0,...}` in a routine's body is code run each time (in a loop, a new value each
    // pass), not a taught point: those are declared, in the data list or the declaration part.
    if (in_routine && words.size() == 1) {
      ++assignments;
      continue;
    }
    checkName(name, at(shown, line_no));
    std::string type;  // declared: the word before the name, unless that is DECL or GLOBAL
    if (words.size() >= 2) type = toLowerAscii(words[words.size() - 2]);
    if (type == "decl" || type == "global") type.clear();
    const std::size_t close = s.rfind('}');
    if (close == std::string::npos || close < brace)
      throw InvalidInput(at(shown, line_no) + name + ": no closing '}' on the line");
    std::string value = s.substr(brace + 1, close - brace - 1);
    // `{POS: X 100, ...}`: an aggregate may name its type; it must be the declared one.
    const std::size_t colon = value.find(':');
    const std::string prefix = colon == std::string::npos ? std::string() : trimBlanks(value.substr(0, colon));
    if (!prefix.empty() && std::all_of(prefix.begin(), prefix.end(), rapidIdentChar)) {
      if (!type.empty() && toLowerAscii(prefix) != type)
        throw InvalidInput(at(shown, line_no) + name + ": declared " + words[words.size() - 2] + ", but its value is of type " +
                           prefix + " ({" + prefix + ": ...})");
      type = toLowerAscii(prefix);
      value = value.substr(colon + 1);
    }
    std::map<std::string, std::string> fields;
    for (const std::string& item : splitTopLevel(value, ',')) {
      const std::string it = trimBlanks(item);
      if (it.empty()) continue;
      const std::size_t sp = it.find_first_of(" \t");
      const std::string key = toLowerAscii(sp == std::string::npos ? it : it.substr(0, sp));
      if (fields.count(key))  // {X 100, ..., X 5}: which one the controller takes is not ours to guess
        throw InvalidInput(at(shown, line_no) + name + ": " + quoteInput(key) + " given twice");
      fields[key] = sp == std::string::npos ? "" : trimBlanks(it.substr(sp));
    }
    if (type == "fdat") {
      KukaFdat f;
      f.tool = fdatNumber(fields, "tool_no", at(shown, line_no) + name + " ");
      f.base = fdatNumber(fields, "base_no", at(shown, line_no) + name + " ");
      f.external_tcp = toLowerAscii(fields["ipo_frame"]) == "#tcp";
      fdats[toLowerAscii(name)] = f;
      continue;
    }
    const bool cartesian_type = type == "e6pos" || type == "pos" || type == "frame";
    const bool has_any = fields.count("x") || fields.count("y") || fields.count("z") ||
                         fields.count("a") || fields.count("b") || fields.count("c");
    if (fields.count("a1") && !has_any) {
      ++joint_positions;
      continue;
    }
    if (!cartesian_type && !has_any) continue;  // FDAT, PDAT, LDAT and other structures
    RobotTarget target;
    target.name = name;
    target.line = line_no;
    target.convention = PoseConvention::Kuka;
    std::vector<double> v;
    for (const char* key : {"x", "y", "z", "a", "b", "c"}) {
      if (!fields.count(key))
        throw InvalidInput(at(shown, line_no) + name + ": no " + std::string(1, static_cast<char>(std::toupper(key[0]))) +
                           " component (a Cartesian position needs X, Y, Z, A, B, C)");
      v.push_back(number(fields[key], at(shown, line_no),
                         name + " " + std::string(1, static_cast<char>(std::toupper(key[0])))));
    }
    target.position = {v[0], v[1], v[2]};
    target.rotation = {v[3], v[4], v[5]};
    const std::size_t bracket = name.find('[');
    const std::string table = toLowerAscii(name.substr(0, bracket));
    if (bracket != std::string::npos && frame_arrays.count(table)) {
      // TOOL_DATA[n] / BASE_DATA[n] (the tools and bases positions refer to), REF_PT[n], ...
      ++table_elements;
      if (table == "tool_data" || table == "base_data") {
        FrameDefinition f;
        f.name = (table == "tool_data" ? "TOOL_DATA" : "BASE_DATA") + name.substr(bracket);
        f.line = line_no;
        try {
          f.pose = target.pose();
        } catch (const InvalidInput& e) {
          throw InvalidInput(at(shown, line_no) + name + ": " + e.what());
        }
        (table == "tool_data" ? program.tools : program.frames).push_back(f);
      }
      continue;
    }
    if (system_list && type == "frame") {
      ++system_frames;  // $CONFIG's TOOL_CORR, BASE_CORR, REF_TOOL ...: corrections, not positions
      continue;
    }
    addTarget(out, seen, std::move(target), shown);
  }
  // Each point's FDAT: X<name> with F<name> (the inline forms' naming).
  std::size_t with_fdat = 0;
  for (RobotTarget& t : out) {
    if (t.name.size() < 2 || std::toupper(static_cast<unsigned char>(t.name[0])) != 'X') continue;
    const auto it = fdats.find("f" + toLowerAscii(t.name.substr(1)));
    if (it == fdats.end()) continue;
    ++with_fdat;
    if (it->second.tool >= 0) t.tool = kukaFrameName("TOOL_DATA", it->second.tool);
    if (it->second.base >= 0) t.frame = kukaFrameName("BASE_DATA", it->second.base);
    t.external_tcp = it->second.external_tcp;
  }
  if (joint_positions)
    program.notes.push_back(std::to_string(joint_positions) + " joint position" + (joint_positions == 1 ? "" : "s") +
                            " (E6AXIS/AXIS) skipped");
  if (assignments)
    program.notes.push_back(std::to_string(assignments) + " assignment" + (assignments == 1 ? "" : "s") +
                            " in routine bodies (NAME={...} without a type) skipped: code, not taught positions");
  if (table_elements)
    program.notes.push_back(std::to_string(table_elements) + " frame table element" + (table_elements == 1 ? "" : "s") +
                            " (TOOL_DATA[n], BASE_DATA[n], ...) read as frames, not positions");
  if (system_frames)
    program.notes.push_back(std::to_string(system_frames) + " FRAME variable" + (system_frames == 1 ? "" : "s") +
                            " of a system data list skipped (corrections, not positions)");
  if (!out.empty() && with_fdat < out.size() && with_fdat > 0)
    program.notes.push_back(std::to_string(out.size() - with_fdat) + " of " + std::to_string(out.size()) +
                            " positions have no FDAT (tool and base unstated)");
  if (out.empty() && require_targets)
    throw InvalidInput(shown + ": KRL: no Cartesian position (E6POS, POS or FRAME with X, Y, Z, A, B, C)" +
                       (joint_positions ? " (only " + std::to_string(joint_positions) +
                                              " joint positions E6AXIS/AXIS, which spherecal cannot use)"
                                        : std::string()));
  return program;
}

}  // namespace detail

std::vector<RobotTarget> parseKukaDat(const std::string& text, const std::string& shown) {
  return kukaDatProgram(text, shown, true).targets;
}

namespace {
/// The number of "TOOL_DATA[n]" / "BASE_DATA[n]" (0: empty or $NULLFRAME, the flange / base).
long kukaFrameNumber(const std::string& name, const char* table, const std::string& target) {
  if (name.empty() || isNullFrame(name)) return 0;
  const std::string p = std::string(table) + "[";
  const std::string digits = name.size() > p.size() + 1 && name.compare(0, p.size(), p) == 0 && name.back() == ']'
                                 ? name.substr(p.size(), name.size() - p.size() - 1)
                                 : "";
  if (digits.empty() || digits.size() > 3 || digits.find_first_not_of("0123456789") != std::string::npos)
    throw InvalidInput(target + ": " + quoteInput(name) + " is no KUKA " + table + "[n]");
  return std::stol(digits);
}
}  // namespace

std::string formatKukaDat(const std::vector<RobotTarget>& targets, const std::string& module) {
  std::vector<std::pair<long, long>> tool_base;
  bool framed = false;
  for (const RobotTarget& t : targets) {
    tool_base.emplace_back(kukaFrameNumber(t.tool, "TOOL_DATA", t.name), kukaFrameNumber(t.frame, "BASE_DATA", t.name));
    framed = framed || tool_base.back().first != 0 || tool_base.back().second != 0;
  }
  std::ostringstream o;
  o << "&ACCESS RVP\n&REL 1\nDEFDAT  " << identifier(module, "SPHERECAL") << "\n";
  if (!framed) {
    o << ";Flange in the robot base ($TOOL = $NULLFRAME, $BASE = $ROBROOT): mm, deg, R = Rz(A) Ry(B) Rx(C)\n";
  } else {
    // One line per distinct tool / base, in order of first use.
    std::vector<std::pair<long, long>> seen;
    for (const auto& tb : tool_base)
      if (std::find(seen.begin(), seen.end(), tb) == seen.end()) seen.push_back(tb);
    for (const auto& [tool, base] : seen)
      o << ";" << (tool ? "TCP of TOOL_DATA[" + std::to_string(tool) + "]" : std::string("Flange ($NULLFRAME)"))
        << " in " << (base ? "BASE_DATA[" + std::to_string(base) + "]" : std::string("the robot base ($NULLFRAME)"))
        << " (each point's FDAT: TOOL_NO, BASE_NO): mm, deg, R = Rz(A) Ry(B) Rx(C)\n";
  }
  std::set<std::string> used;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const RobotTarget& t = targets[i];
    std::string name = identifier(t.name, "XP" + std::to_string(i + 1));
    if (!used.insert(toLowerAscii(name)).second) name = "XP" + std::to_string(i + 1) + "_" + std::to_string(i);
    const std::vector<double> abc = valuesIn(t, PoseConvention::Kuka);
    o << "DECL E6POS " << name << "={X " << fixed(t.position.x(), 4) << ",Y " << fixed(t.position.y(), 4)
      << ",Z " << fixed(t.position.z(), 4) << ",A " << fixed(abc[0], 5) << ",B " << fixed(abc[1], 5)
      << ",C " << fixed(abc[2], 5) << "}\n";
    // The FDAT pairs with the point as X<name> / F<name> (the parser's and KUKA's naming).
    if (framed && name.size() > 1 && (name[0] == 'X' || name[0] == 'x'))
      o << "DECL FDAT F" << name.substr(1) << "={TOOL_NO " << tool_base[i].first << ",BASE_NO " << tool_base[i].second
        << ",IPO_FRAME #BASE}\n";
  }
  o << "ENDDAT\n";
  return o.str();
}

}  // namespace spherecal::cell_io
