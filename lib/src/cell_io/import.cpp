// SPDX-License-Identifier: BSD-3-Clause
// importDataset: vendor profiles + robot positions -> dataset.yaml, poses.csv, scans/*.pcd.
// The only cell_io source that sees PCL (to write the PCDs through io).
#include "spherecal/cell_io/import.h"

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <set>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/error.h"
#include "spherecal/io/text.h"
#include "spherecal/io/dataset.h"
#include "spherecal/cell_io/text_input.h"

namespace spherecal::cell_io {
namespace {

namespace fs = std::filesystem;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

double unitScale(const std::string& units, const std::string& what) {
  if (units == "mm") return 1.0;
  if (units == "m") return 1000.0;
  throw InvalidInput(what + ": unknown units " + quoteInput(units) + ", expected mm or m");
}

bool isProfileFile(const fs::path& p) { return profileTextFormatFromPath(p).has_value(); }

/// Pairs profile i with a target index; throws naming the unpaired file.
std::vector<std::size_t> pair(const std::vector<fs::path>& files, const std::vector<RobotTarget>& targets,
                              Pairing pairing, const std::string& poses_shown) {
  std::vector<std::size_t> out;
  if (pairing == Pairing::Index) {
    if (files.size() != targets.size())
      throw InvalidInput(poses_shown + ": " + std::to_string(targets.size()) + " positions for " +
                         std::to_string(files.size()) + " profiles; pairing by index needs as many of each " +
                         "(or pair by name)");
    for (std::size_t i = 0; i < files.size(); ++i) out.push_back(i);
    return out;
  }
  std::map<std::string, std::size_t> by_name;
  std::map<long, std::vector<std::size_t>> by_number;
  for (std::size_t j = 0; j < targets.size(); ++j) {
    by_name.emplace(toLowerAscii(targets[j].name), j);
    const long n = lastInteger(targets[j].name);
    if (n >= 0) by_number[n].push_back(j);
  }
  std::map<std::size_t, std::string> taken;
  for (const fs::path& f : files) {
    const std::string stem = f.stem().string();
    std::size_t j = 0;
    const auto exact = by_name.find(toLowerAscii(stem));
    if (exact != by_name.end()) {
      j = exact->second;
    } else {
      const long n = lastInteger(stem);
      const auto it = n >= 0 ? by_number.find(n) : by_number.end();
      if (it == by_number.end())
        throw InvalidInput(f.string() + ": no position named " + quoteInput(stem) +
                           (n >= 0 ? " or numbered " + std::to_string(n) : std::string()) + " in " + poses_shown);
      if (it->second.size() > 1)
        throw InvalidInput(f.string() + ": positions " + targets[it->second[0]].name + " and " +
                           targets[it->second[1]].name + " of " + poses_shown + " both carry number " +
                           std::to_string(n) + "; rename the profile to a position's exact name");
      j = it->second[0];
    }
    const auto [t, fresh] = taken.emplace(j, f.string());
    if (!fresh)
      throw InvalidInput(f.string() + ": position " + targets[j].name + " of " + poses_shown +
                         " is already paired with " + t->second);
    out.push_back(j);
  }
  return out;
}

pcl::PointCloud<pcl::PointXYZI> toCloud(const ProfileText& p, double scale, std::optional<long> keep_label,
                                        const std::string& keep_label_name, const std::string& shown,
                                        std::size_t& dropped) {
  if (keep_label && p.label.empty())
    throw InvalidInput(shown + ": a label is to be kept (" + keep_label_name +
                       ") but the profile has no label column");
  pcl::PointCloud<pcl::PointXYZI> cloud;
  cloud.reserve(p.size());
  bool dense = true;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (keep_label && p.label[i] != *keep_label) {
      ++dropped;
      continue;
    }
    pcl::PointXYZI pt;
    const double y = p.y.empty() ? 0.0 : p.y[i];
    if (std::isfinite(p.x[i]) && std::isfinite(p.z[i]) && std::isfinite(y)) {
      pt.x = static_cast<float>(p.x[i] * scale);
      pt.y = static_cast<float>(y * scale);
      pt.z = static_cast<float>(p.z[i] * scale);
    } else {
      pt.x = pt.y = pt.z = kNaNf;
      dense = false;
    }
    pt.intensity = p.intensity.empty() ? 0.0f : static_cast<float>(p.intensity[i]);
    cloud.push_back(pt);
  }
  if (cloud.empty()) throw InvalidInput(shown + ": no point has label " + std::to_string(*keep_label));
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = dense;
  return cloud;
}

PoseConvention conventionOf(RobotProgramFormat format, PoseConvention csv) {
  switch (format) {
    case RobotProgramFormat::FanucLs: return PoseConvention::Fanuc;
    case RobotProgramFormat::AbbRapid: return PoseConvention::Quaternion;
    case RobotProgramFormat::KukaDat: return PoseConvention::Kuka;
    case RobotProgramFormat::PoseCsv: return csv;
  }
  SPHERECAL_ASSERT(false);
}

// --- frames ---------------------------------------------------------------------------------

using Poses = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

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

std::vector<std::string> framesFound(const std::vector<RobotTarget>& targets) {
  std::vector<std::pair<std::string, std::string>> labelled;
  for (const RobotTarget& t : targets) labelled.emplace_back(frameLabel(t), t.name);
  return groupLines(labelled);
}

struct ResolvedFrames {
  Poses poses;  ///< per selected target: what the dataset holds (file units)
  std::vector<bool> as_written;  ///< per selected target: no frame applied, poses[i] == its pose()
  std::string tool, frame;
  std::vector<std::string> removed;
};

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

/// The output folder must not exist, or be empty; its parent must exist.
void checkOutput(const fs::path& out) {
  std::error_code ec;
  if (out.empty()) throw InvalidInput("-o: empty output folder");
  const fs::path parent = fs::absolute(out, ec).parent_path();
  if (!fs::is_directory(parent, ec)) throw IoError(out.string() + ": parent folder " + parent.string() + " does not exist");
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec)) throw IoError(out.string() + ": exists and is not a folder");
    if (!fs::is_empty(out, ec)) throw IoError(out.string() + ": folder exists and is not empty (import writes a new dataset)");
  }
}

}  // namespace

