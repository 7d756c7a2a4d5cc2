// SPDX-License-Identifier: BSD-3-Clause
// Fanuc TP listing (.ls): the /POS positions, read and written.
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

namespace detail {

RobotProgram fanucLsProgram(const std::string& text, const std::string& shown, bool require_targets) {
  const std::vector<std::string> lines = linesOf(text);
  RobotProgram program;
  std::vector<std::string> joint_names;
  bool remote_keys = false;
  std::size_t i = 0;
  while (i < lines.size() && trimBlanks(lines[i]).empty()) ++i;
  if (i == lines.size() || trimBlanks(lines[i]).rfind("/PROG", 0) != 0)
    throw InvalidInput(at(shown, static_cast<int>(i + 1)) +
                       "not a Fanuc TP listing (expected '/PROG name' as the first line)");
  while (i < lines.size() && trimBlanks(lines[i]) != "/POS") ++i;
  if (i == lines.size()) throw InvalidInput(shown + ": Fanuc TP listing without a /POS section (no positions)");
  std::vector<RobotTarget>& out = program.targets;
  std::map<std::string, int> seen;
  bool ended = false;
  for (++i; i < lines.size(); ++i) {
    const int line_no = static_cast<int>(i + 1);
    const std::string t = trimBlanks(lines[i]);
    if (t.empty()) continue;
    if (t == "/END") {
      ended = true;
      break;
    }
    if (t.rfind("P[", 0) != 0 || t.back() != '{')
      throw InvalidInput(at(shown, line_no) + "expected 'P[n]{' or /END, got " + quoteInput(t));
    const std::size_t close = t.find(']');
    if (close == std::string::npos) throw InvalidInput(at(shown, line_no) + "unterminated 'P[' in " + quoteInput(t));
    const std::string inside = t.substr(2, close - 2);
    const std::string digits = inside.substr(0, inside.find(':'));
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 6)
      throw InvalidInput(at(shown, line_no) + "position number " + quoteInput(digits) + " is not an integer");
    RobotTarget target;
    target.name = "P[" + std::to_string(std::stol(digits)) + "]";
    target.line = line_no;
    target.convention = PoseConvention::Fanuc;
    target.rotation.assign(3, 0.0);
    std::map<std::string, double> v;
    std::string group;
    int uf = -1, ut = -1;
    bool closed = false, joint = false;
    for (++i; i < lines.size(); ++i) {
      const int ln = static_cast<int>(i + 1);
      const std::string b = trimBlanks(lines[i]);
      if (b.empty()) continue;
      if (b == "};") {
        closed = true;
        break;
      }
      if (b[0] == '/' || b.rfind("P[", 0) == 0) break;  // next section or position: unclosed
      if (b.size() > 1 && b.back() == ':' && b.rfind("GP", 0) == 0) {
        group = b.substr(0, b.size() - 1);
        continue;
      }
      if (group.empty()) throw InvalidInput(at(shown, ln) + target.name + ": data before a group (GP1:) line");
      if (group != "GP1") continue;  // extended-axis groups: not part of the flange pose
      for (std::string piece : splitTopLevel(b, ',')) {
        piece = trimBlanks(piece);
        if (piece.empty()) continue;
        const std::size_t colon = piece.find(':'), eq = piece.find('=');
        if (colon != std::string::npos && (eq == std::string::npos || colon < eq)) {
          const std::string key = trimBlanks(piece.substr(0, colon));
          const std::string val = trimBlanks(piece.substr(colon + 1));
          if (key == "UF" || key == "UT") {
            const double n = number(val, at(shown, ln), target.name + " " + key);
            // Frame numbers: UFRAME 0..61, UTOOL 0..29 on current controllers (F for the
            // jog frame is never stored in a position); the bound keeps the cast safe.
            if (n < 0 || n > 999 || n != std::floor(n))
              throw InvalidInput(at(shown, ln) + target.name + ": " + key + " " + val +
                                 ": expected a frame number 0..999");
            (key == "UF" ? uf : ut) = static_cast<int>(n);
          }
          continue;  // CONFIG and other tags
        }
        if (eq == std::string::npos)
          throw InvalidInput(at(shown, ln) + target.name + ": cannot read " + quoteInput(piece));
        std::string key = trimBlanks(piece.substr(0, eq));
        std::istringstream rest(piece.substr(eq + 1));
        std::string value, unit, extra;
        rest >> value >> unit >> extra;
        if (key.size() >= 2 && key[0] == 'J' && std::isdigit(static_cast<unsigned char>(key[1]))) {
          joint = true;  // a joint position: skipped with a note (no Cartesian pose)
          continue;
        }
        if (key.size() >= 2 && key[0] == 'E' && std::isdigit(static_cast<unsigned char>(key[1]))) continue;
        static const std::set<std::string> kLinear = {"X", "Y", "Z"}, kAngular = {"W", "P", "R"};
        // RX .. RR: read as X .. R (a real listing with E1 on the same group writes them; the
        // prefix's meaning is not verified against Fanuc's manual, hence the note).
        if (key.size() == 2 && key[0] == 'R' && (kLinear.count(key.substr(1)) || kAngular.count(key.substr(1)))) {
          key = key.substr(1);
          remote_keys = true;
        }
        if (!kLinear.count(key) && !kAngular.count(key))
          throw InvalidInput(at(shown, ln) + target.name + ": unknown component " + quoteInput(key));
        const std::string expected_unit = kLinear.count(key) ? "mm" : "deg";
        if (unit != expected_unit || !extra.empty())
          throw InvalidInput(at(shown, ln) + target.name + ": " + key + ": expected '<number> " +
                             expected_unit + "', got " + quoteInput(trimBlanks(piece.substr(eq + 1))));
        if (v.count(key)) throw InvalidInput(at(shown, ln) + target.name + ": " + key + " given twice");
        v[key] = number(value, at(shown, ln), target.name + " " + key);
      }
    }
    if (!closed) throw InvalidInput(at(shown, line_no) + target.name + ": no closing '};'");
    if (joint && v.empty()) {
      joint_names.push_back(target.name);
      continue;
    }
    if (joint)
      throw InvalidInput(at(shown, line_no) + target.name + ": both joint (J1..) and Cartesian (X..R) components in GP1");
    for (const char* key : {"X", "Y", "Z", "W", "P", "R"})
      if (!v.count(key))
        throw InvalidInput(at(shown, line_no) + target.name + ": no " + key + " in group GP1");
    if (uf < 0 || ut < 0)
      throw InvalidInput(at(shown, line_no) + target.name + ": no 'UF : n, UT : n' in group GP1");
    target.position = {v["X"], v["Y"], v["Z"]};
    target.rotation = {v["W"], v["P"], v["R"]};
    target.tool = "UTOOL " + std::to_string(ut);
    target.frame = "UFRAME " + std::to_string(uf);
    addTarget(out, seen, std::move(target), shown);
  }
  if (!ended) throw InvalidInput(shown + ": Fanuc TP listing: /POS section without /END (truncated file?)");
  if (!joint_names.empty())
    program.notes.push_back(std::to_string(joint_names.size()) + " joint position" +
                            (joint_names.size() == 1 ? "" : "s") + " (J1..) skipped: " + joinNames(joint_names));
  if (remote_keys) program.notes.push_back("components RX..RR read as X..R");
  if (out.empty() && require_targets)
    throw InvalidInput(shown + ": Fanuc TP listing: no Cartesian position in the /POS section" +
                       (joint_names.empty() ? std::string()
                                            : " (only " + std::to_string(joint_names.size()) +
                                                  " joint positions J1.., which spherecal cannot use)"));
  return program;
}

}  // namespace detail

