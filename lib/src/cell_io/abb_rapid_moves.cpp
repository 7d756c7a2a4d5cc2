// SPDX-License-Identifier: BSD-3-Clause
// ABB RAPID module: the moves' statements, and the tool and work object each uses.
#include <algorithm>
#include <cctype>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/cell_io/text_input.h"
#include "robot_program_internal.h"

namespace spherecal::cell_io {

using namespace detail;

namespace {

/// The uses found, each (target, tool, work object) once, names case aside: a module of many
/// moves holds what its distinct moves do, not a record per move.
struct MoveUses {
  std::vector<RapidMoveUse> list;
  std::set<std::string> seen;
  void add(const RapidMoveUse& u) {
    if (seen.insert(u.target + '\n' + toLowerAscii(u.tool) + '\n' + toLowerAscii(u.wobj)).second) list.push_back(u);
  }
};

/// `p10 := CRobT(\Tool:=tGrip\WObj:=wCell);`: the position read in those frames (the
/// work object wobj0 when \WObj is omitted; without \Tool, the active tool: not known).
void addCrobtUse(const std::string& whole, const std::set<std::string>& targets, MoveUses& out) {
  const std::string lower = toLowerAscii(whole);
  const std::size_t assign = lower.find(":=");
  const std::size_t call = lower.find("crobt", assign == std::string::npos ? 0 : assign);
  if (assign == std::string::npos || call == std::string::npos) return;
  if (trimBlanks(lower.substr(assign + 2, call - assign - 2)) != "") return;
  std::size_t b = assign;
  while (b > 0 && std::isspace(static_cast<unsigned char>(whole[b - 1]))) --b;
  std::size_t e = b;
  while (b > 0 && rapidIdentChar(whole[b - 1])) --b;
  const std::string target = toLowerAscii(whole.substr(b, e - b));
  if (!targets.count(target)) return;
  const std::size_t open = whole.find('(', call), close = whole.rfind(')');
  if (open == std::string::npos || close == std::string::npos || close < open) return;
  RapidMoveUse u;
  u.target = target;
  u.wobj = "wobj0";
  // CRobT has three optional arguments (\TaskRef or \TaskName, \Tool, \WObj): more are no
  // call of it, and are not split.
  const std::vector<std::string> pieces = splitTopLevel(whole.substr(open + 1, close - open - 1), '\\', 5);
  if (pieces.size() > 4) return;
  for (const std::string& piece : pieces) {
    const std::size_t eq = piece.find(":=");
    if (eq == std::string::npos) continue;
    const std::string key = toLowerAscii(trimBlanks(piece.substr(0, eq)));
    const std::string value = trimBlanks(piece.substr(eq + 2));
    if (key == "tool") u.tool = value;
    if (key == "wobj") u.wobj = value;
  }
  if (u.tool.empty() || !std::all_of(u.tool.begin(), u.tool.end(), rapidIdentChar)) return;
  out.add(u);
}

/// The motion instruction of a statement, after any compound header before it ("FOR i FROM
/// 1 TO n DO MoveL ..."): its name (lower case, empty when none), where it starts in the
/// statement and where its arguments do.
struct RapidMotion {
  std::string instr;
  std::size_t begin = 0, args = 0;
};

RapidMotion rapidMotion(const std::string& whole) {
  static const char* kPrefixes[] = {"move", "search", "trigg", "arc", "cap", "spot"};
  RapidMotion m;
  std::string previous;
  for (std::size_t b = 0; b < whole.size(); ++b) {
    if (!std::isalpha(static_cast<unsigned char>(whole[b])) ||
        (b > 0 && (rapidIdentChar(whole[b - 1]) || whole[b - 1] == '.')))
      continue;
    std::size_t e = b;
    while (e < whole.size() && rapidIdentChar(whole[e])) ++e;
    std::string word = toLowerAscii(whole.substr(b, e - b));
    bool motion = false;
    for (const char* k : kPrefixes) motion |= word.rfind(k, 0) == 0;
    // `PROC MoveToScan()`, `TRAP MoveStop`, `x := MoveDist(p1)`: a routine's name or a function
    // call, not an instruction (whose arguments are never in parentheses); the move after the
    // header is the statement's.
    const std::size_t next = whole.find_first_not_of(" \t\r\n", e);
    if (previous == "proc" || previous == "trap" || (next != std::string::npos && whole[next] == '(')) motion = false;
    if (motion) {
      m.instr = word;
      m.begin = b;
      m.args = e;
      break;
    }
    previous = std::move(word);
    b = e;
  }
  return m;
}

/// A positional argument's value: its first part before any `\Optional`, without a `Name:=`.
std::string positionalValue(const std::string& arg) {
  std::string first = trimBlanks(splitTopLevel(arg, '\\', 2)[0]);
  const std::size_t assign = first.find(":=");
  if (assign != std::string::npos && std::all_of(first.begin(), first.begin() + static_cast<std::ptrdiff_t>(assign),
                                                  [](char c) { return rapidIdentChar(c) || c == ' '; }))
    first = trimBlanks(first.substr(assign + 2));
  return first;
}

/// The targets of `targets` a move's arguments name (lower case).
std::vector<std::string> rapidMovedTargets(const std::vector<std::string>& args, const std::set<std::string>& targets) {
  std::vector<std::string> used;
  for (const std::string& a : args) {
    std::string id = positionalValue(a);
    // Offs(p10, 0, 0, 50) and RelTool(p10, ...) move relative to p10, in the same frames.
    const std::string lower_id = toLowerAscii(id);
    if ((lower_id.rfind("offs(", 0) == 0 || lower_id.rfind("reltool(", 0) == 0) && id.back() == ')') {
      const std::size_t open = id.find('(');
      id = trimBlanks(splitTopLevel(id.substr(open + 1, id.size() - open - 2), ',', 2)[0]);
    }
    const std::size_t brace = id.find('{');
    if (brace != std::string::npos && id.back() == '}') id = id.substr(0, brace);  // targets{i}
    const std::string key = toLowerAscii(id);
    if (targets.count(key) && std::find(used.begin(), used.end(), key) == used.end()) used.push_back(key);
  }
  return used;
}

/// More arguments than any motion instruction takes (ArcC of RobotWare 5, the longest, has 9),
/// and more optional arguments than any attaches to one of them.
constexpr std::size_t kMaxMoveArguments = 32;

/// The positional parameters of a motion instruction whose arguments are known, after the
/// RAPID reference: optional arguments (`\ID`, `\V`, `\T`, `\Z`, `\Inpos`, `\WObj`, `\TLoad`,
/// ...) attach to the argument before them and switches (`\Conc,`) stand alone, so neither
/// counts. Empty: an instruction spherecal does not know the arguments of.
std::vector<std::string> rapidLayout(const std::string& instr) {
  const std::vector<std::string> linear = {"ToPoint", "Speed", "Zone", "Tool"};
  std::vector<std::string> circular = linear;
  circular.insert(circular.begin(), "CirPoint");
  for (const std::string motion : {"l", "j", "c"}) {
    std::vector<std::string> layout = motion == "c" ? circular : linear;
    if (instr == "move" + motion) return layout;
    if (instr == "move" + motion + "do" || instr == "move" + motion + "go" || instr == "move" + motion + "ao") {
      layout.insert(layout.end(), {"Signal", "Value"});
      return layout;
    }
    if (instr == "move" + motion + "sync") {
      layout.push_back("ProcName");
      return layout;
    }
    // TriggL: the first trigger between Speed and Zone; TriggLIOs: its trigger data optional.
    if (instr == "trigg" + motion) {
      layout.insert(layout.end() - 2, "Trigg_1");
      return layout;
    }
    if (instr == "trigg" + motion + "ios") return layout;
    // SearchL: no Zone (it stops); Signal and the SearchPoint found before the point.
    if (instr == "search" + motion) {
      layout.erase(layout.end() - 2);
      layout.insert(layout.begin(), {"Signal", "SearchPoint"});
      return layout;
    }
  }
  return {};
}

/// Arc welding, CAP and spot welding moves: their process data before Zone and Tool differ
/// between RobotWare versions (ArcL's Weave is positional in 5, optional in 6), but the tool
/// is the last positional argument in each.
bool toolIsLastArgument(const std::string& instr) {
  static const std::set<std::string> kNames = {"arcl",  "arcc",  "arclstart", "arclend", "arccstart", "arccend",
                                               "capl",  "capc",  "spotl",     "spotj",   "spotml",    "spotmj"};
  return kNames.count(instr) > 0;
}

/// A plain name that may be a tooldata: an identifier, and no robtarget, speed or zone data.
bool toolName(const std::string& name, const std::set<std::string>& targets) {
  if (name.empty() || !std::isalpha(static_cast<unsigned char>(name[0])) ||
      !std::all_of(name.begin(), name.end(), rapidIdentChar))
    return false;
  const std::string lower = toLowerAscii(name);
  const bool data_name =
      lower == "fine" || lower == "vmax" ||
      ((lower[0] == 'v' || lower[0] == 'z') && lower.size() > 1 &&
       std::all_of(lower.begin() + 1, lower.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }));
  return !targets.count(lower) && !data_name;
}

/// The moves of one statement (without its ';'), whose first character is on line `line`.
void addStatementUses(std::string whole, int line, const std::string& shown, const std::set<std::string>& targets,
                      const std::set<std::string>& tools, MoveUses& out) {
  const RapidMotion m = rapidMotion(whole);
  line += static_cast<int>(std::count(whole.begin(), whole.begin() + static_cast<std::ptrdiff_t>(m.begin), '\n'));
  std::replace(whole.begin(), whole.end(), '\n', ' ');
  if (m.instr.empty()) {
    addCrobtUse(whole, targets, out);
    return;
  }
  if (m.instr == "moveabsj" || m.instr == "moveextj") return;
  const std::string name = whole.substr(m.begin, m.args - m.begin);
  // Split no further than any motion instruction reaches: a hostile statement of millions of
  // arguments costs one string, not one each.
  const std::vector<std::string> args = splitTopLevel(whole.substr(m.args), ',', kMaxMoveArguments + 1);
  if (args.size() > kMaxMoveArguments)
    throw InvalidInput(at(shown, line) + name + ": more than " + std::to_string(kMaxMoveArguments) +
                       " arguments (no motion instruction has as many)");
  const std::vector<std::string> used = rapidMovedTargets(args, targets);
  if (used.empty()) return;
  std::vector<std::string> positional;
  RapidMoveUse u;
  u.wobj = "wobj0";
  std::string wobj_tool, named_tool;
  for (const std::string& a : args) {
    const std::vector<std::string> pieces = splitTopLevel(a, '\\', kMaxMoveArguments + 1);
    if (pieces.size() > kMaxMoveArguments)
      throw InvalidInput(at(shown, line) + name + ": an argument with more than " + std::to_string(kMaxMoveArguments - 1) +
                         " optional arguments (no motion instruction has as many)");
    const std::string first = positionalValue(a);
    if (!trimBlanks(pieces[0]).empty()) positional.push_back(first);
    if (tools.count(toLowerAscii(first)) && named_tool.empty()) named_tool = first;
    for (std::size_t k = 1; k < pieces.size(); ++k) {
      const std::string piece = trimBlanks(pieces[k]);
      const std::size_t assign = piece.find(":=");
      if (assign != std::string::npos && toLowerAscii(trimBlanks(piece.substr(0, assign))) == "wobj") {
        u.wobj = trimBlanks(piece.substr(assign + 2));
        wobj_tool = first;
      }
    }
  }
  const std::vector<std::string> layout = rapidLayout(m.instr);
  if (!layout.empty()) {
    // Tool is required: a count that differs is no call of this instruction, and taking some
    // other argument for the tool would misread the target's frame.
    if (positional.size() != layout.size()) {
      std::string names;
      for (const std::string& l : layout) names += (names.empty() ? "" : ", ") + l;
      throw InvalidInput(at(shown, line) + name + ": " + std::to_string(positional.size()) + " arguments, expected " +
                         std::to_string(layout.size()) + " (" + names + ")");
    }
    u.tool = positional[static_cast<std::size_t>(std::find(layout.begin(), layout.end(), "Tool") - layout.begin())];
  } else if (toolIsLastArgument(m.instr) && toolName(positional.empty() ? std::string() : positional.back(), targets)) {
    u.tool = positional.back();
  } else {
    // A procedure (of this module or another) or an instruction not known: only a name that
    // is certainly a tool is taken, the one carrying \WObj or a tooldata of the module.
    u.tool = !wobj_tool.empty() ? wobj_tool : named_tool;
  }
  if (u.tool.empty() || !std::isalpha(static_cast<unsigned char>(u.tool[0])) ||
      !std::all_of(u.tool.begin(), u.tool.end(), rapidIdentChar)) {
    u.tool.clear();
    u.unknown = name + " (line " + std::to_string(line) + ")";
  }
  for (const std::string& t : used) {
    u.target = t;
    out.add(u);
  }
}

}  // namespace

namespace detail {

std::vector<RapidMoveUse> rapidMoveUses(const std::string& text, const std::string& shown,
                                        const std::set<std::string>& targets, const std::set<std::string>& tools) {
  MoveUses out;
  std::string stmt;
  bool in_string = false;
  int line = 1, stmt_line = 1;
  for (char c : text) {
    if (c == '"') in_string = !in_string;
    if (c == ';' && !in_string) {
      addStatementUses(std::move(stmt), stmt_line, shown, targets, tools, out);
      stmt.clear();
      stmt_line = line;
      continue;
    }
    stmt += c;
    if (c == '\n') ++line;
  }
  return out.list;
}

}  // namespace detail
}  // namespace spherecal::cell_io