namespace {

std::optional<RobotProgram> readConfig(const ImportOptions& o, RobotProgramFormat format) {
  if (o.config.empty()) return std::nullopt;
  if (format != RobotProgramFormat::KukaDat)
    throw InvalidInput("--config " + o.config.string() + ": a KUKA $config.dat, only for KUKA programs (the poses are " +
                       toString(format) + ")");
  return readRobotProgram(o.config, RobotProgramFormat::KukaDat, PoseConvention::Kuka, false);
}

RobotProgramFormat posesFormat(const ImportOptions& o) {
  if (o.poses_format) return *o.poses_format;
  const std::optional<RobotProgramFormat> f = robotProgramFormatFromPath(o.poses);
  if (!f)
    throw InvalidInput(o.poses.string() + ": cannot tell the pose format from the extension '" +
                       o.poses.extension().string() + "' (.ls fanuc, .mod/.prg abb, .dat/.src kuka, .csv); set it");
  return *f;
}

}  // namespace

Pairing parsePairing(const std::string& name, const std::string& what) {
  if (name == "index") return Pairing::Index;
  if (name == "name") return Pairing::Name;
  throw InvalidInput(what + ": unknown pairing " + quoteInput(name) + ", expected index or name");
}

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  while (i < a.size() && j < b.size()) {
    if (digit(a[i]) && digit(b[j])) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && digit(a[i2])) ++i2;
      while (j2 < b.size() && digit(b[j2])) ++j2;
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size() - 1));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size() - 1));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return (a.size() - i) < (b.size() - j);
  return a < b;
}

