// SPDX-License-Identifier: BSD-3-Clause
// ABB RAPID module: the moves' statements, and the tool and work object each uses.
#include <algorithm>
#include <cctype>
#include <set>
#include <string>
#include <vector>

#include "spherecal/cell_io/text_input.h"
#include "robot_program_internal.h"

namespace spherecal::cell_io {

using namespace detail;

namespace {

/// `p10 := CRobT(\Tool:=tGrip\WObj:=wCell);`: the position read in those frames (the
/// work object wobj0 when \WObj is omitted; without \Tool, the active tool: not known).
void addCrobtUse(const std::string& whole, const std::set<std::string>& targets, std::vector<RapidMoveUse>& out) {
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
  for (const std::string& piece : splitTopLevel(whole.substr(open + 1, close - open - 1), '\\')) {
    const std::size_t eq = piece.find(":=");
    if (eq == std::string::npos) continue;
    const std::string key = toLowerAscii(trimBlanks(piece.substr(0, eq)));
    const std::string value = trimBlanks(piece.substr(eq + 2));
    if (key == "tool") u.tool = value;
    if (key == "wobj") u.wobj = value;
  }
  if (u.tool.empty() || !std::all_of(u.tool.begin(), u.tool.end(), rapidIdentChar)) return;
  out.push_back(u);
}

/// The motion instruction of a statement, after any compound header before it ("FOR i FROM
/// 1 TO n DO MoveL ..."): its name (lower case, empty when none), the statement from it and
/// where its arguments start in that.
struct RapidMotion {
  std::string instr, statement;
  std::size_t args = 0;
};

RapidMotion rapidMotion(const std::string& whole) {
  static const char* kPrefixes[] = {"move", "search", "trigg", "arc", "cap", "spot"};
  RapidMotion m;
  for (std::size_t b = 0; b < whole.size(); ++b) {
    if (!std::isalpha(static_cast<unsigned char>(whole[b])) ||
        (b > 0 && (rapidIdentChar(whole[b - 1]) || whole[b - 1] == '.')))
      continue;
    std::size_t e = b;
    while (e < whole.size() && rapidIdentChar(whole[e])) ++e;
    const std::string word = toLowerAscii(whole.substr(b, e - b));
    bool motion = false;
    for (const char* k : kPrefixes) motion |= word.rfind(k, 0) == 0;
    if (motion) {
      m.statement = whole.substr(b);
      m.instr = word;
      m.args = e - b;
      break;
    }
    b = e;
  }
  return m;
}

/// The targets of `targets` a move's arguments name (lower case).
std::vector<std::string> rapidMovedTargets(const std::vector<std::string>& args, const std::set<std::string>& targets) {
  std::vector<std::string> used;
  for (const std::string& a : args) {
    std::string id = trimBlanks(a);
    // Offs(p10, 0, 0, 50) and RelTool(p10, ...) move relative to p10, in the same frames.
    const std::string lower_id = toLowerAscii(id);
    if ((lower_id.rfind("offs(", 0) == 0 || lower_id.rfind("reltool(", 0) == 0) && id.back() == ')') {
      const std::size_t open = id.find('(');
      id = trimBlanks(splitTopLevel(id.substr(open + 1, id.size() - open - 2), ',')[0]);
    }
    const std::size_t brace = id.find('{');
    if (brace != std::string::npos && id.back() == '}') id = id.substr(0, brace);  // targets{i}
    if (targets.count(toLowerAscii(id))) used.push_back(toLowerAscii(id));
  }
  return used;
}

/// The moves of one statement (newlines made blanks, without its ';').
void addStatementUses(const std::string& whole, const std::set<std::string>& targets,
                      const std::set<std::string>& tools, std::vector<RapidMoveUse>& out) {
  const RapidMotion m = rapidMotion(whole);
  if (m.instr.empty()) {
    addCrobtUse(whole, targets, out);
    return;
  }
  if (m.instr == "moveabsj" || m.instr == "moveextj") return;
  const std::vector<std::string> args = splitTopLevel(m.statement.substr(m.args), ',');
  const std::vector<std::string> used = rapidMovedTargets(args, targets);
  if (used.empty()) return;
  RapidMoveUse u;
  u.wobj = "wobj0";
  std::string named_tool;
  for (const std::string& a : args) {
    const std::vector<std::string> pieces = splitTopLevel(a, '\\');
    const std::string first = trimBlanks(pieces[0]);
    if (tools.count(toLowerAscii(first)) && named_tool.empty()) named_tool = first;
    for (std::size_t k = 1; k < pieces.size(); ++k) {
      const std::string piece = trimBlanks(pieces[k]);
      const std::size_t assign = piece.find(":=");
      if (assign != std::string::npos && toLowerAscii(trimBlanks(piece.substr(0, assign))) == "wobj") {
        u.wobj = trimBlanks(piece.substr(assign + 2));
        u.tool = first;
      }
    }
  }
  if (u.tool.empty()) u.tool = named_tool;
  // A tool declared in another module (the usual set-up: tooldata in the system module) is not
  // in `tools`: it is the move's last argument (Tool, before \WObj, \TLoad...), when that is a
  // plain name and no target, speed or zone. Left out, the target read as the flange's.
  if (u.tool.empty() && !args.empty()) {
    const std::string last = trimBlanks(splitTopLevel(args.back(), '\\')[0]);
    const std::string lower = toLowerAscii(last);
    const bool data_name =
        lower == "fine" || lower == "vmax" ||
        ((lower[0] == 'v' || lower[0] == 'z') && lower.size() > 1 &&
         std::all_of(lower.begin() + 1, lower.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }));
    if (!last.empty() && !targets.count(lower) && !data_name) u.tool = last;
  }
  if (u.tool.empty() || !std::isalpha(static_cast<unsigned char>(u.tool[0])) ||
      !std::all_of(u.tool.begin(), u.tool.end(), rapidIdentChar))
    return;
  for (const std::string& t : used) {
    u.target = t;
    out.push_back(u);
  }
}

}  // namespace

namespace detail {

std::vector<RapidMoveUse> rapidMoveUses(const std::string& text, const std::set<std::string>& targets,
                                        const std::set<std::string>& tools) {
  std::vector<RapidMoveUse> out;
  std::string stmt;
  bool in_string = false;
  for (char c : text) {
    if (c == '"') in_string = !in_string;
    if (c == ';' && !in_string) {
      addStatementUses(stmt, targets, tools, out);
      stmt.clear();
      continue;
    }
    stmt += c == '\n' ? ' ' : c;
  }
  return out;
}

}  // namespace detail
}  // namespace spherecal::cell_io
