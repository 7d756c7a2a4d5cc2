// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the cell_io room: the helpers that the robot program readers and writers share
// (robot_program.cpp, fanuc_ls.cpp, abb_rapid.cpp, abb_rapid_moves.cpp, kuka_krl.cpp).
#include <cstddef>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "spherecal/cell_io/robot_program.h"

namespace spherecal::cell_io::detail {

/// A position's name goes into messages and pairs with profile file names: a real one is a
/// short identifier (RAPID and KRL allow 32 characters), never holds control characters.
constexpr std::size_t kMaxNameChars = 64;
void checkName(const std::string& name, const std::string& where);

/// "shown:line: ", the place of a message.
std::string at(const std::string& shown, int line);

/// `decimals` fixed decimals, as controllers write them; a value that rounds to zero is
/// written "0.000", never "-0.000".
std::string fixed(double v, int decimals);

/// Number of a vendor file: strict decimal, finite; `what` names the value.
double number(const std::string& token, const std::string& where, const std::string& what);

/// Adds `t` unless its name is taken (names compare case-insensitively: RAPID and KRL do).
void addTarget(std::vector<RobotTarget>& out, std::map<std::string, int>& seen, RobotTarget t,
               const std::string& shown);

/// The lines of `text`, without their CR.
std::vector<std::string> linesOf(const std::string& text);

/// Split on `sep` outside single/double quotes, brackets and braces; into `max_parts` parts at
/// most, the last holding the rest of `s` unsplit (a bound on hostile input).
std::vector<std::string> splitTopLevel(const std::string& s, char sep,
                                       std::size_t max_parts = static_cast<std::size_t>(-1));

/// A RAPID/KRL identifier from `name` (letters, digits, '_', starting with a letter).
std::string identifier(const std::string& name, const std::string& fallback);

/// "a, b, c" for messages; past `max` names "a, b, ... (12 more)".
std::string joinNames(const std::vector<std::string>& names, std::size_t max = 8);

/// The format's whole-program parsers (fanuc_ls.cpp, abb_rapid.cpp, kuka_krl.cpp);
/// `require_targets`: a file without any position is an error.
RobotProgram fanucLsProgram(const std::string& text, const std::string& shown, bool require_targets);
RobotProgram abbRapidProgram(const std::string& text, const std::string& shown, bool require_targets);
RobotProgram kukaDatProgram(const std::string& text, const std::string& shown, bool require_targets);

/// A RAPID identifier's character: letter, digit or '_' (abb_rapid.cpp).
bool rapidIdentChar(char c);

/// A robtarget a RAPID statement moves to or reads (lower case), with the tool and work
/// object it does so with; `unknown`: the tool could not be told (tool empty), the call
/// and its line ("MoveSafe (line 12)").
struct RapidMoveUse {
  std::string target, tool, wobj, unknown;
};

/// Statements of moves (MoveL p10, v100, fine, tool1\WObj:=wobj1;) and what they use: the
/// tool is the Tool argument of the motion instructions whose arguments are known (MoveL,
/// MoveJ, MoveC and their DO/GO/AO/Sync variants, SearchL/J/C, TriggL/J/C, TriggLIOs/JIOs;
/// the last argument of Arc, Cap and Spot moves); of any other call, the argument carrying
/// `\WObj:=`, else one naming a tooldata of `tools` (lower case) or tool0. The work object is
/// `\WObj:=`'s, else wobj0. A known instruction with another argument count is refused
/// naming `shown` and its line (abb_rapid_moves.cpp).
std::vector<RapidMoveUse> rapidMoveUses(const std::string& text, const std::string& shown,
                                        const std::set<std::string>& targets, const std::set<std::string>& tools);

/// The rotation of `t` in `convention`'s values.
std::vector<double> valuesIn(const RobotTarget& t, PoseConvention convention);

}  // namespace spherecal::cell_io::detail
