// SPDX-License-Identifier: BSD-3-Clause
// The dataset's poses CSV (formats.md, "Poses" and "Measured centres"): the file name checked,
// the header's columns resolved, then one sample per row.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "dataset_internal.h"
#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"

namespace spherecal {
namespace dataset_detail {
namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

std::string joinColumns(const std::vector<std::string>& columns) {
  std::string s;
  for (const std::string& c : columns) s += (s.empty() ? "" : ",") + c;
  return s;
}

/// Columns of a centres-only poses CSV (docs/formats.md, "Measured centres"): the centre in
/// the sensor frame, and optionally its standard deviations or its covariance's upper triangle.
const std::vector<std::string> kCentreColumns = {"cx", "cy", "cz"};
const std::vector<std::string> kSigmaColumns = {"sx", "sy", "sz"};
const std::vector<std::string> kCovarianceColumns = {"cxx", "cxy", "cxz", "cyy", "cyz", "czz"};

bool contains(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

/// The row's stated centre covariance (mm^2) from its sigma or covariance columns, checked.
Eigen::Matrix3d centreCovariance(const std::function<double(const std::string&)>& number, bool sigmas,
                                 double unit_scale, const std::string& where) {
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  const double s2 = unit_scale * unit_scale;
  if (sigmas) {
    for (int k = 0; k < 3; ++k) {
      const std::string& name = kSigmaColumns[static_cast<std::size_t>(k)];
      const double sd = number(name);
      if (!(sd >= 0))
        throw InvalidInput(where + "column " + quoteInput(name) + ": " + messageNumber(sd) +
                           " is negative, expected a standard deviation >= 0");
      c(k, k) = s2 * sd * sd;
    }
    return c;
  }
  const int index[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (std::size_t k = 0; k < 6; ++k) {
    const double v = s2 * number(kCovarianceColumns[k]);
    c(index[k][0], index[k][1]) = c(index[k][1], index[k][0]) = v;
  }
  // Positive semi-definite up to rounding of the written digits (relative 1e-9 of its size).
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c, Eigen::EigenvaluesOnly).eigenvalues()(0);
  if (smallest < -1e-9 * c.norm())
    throw InvalidInput(where + "columns cxx..czz: the covariance is not positive semi-definite (smallest eigenvalue " +
                       messageNumber(smallest / s2) + ")");
  return c;
}

/// `name` cut to its first 80 characters for a message ("..." and the full length after it).
std::string shortName(const std::string& name) {
  constexpr std::size_t kShown = 80;
  if (name.size() <= kShown) return name;
  return name.substr(0, kShown) + "... (" + std::to_string(name.size()) + " characters)";
}

/// POSIX limits: NAME_MAX 255 bytes per component, PATH_MAX 4096 for the whole path. Beyond
/// them no file can exist, and quoting the name whole would bury the reason.
void checkPosesFileName(const std::string& poses_file, const std::string& shown_manifest) {
  bool too_long = poses_file.size() >= 4096;
  for (const fs::path& part : fs::path(poses_file)) too_long = too_long || part.native().size() > 255;
  if (too_long)
    throw InvalidInput(shown_manifest + ": poses.file: file name too long ('" + shortName(poses_file) + "')");
}

/// What the header row says: the columns required for the convention (and the centres), where
/// each column is, and which uncertainty columns a centres-only file gives.
struct PosesColumns {
  std::vector<std::string> rotation;
  std::vector<std::string> required;
  std::string expected_list;
  std::map<std::string, std::size_t> index;  // name -> position in the row
  std::size_t fields = 0;
  bool sigmas = false, covariance = false;

  bool has(const std::string& name) const { return index.count(name) != 0; }
};

PosesColumns expectedColumns(PoseConvention convention) {
  PosesColumns c;
  c.rotation = rotationColumns(convention);
  c.required = {"scan", "x", "y", "z"};
  c.required.insert(c.required.end(), c.rotation.begin(), c.rotation.end());
  c.expected_list = joinColumns(c.required) + " (optional: role, side)";
  return c;
}

/// The uncertainty columns come as a whole set: sx,sy,sz or all of cxx..czz, not both.
bool wholeColumnSet(const PosesColumns& c, const std::vector<std::string>& set, const std::string& where) {
  std::size_t present = 0;
  for (const std::string& name : set) present += c.index.count(name);
  if (present > 0 && present < set.size())
    for (const std::string& name : set)
      if (!c.has(name))
        throw InvalidInput(where + "missing column " + quoteInput(name) + " (the columns " + joinColumns(set) +
                           " come together)");
  return present == set.size();
}

void readPosesHeader(Dataset& ds, const std::vector<std::string>& fields, const std::string& where,
                     PosesColumns& c) {
  // A centre column makes the file centres-only: its rows carry the measured centres
  // and no scans (docs/formats.md, "Measured centres").
  for (const std::string& name : fields) ds.centres_only = ds.centres_only || contains(kCentreColumns, name);
  if (ds.centres_only) {
    c.required.erase(c.required.begin());  // no scan
    c.required.insert(c.required.end(), kCentreColumns.begin(), kCentreColumns.end());
    c.expected_list = joinColumns(c.required) + " (optional: role, name, and sx,sy,sz or cxx,cxy,cxz,cyy,cyz,czz)";
  }
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string& name = fields[i];
    const bool centre_extra = contains(kSigmaColumns, name) || contains(kCovarianceColumns, name) || name == "name";
    const bool known = contains(c.required, name) || name == "role" || (ds.centres_only ? centre_extra : name == "side");
    if (name.empty())
      throw InvalidInput(where + "empty column name in the header (column " + std::to_string(i + 1) + ")");
    if (ds.centres_only && name == "scan")
      throw InvalidInput(where + "column 'scan' beside the centre columns cx, cy, cz: a dataset has either scans "
                                 "or measured centres, not both");
    if (ds.centres_only && name == "side")
      throw InvalidInput(where + "column 'side' beside the centre columns cx, cy, cz: a measured centre's cy "
                                 "already says on which side it lies");
    if (!known)
      throw InvalidInput(where + "unknown column " + quoteInput(name) + " for convention " +
                         toString(ds.convention) + ", expected " + c.expected_list);
    if (!c.index.emplace(name, i).second)
      throw InvalidInput(where + "column " + quoteInput(name) + " appears twice in the header");
  }
  for (const std::string& name : c.required)
    if (!c.has(name))
      throw InvalidInput(where + "missing column " + quoteInput(name) + " for convention " +
                         toString(ds.convention) + ", expected " + c.expected_list);
  if (ds.centres_only) {
    c.sigmas = wholeColumnSet(c, kSigmaColumns, where);
    c.covariance = wholeColumnSet(c, kCovarianceColumns, where);
    if (c.sigmas && c.covariance)
      throw InvalidInput(where + "columns sx,sy,sz and cxx..czz both given: state the centre's uncertainty one way");
  }
  c.fields = fields.size();
}

/// One data row's fields by column name, its numbers and lengths checked (messages name the
/// row and the column).
class PoseRow {
public:
  PoseRow(const std::vector<std::string>& fields, const PosesColumns& columns, const std::string& where,
          double unit_scale)
      : fields_(fields), columns_(columns), where_(where), unit_scale_(unit_scale) {}