std::vector<RobotTarget> parseFanucLs(const std::string& text, const std::string& shown) {
  return fanucLsProgram(text, shown, true).targets;
}

namespace {
/// The number of "UTOOL n" / "UFRAME n" (0: empty, the flange or the base).
long fanucFrameNumber(const std::string& name, const char* prefix, const std::string& target) {
  if (name.empty() || isNullFrame(name)) return 0;
  const std::string p = std::string(prefix) + " ";
  const std::string digits = name.size() > p.size() && name.compare(0, p.size(), p) == 0 ? name.substr(p.size()) : "";
  if (digits.empty() || digits.size() > 3 || digits.find_first_not_of("0123456789") != std::string::npos)
    throw InvalidInput(target + ": " + quoteInput(name) + " is no Fanuc " + prefix + " n");
  return std::stol(digits);
}
}  // namespace

std::string formatFanucLs(const std::vector<RobotTarget>& targets, const std::string& program) {
  std::vector<std::pair<long, long>> uf_ut;
  for (const RobotTarget& t : targets)
    uf_ut.emplace_back(fanucFrameNumber(t.frame, "UFRAME", t.name), fanucFrameNumber(t.tool, "UTOOL", t.name));
  const std::pair<long, long> first = uf_ut.empty() ? std::pair<long, long>(0, 0) : uf_ut.front();
  // A remark naming the frames when they are not the flange in the base.
  const bool remark = first.first != 0 || first.second != 0;
  std::ostringstream o;
  o << "/PROG  " << program << "\n/ATTR\nOWNER\t\t= MNEDITOR;\nCOMMENT\t\t= \"spherecal\";\n"
    << "PROG_SIZE\t= 0;\nCREATE\t\t= DATE 00-01-01  TIME 00:00:00;\nMODIFIED\t= DATE 00-01-01  TIME 00:00:00;\n"
    << "FILE_NAME\t= ;\nVERSION\t\t= 0;\nLINE_COUNT\t= " << targets.size() + 2 + (remark ? 1 : 0)
    << ";\nMEMORY_SIZE\t= 0;\n"
    << "PROTECT\t\t= READ_WRITE;\nTCD:  STACK_SIZE\t= 0,\n      TASK_PRIORITY\t= 50,\n      TIME_SLICE\t= 0,\n"
    << "      BUSY_LAMP_OFF\t= 0,\n      ABORT_REQUEST\t= 0,\n      PAUSE_REQUEST\t= 0;\n"
    << "DEFAULT_GROUP\t= 1,*,*,*,*;\nCONTROL_CODE\t= 00000000 00000000;\n/APPL\n/MN\n"
    << "   1:  UFRAME_NUM=" << first.first << " ;\n   2:  UTOOL_NUM=" << first.second << " ;\n";
  if (remark)
    o << "   3:  ! " << (first.second ? "TCP of UTOOL " + std::to_string(first.second) : std::string("Flange")) << " in " << (first.first ? "UFRAME " + std::to_string(first.first) : std::string("base")) << " ;\n";
  const std::size_t line0 = remark ? 4 : 3;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    if (i > 0 && uf_ut[i] != uf_ut[i - 1])
      throw InvalidInput(targets[i].name + ": Fanuc listing written with one UFRAME / UTOOL, but the targets differ");
    o << "   " << i + line0 << ":J P[" << i + 1 << "] 100% FINE    ;\n";
  }
  o << "/POS\n";
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const RobotTarget& t = targets[i];
    const std::vector<double> wpr = valuesIn(t, PoseConvention::Fanuc);
    o << "P[" << i + 1 << "]{\n   GP1:\n\tUF : " << uf_ut[i].first << ", UT : " << uf_ut[i].second
      << ",\t\tCONFIG : 'N U T, 0, 0, 0',\n"
      << "\tX = " << fixed(t.position.x(), 3) << "  mm,\tY = " << fixed(t.position.y(), 3)
      << "  mm,\tZ = " << fixed(t.position.z(), 3) << "  mm,\n"
      << "\tW = " << fixed(wpr[0], 3) << " deg,\tP = " << fixed(wpr[1], 3) << " deg,\tR = "
      << fixed(wpr[2], 3) << " deg\n};\n";
  }
  o << "/END\n";
  return o.str();
}

}  // namespace spherecal::cell_io
