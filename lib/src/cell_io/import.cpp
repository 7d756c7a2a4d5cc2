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
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"
#include "spherecal/cell_io/text_input.h"
#include "import_internal.h"

namespace spherecal::cell_io {

using detail::ResolvedFrames;
using detail::framesFound;
using detail::resolveFrames;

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

namespace {

/// -1, 0 or 1 as `a` sorts before, with or after `b` in natural order: digit runs as numbers,
/// letters case aside (as Windows Explorer sorts: scan1, scan2, Scan3).
int naturalCompare(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  auto lower = [](char c) { return static_cast<unsigned char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c); };
  while (i < a.size() && j < b.size()) {
    if (digit(a[i]) && digit(b[j])) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && digit(a[i2])) ++i2;
      while (j2 < b.size() && digit(b[j2])) ++j2;
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size() - 1));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size() - 1));
      if (na.size() != nb.size()) return na.size() < nb.size() ? -1 : 1;
      if (na != nb) return na < nb ? -1 : 1;
      i = i2;
      j = j2;
    } else {
      if (lower(a[i]) != lower(b[j])) return lower(a[i]) < lower(b[j]) ? -1 : 1;
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return (a.size() - i) < (b.size() - j) ? -1 : 1;
  return 0;
}

}  // namespace

bool naturalLess(const std::string& a, const std::string& b) {
  // Names equal but for case or leading zeros keep their byte order: the order stays total.
  const int c = naturalCompare(a, b);
  return c != 0 ? c < 0 : a < b;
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
      // Hidden files (.p4.csv: an editor's or a sync tool's copy) are no profiles: taken, one
      // would sort first and shift every pairing by index.
      for (const fs::directory_entry& e : fs::directory_iterator(in, ec))
        if (e.path().filename().string().rfind('.', 0) != 0 && isProfileFile(e.path()) && e.is_regular_file(ec))
          found.push_back(e.path());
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

namespace {

/// The sphere's radius and centre as given, and the output folder: checked before anything is read.
void checkImportTargets(const ImportOptions& o, bool profiles_only) {
  if (!profiles_only && (!(o.sphere_radius > 0) || !std::isfinite(o.sphere_radius) || o.sphere_radius > kMaxAbsLength))
    throw InvalidInput(o.names.radius + ": " + formatShortest(o.sphere_radius) + ", expected a sphere radius > 0");

  if (o.sphere_center)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite((*o.sphere_center)[k]) || std::abs((*o.sphere_center)[k]) > kMaxAbsLength)
        throw InvalidInput(o.names.center + ": " + formatShortest((*o.sphere_center)[k]) + " is not a sensible coordinate");
  checkOutput(o.output);
}

/// Every profile read and turned into a cloud (lengths x `profile_scale`); counts go to `report`.
std::vector<pcl::PointCloud<pcl::PointXYZI>> importClouds(const ImportOptions& o, const std::vector<fs::path>& files,
                                                          double profile_scale, ImportReport& report) {
  std::vector<pcl::PointCloud<pcl::PointXYZI>> clouds;
  clouds.reserve(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (o.progress) o.progress(i, files.size(), files[i].string());
    const ProfileText text = readProfileText(files[i], o.profile);
    clouds.push_back(toCloud(text, profile_scale, o.keep_label, o.names.keep_label, files[i].string(), report.dropped_by_label));
    report.points += clouds.back().size();
    for (const pcl::PointXYZI& p : clouds.back().points) report.invalid_points += !std::isfinite(p.x);
  }
  return clouds;
}

/// The dataset of profile i and target paired[i] (no poses when `profiles_only`).
Dataset importedDataset(const ImportOptions& o, double unit_scale, PoseConvention convention,
                        const std::vector<fs::path>& files, const std::vector<RobotTarget>& targets,
                        const std::vector<std::size_t>& paired, const ResolvedFrames& frames, bool profiles_only) {
  Dataset ds;
  ds.setup = o.setup;
  ds.units = o.units;
  ds.unit_scale = unit_scale;
  ds.sphere_radius = o.sphere_radius * unit_scale;
  if (o.sphere_center) ds.sphere_center = *o.sphere_center * unit_scale;
  ds.center_side = o.side;
  ds.convention = convention;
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
  return ds;
}

/// Writes into a temporary folder beside the output, checks it, renames it into place.
void writeImportedFolder(const ImportOptions& o, const Dataset& ds,
                         const std::vector<pcl::PointCloud<pcl::PointXYZI>>& clouds, bool profiles_only) {
  const fs::path tmp = makeTemporaryFolderBeside(o.output, "import");
  try {
    fs::create_directory(tmp / "scans");
    for (std::size_t i = 0; i < clouds.size(); ++i) writeProfile(clouds[i], tmp / ds.samples[i].scan, o.encoding);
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
}

}  // namespace

ImportReport importDataset(const ImportOptions& given) {
  // "out/" is the folder out: without the trailing separator its parent is the parent and the
  // temporary folder beside it is a sibling (with it, both read one level too deep).
  ImportOptions o = given;
  while (!o.output.empty() && !o.output.has_filename() && o.output.has_parent_path() && o.output != o.output.root_path())
    o.output = o.output.parent_path();
  const double unit_scale = unitScale(o.units, o.names.units);
  const double profile_scale =
      unitScale(o.profile_units.empty() ? o.units : o.profile_units, o.names.profile_units) / unit_scale;
  const bool profiles_only = o.poses.empty();
  checkImportTargets(o, profiles_only);

  // 1. Read and check everything.
  const RobotProgramFormat format = profiles_only ? RobotProgramFormat::PoseCsv : posesFormat(o);
  if (!profiles_only && format != RobotProgramFormat::PoseCsv && o.units != "mm")
    throw InvalidInput(o.names.units + " " + o.units + ": " + toString(format) + " positions are in mm; use " +
                       o.names.units + " mm (and " + o.names.profile_units + " for profiles in m)");
  // The manifest reader's limit, here rather than on the dataset written (its message named
  // import's temporary folder); after the units' own checks, which explain a radius in the
  // wrong unit better.
  if (!profiles_only && !(o.sphere_radius * unit_scale <= kMaxSphereRadiusMm))
    throw InvalidInput(o.names.radius + ": " + formatShortest(o.sphere_radius) + " is above the plausible sphere radius of " +
                       formatShortest(kMaxSphereRadiusMm / unit_scale) + " (" + formatShortest(kMaxSphereRadiusMm) +
                       " mm; docs/formats.md, \"Limits\")");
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
  // The poses CSV reader's limit, checked here on the source's line (it named import's
  // temporary folder when the dataset written was read back).
  for (std::size_t k = 0; k < frames.poses.size(); ++k) {
    const Eigen::Vector3d t = frames.poses[k].translation() * unit_scale;
    if (!(t.cwiseAbs().maxCoeff() <= kMaxAbsLength)) {
      const RobotTarget& target = targets[paired[k]];
      throw InvalidInput(o.poses.string() + ":" + std::to_string(target.line) + ": " + target.name + ": position (" +
                         formatShortest(t.x()) + ", " + formatShortest(t.y()) + ", " + formatShortest(t.z()) +
                         ") mm is outside the plausible range +-" + messageNumber(kMaxAbsLength) +
                         " mm (docs/formats.md, \"Limits\"; --units?)");
    }
  }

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
  const std::vector<pcl::PointCloud<pcl::PointXYZI>> clouds = importClouds(o, files, profile_scale, report);
  std::set<std::size_t> used(paired.begin(), paired.end());
  for (std::size_t j = 0; j < targets.size(); ++j)
    if (!used.count(j)) report.unused_poses.push_back(targets[j].name);

  const Dataset ds = importedDataset(o, unit_scale, report.convention, files, targets, paired, frames, profiles_only);

  // 2. Write into a temporary folder beside the output, check it, rename it into place.
  writeImportedFolder(o, ds, clouds, profiles_only);
  if (!profiles_only) report.manifest = o.output / "dataset.yaml";
  report.samples = files.size();
  return report;
}

}  // namespace spherecal::cell_io
