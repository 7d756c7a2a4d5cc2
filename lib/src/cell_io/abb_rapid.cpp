// SPDX-License-Identifier: BSD-3-Clause
// ABB RAPID module: robtarget declarations, read and written.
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

/// RAPID without comments ('!' to the end of the line, outside strings); newlines kept.
std::string stripRapidComments(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_string = false, in_comment = false;
  for (char c : text) {
    if (c == '\n') {
      in_comment = false;
      in_string = false;
      out += c;
      continue;
    }
    if (in_comment) continue;
    if (c == '"') in_string = !in_string;
    if (c == '!' && !in_string) {
      in_comment = true;
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

namespace {

/// Reads the declarations `<type> NAME[{size}] := <aggregate>` of one data type.
class RapidScanner {
 public:
  RapidScanner(const std::string& text, const std::string& shown) : text_(text), lower_(toLowerAscii(text)), shown_(shown) {}

  /// One declaration of `type` found at `pos` (the keyword).
  struct Decl {
    std::string name;
    int line = 0;
    long size = -1;           ///< -1: not an array
    std::string aggregate;    ///< without the outer brackets; empty: no value
    int aggregate_line = 0;   ///< line of its opening '['
  };

  /// Every declaration of `type` (a whole word), in file order; array sizes may name a num
  /// constant of `constants`. A value is bounded by kMaxAggregateChars per element.
  std::vector<Decl> declarations(const std::string& type, const std::map<std::string, long>& constants) {
    std::vector<Decl> out;
    for (std::size_t pos = lower_.find(type); pos != std::string::npos; pos = lower_.find(type, pos + 1)) {
      const std::size_t after = pos + type.size();
      if ((pos > 0 && rapidIdentChar(lower_[pos - 1])) || (after < lower_.size() && rapidIdentChar(lower_[after]))) continue;
      const int line_no = lineOf(pos);
      std::size_t p = skipBlanks(after);
      const std::size_t name_begin = p;
      while (p < text_.size() && rapidIdentChar(text_[p])) ++p;
      Decl d;
      d.name = text_.substr(name_begin, p - name_begin);
      d.line = line_no;
      if (d.name.empty()) continue;  // a parameter list "(robtarget)"
      checkName(d.name, at(shown_, line_no));
      p = skipBlanks(p);
      if (p < text_.size() && text_[p] == '{') {
        const std::size_t close = text_.find('}', p);
        if (close == std::string::npos)
          throw InvalidInput(at(shown_, line_no) + type + " " + d.name + ": unterminated '{' of the array size");
        const std::string dim = trimBlanks(text_.substr(p + 1, close - p - 1));
        if (dim.find(',') != std::string::npos)
          throw InvalidInput(at(shown_, line_no) + type + " " + d.name + ": array size " + quoteInput(dim.substr(0, 60)) +
                             ": arrays of more than one dimension are not supported");
        d.size = arraySize(dim, constants, type + " " + d.name, line_no);
        p = skipBlanks(close + 1);
      }
      if (text_.compare(p, 2, ":=") != 0) {
        out.push_back(d);  // declaration without a value, or a parameter
        continue;
      }
      p = skipBlanks(p + 2);
      if (p >= text_.size() || text_[p] != '[')
        throw InvalidInput(at(shown_, line_no) + type + " " + d.name + ": expected '[' after ':='");
      // The aggregate up to its matching ']'; an array's may be long, one element may not.
      int depth = 0;
      std::size_t end = p;
      const std::size_t budget = kMaxAggregateChars * static_cast<std::size_t>(d.size > 0 ? d.size + 1 : 1);
      const std::size_t limit = std::min(text_.size(), p + budget);
      bool in_string = false;
      for (; end < limit; ++end) {
        if (text_[end] == '"') in_string = !in_string;
        if (in_string) continue;
        if (text_[end] == '[') ++depth;
        if (text_[end] == ']' && --depth == 0) break;
        if (text_[end] == ';') break;
      }
      if (end >= limit || depth != 0)
        throw InvalidInput(at(shown_, line_no) + type + " " + d.name + ": unbalanced '[' ... ']'" +
                           (end >= limit && limit < text_.size()
                                ? " within " + std::to_string(budget) + " characters"
                                : std::string()));
      d.aggregate = text_.substr(p + 1, end - p - 1);
      d.aggregate_line = line_no + static_cast<int>(std::count(text_.begin() + static_cast<std::ptrdiff_t>(pos),
                                                               text_.begin() + static_cast<std::ptrdiff_t>(p), '\n'));
      out.push_back(d);
    }
    return out;
  }

  /// `CONST|PERS|VAR num NAME := <integer>;`: the sizes arrays may be declared with.
  std::map<std::string, long> numConstants() {
    std::map<std::string, long> out;
    for (const Decl& d : declarationsOfNum()) out[toLowerAscii(d.name)] = d.size;
    return out;
  }

  int lineOf(std::size_t pos) {
    if (pos < counted_) {  // rare: a second pass; count from the start
      counted_ = 0;
      line_ = 1;
    }
    line_ += static_cast<int>(std::count(text_.begin() + static_cast<std::ptrdiff_t>(counted_),
                                         text_.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
    counted_ = pos;
    return line_;
  }

 private:
  std::size_t skipBlanks(std::size_t p) const {
    while (p < text_.size() && std::isspace(static_cast<unsigned char>(text_[p]))) ++p;
    return p;
  }

  long arraySize(const std::string& dim, const std::map<std::string, long>& constants, const std::string& what,
                 int line_no) const {
    if (!dim.empty() && dim.find_first_not_of("0123456789") == std::string::npos && dim.size() <= 6)
      return std::stol(dim);
    const auto it = constants.find(toLowerAscii(dim));
    if (it == constants.end())
      throw InvalidInput(at(shown_, line_no) + what + ": array size " + quoteInput(dim) +
                         " is neither a number nor a num constant of this module");
    return it->second;
  }

  /// `num NAME := 20;` (integers 1..100000 only: the sizes of arrays).
  std::vector<Decl> declarationsOfNum() {
    std::vector<Decl> out;
    const std::string type = "num";
    for (std::size_t pos = lower_.find(type); pos != std::string::npos; pos = lower_.find(type, pos + 1)) {
      const std::size_t after = pos + type.size();
      if ((pos > 0 && rapidIdentChar(lower_[pos - 1])) || (after < lower_.size() && rapidIdentChar(lower_[after]))) continue;
      std::size_t p = skipBlanks(after);
      const std::size_t name_begin = p;
      while (p < text_.size() && rapidIdentChar(text_[p])) ++p;
      Decl d;
      d.name = text_.substr(name_begin, p - name_begin);
      p = skipBlanks(p);
      if (d.name.empty() || text_.compare(p, 2, ":=") != 0) continue;
      // A size constant is short: look no further than 32 characters (linear on any input).
      const auto end = text_.begin() + static_cast<std::ptrdiff_t>(std::min(text_.size(), p + 32));
      const std::size_t semi = static_cast<std::size_t>(std::find(text_.begin() + static_cast<std::ptrdiff_t>(p), end, ';') -
                                                        text_.begin());
      if (semi >= std::min(text_.size(), p + 32)) continue;
      const std::string v = trimBlanks(text_.substr(p + 2, semi - p - 2));
      if (v.empty() || v.size() > 6 || v.find_first_not_of("0123456789") != std::string::npos) continue;
      d.size = std::stol(v);
      out.push_back(d);
    }
    return out;
  }

  const std::string& text_;
  const std::string lower_;
  const std::string& shown_;
  std::size_t counted_ = 0;  // line numbers counted incrementally: linear in the file size
  int line_ = 1;
};

/// `[x, y, z], [q1, q2, q3, q4]` pose parts of a split aggregate.
std::vector<double> numberList(const std::vector<std::string>& parts, std::size_t k, std::size_t n,
                               const std::string& where, const std::string& what) {
  if (k >= parts.size()) throw InvalidInput(where + ": no " + what);
  const std::string s = trimBlanks(parts[k]);
  if (s.size() < 2 || s.front() != '[' || s.back() != ']')
    throw InvalidInput(where + ": " + what + " must be [" + std::to_string(n) + " numbers], got " + quoteInput(s));
  const std::vector<std::string> items = splitTopLevel(s.substr(1, s.size() - 2), ',');
  if (items.size() != n)
    throw InvalidInput(where + ": " + what + " has " + std::to_string(items.size()) + " numbers, expected " +
                       std::to_string(n));
  std::vector<double> v;
  for (std::size_t j = 0; j < n; ++j) v.push_back(number(items[j], where + " ", what));
  return v;
}

/// A pose `[[x,y,z],[q1,q2,q3,q4]]` (ABB pose data: tframe, uframe, oframe).
Eigen::Isometry3d rapidPose(const std::string& s, const std::string& where, const std::string& what) {
  const std::string t = trimBlanks(s);
  if (t.size() < 2 || t.front() != '[' || t.back() != ']')
    throw InvalidInput(where + ": " + what + " must be [[x,y,z],[q1,q2,q3,q4]], got " + quoteInput(t));
  const std::vector<std::string> parts = splitTopLevel(t.substr(1, t.size() - 2), ',');
  RobotTarget r;
  const std::vector<double> xyz = numberList(parts, 0, 3, where, what + " trans");
  r.position = {xyz[0], xyz[1], xyz[2]};
  r.rotation = numberList(parts, 1, 4, where, what + " rot");
  r.convention = PoseConvention::Quaternion;
  try {
    return r.pose();
  } catch (const InvalidInput& e) {
    throw InvalidInput(where + ": " + what + ": " + e.what());
  }
}

bool rapidBool(const std::string& s, const std::string& where, const std::string& what) {
  const std::string t = toLowerAscii(trimBlanks(s));
  if (t == "true") return true;
  if (t == "false") return false;
  throw InvalidInput(where + ": " + what + ": expected TRUE or FALSE, got " + quoteInput(trimBlanks(s)));
}

/// The robtarget of one aggregate `[x,y,z],[q1..q4],[cf..],[eax..]` (outer brackets removed).
RobotTarget rapidTarget(const std::string& agg, const std::string& name, int line_no, const std::string& shown) {
  const std::string where = at(shown, line_no) + "robtarget " + name;
  const std::vector<std::string> parts = splitTopLevel(agg, ',');
  if (parts.size() != 4)
    throw InvalidInput(where + ": expected [[x,y,z],[q1,q2,q3,q4],[cf...],[eax...]], got " +
                       std::to_string(parts.size()) + " parts");
  RobotTarget target;
  target.name = name;
  target.line = line_no;
  target.convention = PoseConvention::Quaternion;
  const std::vector<double> xyz = numberList(parts, 0, 3, where, "trans");
  target.position = {xyz[0], xyz[1], xyz[2]};
  target.rotation = numberList(parts, 1, 4, where, "rot");
  return target;
}

/// What the robtargets of a module are: the targets (into `program`), each array element's
/// array (element name -> array name, lower case) and every robtarget and array name.
struct RapidTargets {
  std::map<std::string, std::string> array_of;
  std::set<std::string> names;
};

RapidTargets rapidRobtargets(RapidScanner& scan, const std::map<std::string, long>& constants,
                             const std::string& shown, RobotProgram& program) {
  RapidTargets r;
  std::map<std::string, int> seen;
  std::vector<std::string> unset;  // all-zero values
  for (const RapidScanner::Decl& d : scan.declarations("robtarget", constants)) {
    if (d.aggregate.empty() && d.size < 0) continue;
    if (d.aggregate.empty()) continue;  // an array without a value
    r.names.insert(toLowerAscii(d.name));
    // RAPID's value of a robtarget never assigned is all zeros, a zero quaternion included
    // (PERS arrays filled at run time keep it in their unused elements): no pose, skipped.
    auto add = [&](RobotTarget t) {
      if (std::all_of(t.rotation.begin(), t.rotation.end(), [](double q) { return q == 0; }))
        unset.push_back(t.name);
      else
        addTarget(program.targets, seen, std::move(t), shown);
    };
    if (d.size < 0) {
      add(rapidTarget(d.aggregate, d.name, d.line, shown));
      continue;
    }
    const std::vector<std::string> elements = splitTopLevel(d.aggregate, ',');
    if (static_cast<long>(elements.size()) != d.size)
      throw InvalidInput(at(shown, d.line) + "robtarget " + d.name + "{" + std::to_string(d.size) + "}: " +
                         std::to_string(elements.size()) + " values, expected " + std::to_string(d.size));
    int element_line = d.aggregate_line;  // elements of a multi-line array name their own line
    for (std::size_t k = 0; k < elements.size(); ++k) {
      const std::string& raw_element = elements[k];
      const std::size_t lead = raw_element.find_first_not_of(" \t\r\n");
      element_line += static_cast<int>(std::count(raw_element.begin(), raw_element.begin() +
                                                  static_cast<std::ptrdiff_t>(lead == std::string::npos ? 0 : lead), '\n'));
      const int line_k = element_line;
      element_line += static_cast<int>(std::count(raw_element.begin() + static_cast<std::ptrdiff_t>(
                                                      lead == std::string::npos ? 0 : lead),
                                                  raw_element.end(), '\n'));
      const std::string e = trimBlanks(elements[k]);
      const std::string name = d.name + "{" + std::to_string(k + 1) + "}";
      if (e.size() < 2 || e.front() != '[' || e.back() != ']')
        throw InvalidInput(at(shown, line_k) + "robtarget " + name + ": expected [[x,y,z],[q1,q2,q3,q4],...], got " +
                           quoteInput(e.substr(0, 60)));
      add(rapidTarget(e.substr(1, e.size() - 2), name, line_k, shown));
      r.array_of[toLowerAscii(name)] = toLowerAscii(d.name);
    }
  }
  if (!unset.empty())
    program.notes.push_back(std::to_string(unset.size()) + " robtarget value" + (unset.size() == 1 ? "" : "s") +
                            " with a zero quaternion (never assigned) skipped: " + joinNames(unset, 4));
  return r;
}

/// The module's tooldata and wobjdata (into `program.tools` / `program.frames`).
void rapidFrameData(RapidScanner& scan, const std::map<std::string, long>& constants, const std::string& shown,
                    RobotProgram& program) {
  for (const RapidScanner::Decl& d : scan.declarations("tooldata", constants)) {
    if (d.aggregate.empty() || d.size >= 0) continue;
    const std::string where = at(shown, d.line) + "tooldata " + d.name;
    const std::vector<std::string> parts = splitTopLevel(d.aggregate, ',');
    if (parts.size() != 3) throw InvalidInput(where + ": expected [robhold, tframe, tload], got " + std::to_string(parts.size()) + " parts");
    FrameDefinition f;
    f.name = d.name;
    f.line = d.line;
    f.pose = rapidPose(parts[1], where, "tframe");
    if (!rapidBool(parts[0], where, "robhold"))
      f.unusable = "robhold FALSE: a stationary tool (the robot holds the work object)";
    program.tools.push_back(f);
  }
  for (const RapidScanner::Decl& d : scan.declarations("wobjdata", constants)) {
    if (d.aggregate.empty() || d.size >= 0) continue;
    const std::string where = at(shown, d.line) + "wobjdata " + d.name;
    const std::vector<std::string> parts = splitTopLevel(d.aggregate, ',');
    if (parts.size() != 5)
      throw InvalidInput(where + ": expected [robhold, ufprog, ufmec, uframe, oframe], got " + std::to_string(parts.size()) + " parts");
    FrameDefinition f;
    f.name = d.name;
    f.line = d.line;
    f.pose = rapidPose(parts[3], where, "uframe") * rapidPose(parts[4], where, "oframe");
    const std::string ufmec = trimBlanks(parts[2]);
    if (rapidBool(parts[0], where, "robhold"))
      f.unusable = "robhold TRUE: the robot holds the work object";
    else if (!rapidBool(parts[1], where, "ufprog") || (ufmec != "\"\"" && !ufmec.empty()))
      f.unusable = "moved by mechanical unit " + ufmec + " (ufprog FALSE or ufmec set)";
    program.frames.push_back(f);
  }
}

/// Tool and work object of each robtarget from the moves that use it (arrays: any element).
/// RAPID names are case-insensitive: `tGrip` and `TGRIP` are one tool, labelled as the module
/// first spells it (its declaration, else its first move), so that every label agrees.
void rapidTargetFrames(const std::string& text, const std::string& shown, const RapidTargets& found,
                       RobotProgram& program) {
  std::map<std::string, std::set<std::pair<std::string, std::string>>> used;
  std::map<std::string, std::string> spelling;  // lower case -> as first written
  auto spelled = [&](const std::string& name) { return spelling.emplace(toLowerAscii(name), name).first->second; };
  std::set<std::string> tool_names = {"tool0"};
  for (const FrameDefinition& f : program.tools) tool_names.insert(toLowerAscii(spelled(f.name)));
  for (const FrameDefinition& f : program.frames) spelled(f.name);
  std::map<std::string, std::string> untold;  // target -> the first call whose tool is not known
  for (const RapidMoveUse& u : rapidMoveUses(text, shown, found.names, tool_names)) {
    if (u.tool.empty())
      untold.emplace(u.target, u.unknown);
    else
      used[u.target].insert({spelled(u.tool), spelled(u.wobj)});
  }
  std::vector<std::string> ambiguous, unused, untold_targets, untold_calls;
  for (RobotTarget& t : program.targets) {
    const std::string key = toLowerAscii(t.name);
    const auto arr = found.array_of.find(key);
    const std::string moved = arr == found.array_of.end() ? key : arr->second;
    const auto it = used.find(moved);
    if (it == used.end() && untold.count(moved)) {
      untold_targets.push_back(t.name);
      if (std::find(untold_calls.begin(), untold_calls.end(), untold[moved]) == untold_calls.end())
        untold_calls.push_back(untold[moved]);
    } else if (it == used.end()) {
      unused.push_back(t.name);
    } else if (it->second.size() > 1) {
      ambiguous.push_back(t.name);
    } else {
      t.tool = it->second.begin()->first;
      t.frame = it->second.begin()->second;
    }
  }
  if (!ambiguous.empty())
    program.notes.push_back(std::to_string(ambiguous.size()) + " robtarget" + (ambiguous.size() == 1 ? " is" : "s are") +
                            " moved with more than one tool or work object (their frames are left unstated): " +
                            joinNames(ambiguous));
  if (!untold_targets.empty())
    program.notes.push_back(std::to_string(untold_targets.size()) + " robtarget" +
                            (untold_targets.size() == 1 ? " is" : "s are") +
                            " moved only by calls whose tool spherecal cannot tell (" + joinNames(untold_calls, 3) +
                            ": not a motion instruction whose arguments it knows, no \\WObj:= and no tooldata of "
                            "the module named; tool and work object unstated): " + joinNames(untold_targets));
  if (!unused.empty() && unused.size() < program.targets.size())
    program.notes.push_back(std::to_string(unused.size()) + " robtarget" + (unused.size() == 1 ? " is" : "s are") +
                            " used by no move of this module (tool and work object unstated): " + joinNames(unused));
}

}  // namespace

namespace detail {

bool rapidIdentChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

RobotProgram abbRapidProgram(const std::string& raw, const std::string& shown, bool require_targets) {
  const std::string text = stripRapidComments(raw);
  RobotProgram program;
  RapidScanner scan(text, shown);
  const std::map<std::string, long> constants = scan.numConstants();
  const RapidTargets found = rapidRobtargets(scan, constants, shown, program);
  std::size_t joints = 0;
  for (const RapidScanner::Decl& d : scan.declarations("jointtarget", constants))
    if (!d.aggregate.empty()) joints += d.size > 0 ? static_cast<std::size_t>(d.size) : 1;
  if (joints)
    program.notes.push_back(std::to_string(joints) + " jointtarget value" + (joints == 1 ? "" : "s") +
                            " skipped (joint positions, no Cartesian pose)");
  rapidFrameData(scan, constants, shown, program);
  rapidTargetFrames(text, shown, found, program);
  if (program.targets.empty() && require_targets)
    throw InvalidInput(shown + ": RAPID: no 'robtarget name := [...]' declaration");
  // A module that opens and never closes was cut short (a partial copy off the controller):
  // its last declarations may be cut too. Refused, as a Fanuc listing without /END is; checked
  // last, so that a defect of what it holds is named first.
  bool opens = false, closes = false;
  for (std::size_t b = 0; b < text.size();) {
    if (!rapidIdentChar(text[b])) {
      ++b;
      continue;
    }
    std::size_t e = b;
    while (e < text.size() && rapidIdentChar(text[e])) ++e;
    const std::string word = toLowerAscii(text.substr(b, e - b));
    opens |= word == "module";
    closes |= word == "endmodule";
    b = e;
  }
  if (opens && !closes) throw InvalidInput(shown + ": RAPID: MODULE without ENDMODULE (truncated file?)");
  return program;
}

}  // namespace detail

std::vector<RobotTarget> parseAbbRapid(const std::string& raw, const std::string& shown) {
  return abbRapidProgram(raw, shown, true).targets;
}

std::string formatAbbRapid(const std::vector<RobotTarget>& targets, const std::string& module) {
  std::ostringstream o;
  const std::string tool = targets.empty() || targets[0].tool.empty() ? std::string("tool0") : targets[0].tool;
  const std::string wobj = targets.empty() || targets[0].frame.empty() ? std::string("wobj0") : targets[0].frame;
  o << "MODULE " << identifier(module, "Spherecal") << "\n";
  if (isNullFrame(tool) && isNullFrame(wobj))
    o << "  ! Flange (tool0) in the base (wobj0): mm, quaternion q1..q4 scalar first.\n";
  else
    o << "  ! " << (isNullFrame(tool) ? "Flange (" + tool + ")" : "TCP of " + tool) << " in " << wobj
      << ": mm, quaternion q1..q4 scalar first.\n";
  std::set<std::string> used;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const RobotTarget& t = targets[i];
    std::string name = identifier(t.name, "p" + std::to_string(i + 1));
    if (!used.insert(toLowerAscii(name)).second) name = "p" + std::to_string(i + 1) + "_" + std::to_string(i);
    const std::vector<double> q = valuesIn(t, PoseConvention::Quaternion);
    o << "  CONST robtarget " << name << ":=[[" << fixed(t.position.x(), 3) << "," << fixed(t.position.y(), 3)
      << "," << fixed(t.position.z(), 3) << "],[" << fixed(q[0], 9) << "," << fixed(q[1], 9) << ","
      << fixed(q[2], 9) << "," << fixed(q[3], 9)
      << "],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n";
  }
  o << "ENDMODULE\n";
  return o.str();
}

}  // namespace spherecal::cell_io