  const std::string& field(const std::string& name) const { return fields_[columns_.index.at(name)]; }

  double number(const std::string& name) const {
    const std::string& s = field(name);
    double v = 0;
    bool not_finite = false;
    if (s.empty()) throw InvalidInput(where_ + "column " + quoteInput(name) + ": empty, expected a number");
    if (!parseNumber(s, v, not_finite))
      throw InvalidInput(where_ + "column " + quoteInput(name) + ": " + quoteInput(s) + " is not " +
                         (not_finite ? "a finite number" : "a number"));
    return v;
  }

  double length(const std::string& name) const {
    const double mm = unit_scale_ * number(name);
    if (!(std::abs(mm) <= kMaxLengthMm))
      throw InvalidInput(where_ + "column '" + name + "': " + quoteInput(field(name)) +
                         " is outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                         " mm (docs/formats.md, \"Limits\")");
    return mm;
  }

private:
  const std::vector<std::string>& fields_;
  const PosesColumns& columns_;
  const std::string& where_;
  double unit_scale_;
};

DatasetSample readPoseRow(const Dataset& ds, const PosesColumns& columns, const PoseRow& row, int line_no,
                          const fs::path& manifest_dir, const std::string& poses_file, const std::string& where) {
  DatasetSample sample;
  sample.line = line_no;
  if (ds.centres_only) {
    sample.scan = columns.has("name") && !row.field("name").empty()
                      ? row.field("name")
                      : fs::path(poses_file).filename().string() + ":" + std::to_string(line_no);
    sample.centre = Eigen::Vector3d(row.length("cx"), row.length("cy"), row.length("cz"));
    if (columns.sigmas || columns.covariance) {
      sample.centre_covariance = centreCovariance([&](const std::string& name) { return row.number(name); },
                                                  columns.sigmas, ds.unit_scale, where);
      sample.centre_covariance_given = true;
    }
  } else {
    sample.scan = row.field("scan");
    if (sample.scan.empty()) throw InvalidInput(where + "column 'scan': empty, expected a file name");
    sample.scan_path = manifest_dir / sample.scan;
  }
  const Eigen::Vector3d t_be(row.length("x"), row.length("y"), row.length("z"));
  std::vector<double> values;
  for (const std::string& name : columns.rotation) values.push_back(row.number(name));
  Eigen::Matrix3d r;
  try {
    r = rotationFromValues(ds.convention, values);
  } catch (const InvalidInput& e) {
    throw InvalidInput(where + e.what());
  }
  sample.T_BE.linear() = r;
  sample.T_BE.translation() = t_be;
  sample.role = Role::Calibrate;
  if (columns.has("role") && !row.field("role").empty())
    sample.role = parseRole(row.field("role"), where + "column 'role'");
  sample.side = ds.center_side;
  if (ds.centres_only) sample.side = Side::Plus;  // the centre's cy carries the side
  if (columns.has("side") && !row.field("side").empty())
    sample.side = parseSide(row.field("side"), where + "column 'side'", false);
  return sample;
}

}  // namespace

void loadPoses(Dataset& ds, const fs::path& manifest_dir, const std::string& shown_manifest,
               const std::string& poses_file) {
  checkPosesFileName(poses_file, shown_manifest);
  ds.poses_path = manifest_dir / poses_file;
  const std::string shown = ds.poses_path.string();
  std::error_code ec;
  if (!fs::exists(ds.poses_path, ec))
    throw IoError(shown + ": poses file not found (poses.file of " + shown_manifest + ")");
  const std::string text = readInputFile(ds.poses_path, "poses file", kMaxPosesBytes, InputText::Yes);

  PosesColumns columns = expectedColumns(ds.convention);
  bool have_header = false;
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> fields;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = shown + ":" + std::to_string(line_no) + ": ";
    if (!splitCsvLine(line, fields)) throw InvalidInput(where + "unterminated quoted field");
    if (!have_header) {
      readPosesHeader(ds, fields, where, columns);
      have_header = true;
      continue;
    }
    if (fields.size() != columns.fields)
      throw InvalidInput(where + std::to_string(fields.size()) + " fields, expected " +
                         std::to_string(columns.fields) + " as in the header");
    const PoseRow row(fields, columns, where, ds.unit_scale);
    ds.samples.push_back(readPoseRow(ds, columns, row, line_no, manifest_dir, poses_file, where));
  }
  if (!have_header) throw InvalidInput(shown + ": empty, expected a header row " + columns.expected_list);
  if (ds.samples.empty()) throw InvalidInput(shown + ": no pose rows after the header");
}

}  // namespace dataset_detail
}  // namespace spherecal
