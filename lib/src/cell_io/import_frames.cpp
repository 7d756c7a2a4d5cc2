// SPDX-License-Identifier: BSD-3-Clause
// importDataset's frames: the tool and user frame of each position, kept or removed
// (docs/import.md, "Frames").
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "spherecal/error.h"
#include "spherecal/io/text.h"
#include "spherecal/cell_io/text_input.h"
#include "import_internal.h"

namespace spherecal::cell_io {
namespace {

/// A frame given as numbers in the program's convention: x, y, z and the rotation columns.
Eigen::Isometry3d givenFrame(const std::vector<double>& v, PoseConvention convention, const std::string& what) {
  const std::vector<std::string> rot = rotationColumns(convention);
  std::string layout = "x,y,z";
  for (const std::string& c : rot) layout += "," + c;
  if (v.size() != 3 + rot.size())
    throw InvalidInput(what + ": " + std::to_string(v.size()) + " numbers, expected " + std::to_string(3 + rot.size()) +
                       " (" + layout + " of convention " + toString(convention) + ", the program's)");
  RobotTarget t;
  t.name = what;
  t.position = {v[0], v[1], v[2]};
  t.convention = convention;
  t.rotation.assign(v.begin() + 3, v.end());
  for (double x : v)
    if (!std::isfinite(x) || std::abs(x) > kMaxAbsLength) throw InvalidInput(what + ": " + formatShortest(x) + " is not a sensible value");
  try {
    return t.pose();
  } catch (const InvalidInput& e) {
    throw InvalidInput(what + ": " + e.what());
  }
}

std::string frameLabel(const RobotTarget& t) {
  return (t.tool.empty() ? std::string("tool unstated") : t.tool) + " / " +
         (t.frame.empty() ? std::string("frame unstated") : t.frame) + (t.external_tcp ? " (external TCP)" : "");
}

/// Groups of targets by a label, in order of first appearance: "label: n positions (a, b, ...)".
std::vector<std::string> groupLines(const std::vector<std::pair<std::string, std::string>>& labelled) {
  std::vector<std::string> order;
  std::map<std::string, std::vector<std::string>> names;
  for (const auto& [label, name] : labelled) {
    if (!names.count(label)) order.push_back(label);
    names[label].push_back(name);
  }
  std::vector<std::string> out;
  for (const std::string& l : order) {
    const std::vector<std::string>& n = names[l];
    std::string list;
    for (std::size_t i = 0; i < n.size() && i < 4; ++i) list += (i ? ", " : "") + n[i];
    if (n.size() > 4) list += ", ... " + n.back();
    out.push_back(l + ": " + std::to_string(n.size()) + (n.size() == 1 ? " position (" : " positions (") + list + ")");
  }
  return out;
}

/// One target's tool or frame: removed (its transform) or kept (its label, empty for the
/// flange / base or when unstated).
struct FrameChoice {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::string kept, removed;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Frames given by name, keys lower-case; a bare number n stands for Fanuc's UTOOL n / UFRAME n.
using NamedFrames = std::map<std::string, Eigen::Isometry3d, std::less<std::string>,
                             Eigen::aligned_allocator<std::pair<const std::string, Eigen::Isometry3d>>>;

NamedFrames namedFrames(const std::map<std::string, std::vector<double>>& given, bool tools, PoseConvention c) {
  NamedFrames out;
  const std::string option = tools ? "--tool" : "--user-frame";
  for (const auto& [name, values] : given) {
    std::string key = toLowerAscii(trimBlanks(name));
    if (!key.empty() && key.find_first_not_of("0123456789") == std::string::npos)
      key = (tools ? "utool " : "uframe ") + std::to_string(std::stol(key.substr(0, 6)));
    if (key.empty()) throw InvalidInput(option + ": empty frame name before '='");
    if (out.count(key))  // tA and ta, or 3 and UTOOL 3: one frame given twice
      throw InvalidInput(option + " " + name + ": the frame " + key + " is given twice");
    out[key] = givenFrame(values, c, option + " " + name);
  }
  return out;
}

FrameChoice chooseFrame(const std::string& name, bool is_tool, const std::optional<Eigen::Isometry3d>& given,
                        const std::string& given_option, const NamedFrames& named, const RobotProgram& program,
                        const RobotProgram* config, bool keep, const std::string& where) {
  FrameChoice c;
  const char* kind = is_tool ? "tool" : "frame";
  const auto by_name = name.empty() ? named.end() : named.find(toLowerAscii(name));
  if (by_name != named.end()) {
    c.T = by_name->second;
    c.removed = std::string(kind) + " " + name + " (" + given_option + " " + name + "=...)";
    return c;
  }
  if (given) {
    if (!name.empty() && isNullFrame(name))
      throw InvalidInput(where + given_option + " is given but the position is already of the " +
                         (is_tool ? "flange (" : "robot base (") + name + ")");
    c.T = *given;
    c.removed = std::string(kind) + " " + (name.empty() ? std::string("(unstated)") : name) + " (" + given_option + ")";
    return c;
  }
  if (name.empty() || isNullFrame(name)) return c;
  const FrameDefinition* def = is_tool ? program.tool(name) : program.frame(name);
  std::string source = "the program";
  if (!def && config) {
    def = is_tool ? config->tool(name) : config->frame(name);
    source = "--config";
  }
  // A stationary tool or a moving work object is no constant frame: neither kept nor removed.
  if (def && !def->unusable.empty())
    throw InvalidInput(where + std::string(kind) + " " + name + " (line " + std::to_string(def->line) + " of " + source +
                       ") cannot be kept or removed: " + def->unusable);
  if (!def || keep) {
    c.kept = name;
    return c;
  }
  c.T = def->pose;
  c.removed = std::string(kind) + " " + name + " (line " + std::to_string(def->line) + " of " + source + ")";
  return c;
}

}  // namespace

namespace detail {

std::vector<std::string> framesFound(const std::vector<RobotTarget>& targets) {
  std::vector<std::pair<std::string, std::string>> labelled;
  for (const RobotTarget& t : targets) labelled.emplace_back(frameLabel(t), t.name);
  return groupLines(labelled);
}

ResolvedFrames resolveFrames(const RobotProgram& program, const RobotProgram* config, const ImportOptions& o,
                             PoseConvention convention, const std::vector<std::size_t>& which,
                             const std::string& shown) {
  std::optional<Eigen::Isometry3d> tool, user;
  if (!o.tool.empty()) tool = givenFrame(o.tool, convention, "--tool");
  if (!o.user_frame.empty()) user = givenFrame(o.user_frame, convention, "--user-frame");
  const NamedFrames named_tools = namedFrames(o.named_tools, true, convention);
  const NamedFrames named_frames = namedFrames(o.named_frames, false, convention);
  ResolvedFrames r;
  std::vector<std::pair<std::string, std::string>> kept_labels, given_tools, given_frames;
  std::set<std::string> removed;
  for (std::size_t j : which) {
    const RobotTarget& t = program.targets[j];
    const std::string where = shown + ":" + std::to_string(t.line) + ": " + t.name + ": ";
    if (t.external_tcp)
      throw InvalidInput(where + "taught with an external TCP (IPO_FRAME #TCP: the tool stands in the cell and the "
                         "base moves with the robot); spherecal needs poses of the robot's flange or TCP");
    const FrameChoice ct = chooseFrame(t.tool, true, tool, "--tool", named_tools, program, config, o.keep_frames, where);
    const FrameChoice cf =
        chooseFrame(t.frame, false, user, "--user-frame", named_frames, program, config, o.keep_frames, where);
    if (!ct.removed.empty()) removed.insert(ct.removed);
    if (!cf.removed.empty()) removed.insert(cf.removed);
    // The positions a nameless --tool / --user-frame applies to (those not given by name).
    if (!named_tools.count(toLowerAscii(t.tool))) given_tools.emplace_back(t.tool.empty() ? "tool unstated" : t.tool, t.name);
    if (!named_frames.count(toLowerAscii(t.frame)))
      given_frames.emplace_back(t.frame.empty() ? "frame unstated" : t.frame, t.name);
    // Unstated frames are taken as the flange / the base (the file's own convention when it
    // says nothing), but never mixed with stated ones: they are then as likely another frame.
    const std::string tool_label = !ct.kept.empty()                       ? "TCP of " + ct.kept
                                   : t.tool.empty() && ct.removed.empty() ? "unstated tool"
                                                                          : "flange";
    const std::string frame_label = !cf.kept.empty()                        ? cf.kept
                                    : t.frame.empty() && cf.removed.empty() ? "unstated frame"
                                                                            : "the base";
    kept_labels.emplace_back(tool_label + " in " + frame_label, t.name);
    r.poses.push_back(cf.T * t.pose() * ct.T.inverse());
    r.as_written.push_back(ct.T.matrix() == Eigen::Matrix4d::Identity() && cf.T.matrix() == Eigen::Matrix4d::Identity());
    if (r.poses.size() == 1) {
      r.tool = ct.kept;
      r.frame = cf.kept;
    }
  }
  // One number set for every position: a single --tool / --user-frame cannot serve two frames.
  auto one = [&](const std::vector<std::pair<std::string, std::string>>& labels, const char* option) {
    const std::vector<std::string> groups = groupLines(labels);
    if (groups.size() > 1) {
      std::string list;
      for (const std::string& g : groups) list += (list.empty() ? "" : "; ") + g;
      throw InvalidInput(shown + ": " + option + " gives one frame, but the positions are in several: " + list);
    }
  };
  if (tool) one(given_tools, "--tool");
  if (user) one(given_frames, "--user-frame");
  // A frame given by name that no position is of is a typo or the wrong program: refused, as
  // a nameless --tool on positions of the flange is.
  auto usedByName = [&](const NamedFrames& named, bool is_tool, const char* option) {
    std::set<std::string> of;
    std::string list;
    for (std::size_t j : which) {
      const std::string n = is_tool ? program.targets[j].tool : program.targets[j].frame;
      if (of.insert(toLowerAscii(n)).second) list += (list.empty() ? "" : ", ") + (n.empty() ? std::string("unstated") : n);
    }
    for (const auto& entry : named)
      if (!of.count(entry.first))
        throw InvalidInput(shown + ": " + option + " " + entry.first + "=...: no position is of " +
                           (is_tool ? "tool " : "frame ") + entry.first + " (the positions' " +
                           (is_tool ? "tools: " : "frames: ") + list + ")");
  };
  usedByName(named_tools, true, "--tool");
  usedByName(named_frames, false, "--user-frame");
  const std::vector<std::string> groups = groupLines(kept_labels);
  if (groups.size() > 1) {
    std::string list;
    for (const std::string& g : groups) list += (list.empty() ? "" : "; ") + g;
    throw InvalidInput(shown + ": positions in different frames, which one calibration cannot mix: " + list +
                       ". Import the positions of one frame (--pair name with their profiles), or define every "
                       "frame (--tool NAME=... / --user-frame NAME=..., ABB tooldata / wobjdata, KUKA --config "
                       "$config.dat)");
  }
  r.removed.assign(removed.begin(), removed.end());
  return r;
}

}  // namespace detail
}  // namespace spherecal::cell_io