namespace {

bool naturalFileLess(const fs::path& a, const fs::path& b) {
  return naturalLess(a.filename().string(), b.filename().string());
}

/// The profile files of `inputs` in natural file-name order, and whether that differs from
/// the order given (folders count as given in natural order: a listing has no order of its own).
struct ProfileFiles {
  std::vector<fs::path> files;
  std::string reordered;  ///< empty, or the first pair given out of order, for a note
};

ProfileFiles profileFiles(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> given;
  for (const fs::path& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> found;
      for (const fs::directory_entry& e : fs::directory_iterator(in, ec))
        if (isProfileFile(e.path()) && e.is_regular_file(ec)) found.push_back(e.path());
      if (ec) throw IoError(in.string() + ": cannot list the folder: " + ec.message());
      if (found.empty())
        throw IoError(in.string() + ": no profile file in the folder (.yml .yaml .json .csv .txt .xyz .asc)");
      std::sort(found.begin(), found.end(), naturalFileLess);
      given.insert(given.end(), found.begin(), found.end());
    } else if (fs::exists(in, ec)) {
      given.push_back(in);
    } else {
      throw IoError(in.string() + ": profile not found");
    }
  }
  if (given.empty()) throw InvalidInput("no profile given");
  std::map<std::string, std::string> stems;
  for (const fs::path& f : given) {
    const auto [it, fresh] = stems.emplace(f.stem().string(), f.string());
    if (!fresh)
      throw InvalidInput(f.string() + ": same file stem as " + it->second +
                         " (each profile becomes scans/<stem>.pcd)");
  }
  // A shell glob sorts lexically (10_a.yml before 1_a.yml): the same natural order as a
  // folder's, so that pairing by index never depends on how the list was typed.
  ProfileFiles out;
  const auto late = std::is_sorted_until(given.begin(), given.end(), naturalFileLess);
  if (late != given.end())
    out.reordered = late->filename().string() + " sorts before " + std::prev(late)->filename().string();
  out.files = given;
  std::stable_sort(out.files.begin(), out.files.end(), naturalFileLess);
  return out;
}

}  // namespace

std::vector<fs::path> expandProfileInputs(const std::vector<fs::path>& inputs) { return profileFiles(inputs).files; }

ImportReport inspectPoses(const ImportOptions& o) {
  if (o.poses.empty()) throw InvalidInput("--poses: required");
  const RobotProgramFormat format = posesFormat(o);
  const RobotProgram program = readRobotProgram(o.poses, format, o.csv_convention);
  const std::optional<RobotProgram> config = readConfig(o, format);
  std::vector<std::size_t> all(program.targets.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  ImportReport report;
  report.samples = program.targets.size();
  report.notes = program.notes;
  report.frames_found = framesFound(program.targets);
  report.convention = conventionOf(format, o.csv_convention);
  try {
    const ResolvedFrames frames =
        resolveFrames(program, config ? &*config : nullptr, o, report.convention, all, o.poses.string());
    report.tool = frames.tool;
    report.frame = frames.frame;
    report.removed = frames.removed;
  } catch (const InvalidInput& e) {
    report.refusal = e.what();
  }
  return report;
}

ImportReport importDataset(const ImportOptions& o) {
  const double unit_scale = unitScale(o.units, o.names.units);
  const double profile_scale =
      unitScale(o.profile_units.empty() ? o.units : o.profile_units, o.names.profile_units) / unit_scale;
  const bool profiles_only = o.poses.empty();
  if (!profiles_only && (!(o.sphere_radius > 0) || !std::isfinite(o.sphere_radius) || o.sphere_radius > kMaxAbsLength))
    throw InvalidInput(o.names.radius + ": " + formatShortest(o.sphere_radius) + ", expected a sphere radius > 0");
  if (o.sphere_center)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite((*o.sphere_center)[k]) || std::abs((*o.sphere_center)[k]) > kMaxAbsLength)
        throw InvalidInput(o.names.center + ": " + formatShortest((*o.sphere_center)[k]) + " is not a sensible coordinate");
  checkOutput(o.output);

  // 1. Read and check everything.
  const RobotProgramFormat format = profiles_only ? RobotProgramFormat::PoseCsv : posesFormat(o);
  if (!profiles_only && format != RobotProgramFormat::PoseCsv && o.units != "mm")
    throw InvalidInput(o.names.units + " " + o.units + ": " + toString(format) + " positions are in mm; use " +
                       o.names.units + " mm (and " + o.names.profile_units + " for profiles in m)");
  const RobotProgram program = profiles_only ? RobotProgram{} : readRobotProgram(o.poses, format, o.csv_convention);
  const std::optional<RobotProgram> config = readConfig(o, format);
  const std::vector<RobotTarget>& targets = program.targets;
  const ProfileFiles inputs = profileFiles(o.profiles);
  const std::vector<fs::path>& files = inputs.files;
  const std::vector<std::size_t> paired =
      profiles_only ? std::vector<std::size_t>{} : pair(files, targets, o.pairing, o.poses.string());
  const ResolvedFrames frames =
      profiles_only ? ResolvedFrames{}
                    : resolveFrames(program, config ? &*config : nullptr, o, conventionOf(format, o.csv_convention),
                                    paired, o.poses.string());

  ImportReport report;
  report.notes = program.notes;
  report.frames_found = framesFound(targets);
  report.tool = frames.tool;
  report.frame = frames.frame;
  report.removed = frames.removed;
  if (!profiles_only && o.pairing == Pairing::Index && !inputs.reordered.empty())
    report.notes.push_back("profiles taken in natural name order, not the order given (" + inputs.reordered +
                           "), and paired by index in that order");
  report.convention = conventionOf(format, o.csv_convention);
  std::vector<pcl::PointCloud<pcl::PointXYZI>> clouds;
  clouds.reserve(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (o.progress) o.progress(i, files.size(), files[i].string());
    const ProfileText text = readProfileText(files[i], o.profile);
    clouds.push_back(toCloud(text, profile_scale, o.keep_label, o.names.keep_label, files[i].string(), report.dropped_by_label));
    report.points += clouds.back().size();
    for (const pcl::PointXYZI& p : clouds.back().points) report.invalid_points += !std::isfinite(p.x);
  }
  std::set<std::size_t> used(paired.begin(), paired.end());
  for (std::size_t j = 0; j < targets.size(); ++j)
    if (!used.count(j)) report.unused_poses.push_back(targets[j].name);

  Dataset ds;
  ds.setup = o.setup;
  ds.units = o.units;
  ds.unit_scale = unit_scale;
  ds.sphere_radius = o.sphere_radius * unit_scale;
  if (o.sphere_center) ds.sphere_center = *o.sphere_center * unit_scale;
  ds.center_side = o.side;
  ds.convention = report.convention;
  ds.pose_tool = frames.tool;
  ds.pose_frame = frames.frame;
  for (std::size_t i = 0; i < files.size(); ++i) {
    DatasetSample s;
    s.scan = "scans/" + files[i].stem().string() + ".pcd";
    if (profiles_only) {
      ds.samples.push_back(s);
      continue;
    }
    s.T_BE = frames.poses[i];
    s.T_BE.translation() *= unit_scale;
    // The source's own numbers where the pose is theirs and the columns are the same.
    const RobotTarget& t = targets[paired[i]];
    if (frames.as_written[i] && t.convention == ds.convention) {
      s.pose_values = {t.position.x(), t.position.y(), t.position.z()};
      s.pose_values.insert(s.pose_values.end(), t.rotation.begin(), t.rotation.end());
    }
    s.side = kSideAuto;
    ds.samples.push_back(s);
  }

  // 2. Write into a temporary folder beside the output, check it, rename it into place.
  const fs::path abs_out = fs::absolute(o.output);
  std::string tmpl = (abs_out.parent_path() / ("." + abs_out.filename().string() + ".import-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw IoError(o.output.string() + ": cannot create a temporary folder beside it");
  const fs::path tmp = tmpl;
  try {
    fs::create_directory(tmp / "scans");
    for (std::size_t i = 0; i < files.size(); ++i) writeProfile(clouds[i], tmp / ds.samples[i].scan, o.encoding);
    if (!profiles_only) {
      writeDatasetFiles(ds, tmp / "dataset.yaml", "poses.csv");
      (void)loadDataset(tmp / "dataset.yaml");  // what we wrote must read back (formats.md)
    }
    std::error_code ec;
    if (fs::exists(o.output, ec)) fs::remove(o.output);  // checked empty above
    fs::rename(tmp, o.output);
  } catch (const fs::filesystem_error& e) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw IoError(o.output.string() + ": cannot write the dataset: " + e.what());
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  if (!profiles_only) report.manifest = o.output / "dataset.yaml";
  report.samples = files.size();
  return report;
}

}  // namespace spherecal::cell_io
