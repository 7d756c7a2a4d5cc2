// SPDX-License-Identifier: BSD-3-Clause
// The dataset manifest and its poses CSV (formats.md, "Dataset manifest" and "Poses").
#include "spherecal/io/dataset.h"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"
#include "yaml_input.h"

namespace spherecal {

SensorKind parseSensorKind(const std::string& name, const std::string& what) {
  if (name == "profile") return SensorKind::Profile;
  if (name == "cloud") return SensorKind::Cloud;
  throw InvalidInput(what + ": unknown sensor " + quoteInput(name) + ", expected profile or cloud");
}

std::string toString(SensorKind sensor) { return sensor == SensorKind::Cloud ? "cloud" : "profile"; }

namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

/// Strict number: the whole text is a finite decimal number. Returns false otherwise;
/// `not_finite` tells a NaN/inf spelling from garbage.
bool parseNumber(const std::string& text, double& value, bool& not_finite) {
  not_finite = false;
  if (text.empty()) return false;
  // YAML spellings of the special values count as non-finite numbers too.
  static const std::set<std::string> kSpecial = {".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF",
                                                 "+.inf", "+.Inf", "+.INF", "-.inf", "-.Inf", "-.INF"};
  if (kSpecial.count(text)) {
    not_finite = true;
    return false;
  }
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0') return false;
  // Reject hexadecimal floats: not a CSV/YAML decimal.
  if (text.find_first_of("xX") != std::string::npos) return false;
  if (!std::isfinite(v)) {  // "nan", "inf", or an overflow such as 1e999
    not_finite = true;
    return false;
  }
  value = v;
  return true;
}

/// `YYYY-MM-DD`, optionally followed by `THH:MM` or `THH:MM:SS` (ISO 8601, no zone), with
/// month 1-12, day 1-31, hour < 24, minutes and seconds < 60.
bool isIsoDate(const std::string& s) {
  auto digits = [&](std::size_t pos, std::size_t n, int lo, int hi) {
    if (s.size() < pos + n) return false;
    int v = 0;
    for (std::size_t i = pos; i < pos + n; ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      v = 10 * v + (s[i] - '0');
    }
    return v >= lo && v <= hi;
  };
  if (!(digits(0, 4, 0, 9999) && s.size() >= 10 && s[4] == '-' && digits(5, 2, 1, 12) && s[7] == '-' &&
        digits(8, 2, 1, 31)))
    return false;
  if (s.size() == 10) return true;
  if (!(s[10] == 'T' && digits(11, 2, 0, 23) && s.size() >= 16 && s[13] == ':' && digits(14, 2, 0, 59)))
    return false;
  return s.size() == 16 || (s.size() == 19 && s[16] == ':' && digits(17, 2, 0, 59));
}

// --- YAML manifest --------------------------------------------------------------------

class Manifest {
public:
  Manifest(const YAML::Node& root, std::string shown) : root_(root), shown_(std::move(shown)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InvalidInput(shown_ + ": " + key + ": " + what);
  }

  /// Keys of `node` (a map at `prefix`) must be in `allowed`.
  void checkKeys(const YAML::Node& node, const std::string& prefix,
                 const std::set<std::string>& allowed) const {
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("<non-scalar key>");
      if (!allowed.count(key)) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        throw InvalidInput(shown_ + ": unknown key " + quoteInput(prefix + key) + " (expected one of " + list + ")");
      }
    }
  }

  YAML::Node map(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined() || n.IsNull()) throw InvalidInput(shown_ + ": missing required key " + quoteInput(path));
    if (!n.IsMap()) fail(path, "expected a map of keys");
    return n;
  }

  std::optional<std::string> optionalScalar(const YAML::Node& parent, const std::string& key,
                                            const std::string& path) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined() || n.IsNull()) return std::nullopt;
    if (!n.IsScalar()) fail(path, "expected a single value");
    return n.Scalar();
  }

  std::string scalar(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    std::optional<std::string> s = optionalScalar(parent, key, path);
    if (!s) throw InvalidInput(shown_ + ": missing required key " + quoteInput(path));
    return *s;
  }

  double number(const std::string& text, const std::string& path) const {
    double v = 0;
    bool not_finite = false;
    if (!parseNumber(text, v, not_finite))
      fail(path, quoteInput(text) + " is not " + (not_finite ? "finite" : "a number"));
    return v;
  }

  /// A length in the manifest's units, returned in mm, |value| <= `limit_mm`.
  double length(const std::string& text, const std::string& path, double unit_scale, double limit_mm) const {
    const double mm = unit_scale * number(text, path);
    if (!(std::abs(mm) <= limit_mm))
      fail(path, quoteInput(text) + " is outside the plausible range +-" + messageNumber(limit_mm) +
                     " mm (docs/formats.md, \"Limits\")");
    return mm;
  }

  const std::string& shown() const { return shown_; }

private:
  YAML::Node root_;
  std::string shown_;
};

// --- CSV ------------------------------------------------------------------------------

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

void loadPoses(Dataset& ds, const fs::path& manifest_dir, const std::string& shown_manifest,
               const std::string& poses_file) {
  // POSIX limits: NAME_MAX 255 bytes per component, PATH_MAX 4096 for the whole path. Beyond
  // them no file can exist, and quoting the name whole would bury the reason.
  bool too_long = poses_file.size() >= 4096;
  for (const fs::path& part : fs::path(poses_file)) too_long = too_long || part.native().size() > 255;
  if (too_long)
    throw InvalidInput(shown_manifest + ": poses.file: file name too long ('" + shortName(poses_file) + "')");
  ds.poses_path = manifest_dir / poses_file;
  const std::string shown = ds.poses_path.string();
  std::error_code ec;
  if (!fs::exists(ds.poses_path, ec))
    throw IoError(shown + ": poses file not found (poses.file of " + shown_manifest + ")");
  const std::string text = readInputFile(ds.poses_path, "poses file", kMaxPosesBytes, InputText::Yes);

  const std::vector<std::string> rotation = rotationColumns(ds.convention);
  std::vector<std::string> required = {"scan", "x", "y", "z"};
  required.insert(required.end(), rotation.begin(), rotation.end());
  std::string expected_list = joinColumns(required) + " (optional: role, side)";
  bool sigma_columns = false, covariance_columns = false;

  std::map<std::string, std::size_t> column_index;  // name -> position in the row
  std::size_t header_fields = 0;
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
      // A centre column makes the file centres-only: its rows carry the measured centres
      // and no scans (docs/formats.md, "Measured centres").
      for (const std::string& name : fields) ds.centres_only = ds.centres_only || contains(kCentreColumns, name);
      if (ds.centres_only) {
        required.erase(required.begin());  // no scan
        required.insert(required.end(), kCentreColumns.begin(), kCentreColumns.end());
        expected_list = joinColumns(required) + " (optional: role, name, and sx,sy,sz or cxx,cxy,cxz,cyy,cyz,czz)";
      }
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string& name = fields[i];
        const bool centre_extra = contains(kSigmaColumns, name) || contains(kCovarianceColumns, name) || name == "name";
        const bool known = contains(required, name) || name == "role" || (ds.centres_only ? centre_extra : name == "side");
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
                             toString(ds.convention) + ", expected " + expected_list);
        if (!column_index.emplace(name, i).second)
          throw InvalidInput(where + "column " + quoteInput(name) + " appears twice in the header");
      }
      for (const std::string& name : required)
        if (!column_index.count(name))
          throw InvalidInput(where + "missing column " + quoteInput(name) + " for convention " +
                             toString(ds.convention) + ", expected " + expected_list);
      if (ds.centres_only) {
        // The uncertainty columns come as a whole set: sx,sy,sz or all of cxx..czz, not both.
        auto whole = [&](const std::vector<std::string>& set) {
          std::size_t present = 0;
          for (const std::string& name : set) present += column_index.count(name);
          if (present > 0 && present < set.size())
            for (const std::string& name : set)
              if (!column_index.count(name))
                throw InvalidInput(where + "missing column " + quoteInput(name) + " (the columns " +
                                   joinColumns(set) + " come together)");
          return present == set.size();
        };
        sigma_columns = whole(kSigmaColumns);
        covariance_columns = whole(kCovarianceColumns);
        if (sigma_columns && covariance_columns)
          throw InvalidInput(where + "columns sx,sy,sz and cxx..czz both given: state the centre's uncertainty one way");
      }
      header_fields = fields.size();
      have_header = true;
      continue;
    }

    if (fields.size() != header_fields)
      throw InvalidInput(where + std::to_string(fields.size()) + " fields, expected " +
                         std::to_string(header_fields) + " as in the header");
    auto field = [&](const std::string& name) -> const std::string& { return fields[column_index.at(name)]; };
    auto number = [&](const std::string& name) {
      const std::string& s = field(name);
      double v = 0;
      bool not_finite = false;
      if (s.empty()) throw InvalidInput(where + "column " + quoteInput(name) + ": empty, expected a number");
      if (!parseNumber(s, v, not_finite))
        throw InvalidInput(where + "column " + quoteInput(name) + ": " + quoteInput(s) + " is not " +
                           (not_finite ? "a finite number" : "a number"));
      return v;
    };

    auto length = [&](const std::string& name) {
      const double mm = ds.unit_scale * number(name);
      if (!(std::abs(mm) <= kMaxLengthMm))
        throw InvalidInput(where + "column '" + name + "': " + quoteInput(field(name)) +
                           " is outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                           " mm (docs/formats.md, \"Limits\")");
      return mm;
    };

    DatasetSample sample;
    sample.line = line_no;
    if (ds.centres_only) {
      sample.scan = column_index.count("name") && !field("name").empty()
                        ? field("name")
                        : fs::path(poses_file).filename().string() + ":" + std::to_string(line_no);
      sample.centre = Eigen::Vector3d(length("cx"), length("cy"), length("cz"));
      if (sigma_columns || covariance_columns) {
        sample.centre_covariance = centreCovariance(number, sigma_columns, ds.unit_scale, where);
        sample.centre_covariance_given = true;
      }
    } else {
      sample.scan = field("scan");
      if (sample.scan.empty()) throw InvalidInput(where + "column 'scan': empty, expected a file name");
      sample.scan_path = manifest_dir / sample.scan;
    }
    const Eigen::Vector3d t_be(length("x"), length("y"), length("z"));
    std::vector<double> values;
    for (const std::string& name : rotation) values.push_back(number(name));
    Eigen::Matrix3d r;
    try {
      r = rotationFromValues(ds.convention, values);
    } catch (const InvalidInput& e) {
      throw InvalidInput(where + e.what());
    }
    sample.T_BE.linear() = r;
    sample.T_BE.translation() = t_be;
    sample.role = Role::Calibrate;
    if (column_index.count("role") && !field("role").empty())
      sample.role = parseRole(field("role"), where + "column 'role'");
    sample.side = ds.center_side;
    if (ds.centres_only) sample.side = Side::Plus;  // the centre's cy carries the side
    if (column_index.count("side") && !field("side").empty())
      sample.side = parseSide(field("side"), where + "column 'side'", false);
    ds.samples.push_back(sample);
  }
  if (!have_header) throw InvalidInput(shown + ": empty, expected a header row " + expected_list);
  if (ds.samples.empty()) throw InvalidInput(shown + ": no pose rows after the header");
}

}  // namespace

Dataset loadDataset(const fs::path& manifest) {
  const std::string shown = manifest.string();
  const YAML::Node root = detail::loadYamlInput(manifest, "manifest", kMaxManifestBytes);
  if (!root.IsMap()) throw InvalidInput(shown + ": expected a YAML map of keys (spherecal_dataset, setup, ...)");
  const Manifest m(root, shown);

  Dataset ds;
  ds.manifest_path = manifest;
  try {
    const std::string version = m.scalar(root, "spherecal_dataset", "spherecal_dataset");
    if (version != "1") m.fail("spherecal_dataset", "unsupported version " + quoteInput(version) + ", expected 1");
    m.checkKeys(root, "", {"spherecal_dataset", "setup", "units", "sphere", "center_side", "poses", "acquired",
                          "section_band", "scanner", "sensor"});
    const YAML::Node sphere = m.map(root, "sphere", "sphere");
    m.checkKeys(sphere, "sphere.", {"radius", "center", "nominal"});
    const YAML::Node poses = m.map(root, "poses", "poses");
    m.checkKeys(poses, "poses.", {"file", "convention", "tool", "frame"});

    ds.setup = parseSetup(m.scalar(root, "setup", "setup"), shown + ": setup");
    ds.units = m.scalar(root, "units", "units");
    if (ds.units == "mm")
      ds.unit_scale = 1.0;
    else if (ds.units == "m")
      ds.unit_scale = 1000.0;
    else
      m.fail("units", "unknown units " + quoteInput(ds.units) + ", expected mm or m");

    // `radius: estimate` (the radius is not known, e.g. HandEyeSync): `nominal` is required
    // and gives the R the profiles are fitted with; calibrate() estimates the radius.
    const std::string radius_text = m.scalar(sphere, "radius", "sphere.radius");
    const std::optional<std::string> nominal_text = m.optionalScalar(sphere, "nominal", "sphere.nominal");
    std::string key = "sphere.radius", text = radius_text;
    if (radius_text == "estimate") {
      if (!nominal_text)
        m.fail("sphere.nominal", "required when sphere.radius is 'estimate' (the radius to start from, e.g. nominal: 40)");
      ds.sphere_radius_estimate = true;
      key = "sphere.nominal";
      text = *nominal_text;
    } else if (nominal_text) {
      m.fail("sphere.nominal", "only allowed with sphere.radius: estimate (radius is " + quoteInput(radius_text) + ")");
    }
    const double radius = m.length(text, key, ds.unit_scale, kMaxSphereRadiusMm);
    if (!(radius > 0)) m.fail(key, "must be > 0, got " + quoteInput(text));
    ds.sphere_radius = radius;

    const YAML::Node center = sphere["center"];
    if (center.IsDefined() && !center.IsNull()) {
      if (!center.IsSequence() || center.size() != 3)
        m.fail("sphere.center", "expected a list of 3 numbers [x, y, z]");
      Eigen::Vector3d c;
      for (std::size_t i = 0; i < 3; ++i) {
        const std::string path = "sphere.center[" + std::to_string(i) + "]";
        if (!center[i].IsScalar()) m.fail(path, "expected a number");
        c[static_cast<Eigen::Index>(i)] = m.length(center[i].Scalar(), path, ds.unit_scale, kMaxLengthMm);
      }
      ds.sphere_center = c;
    }

    const YAML::Node band = root["section_band"];
    if (band.IsDefined() && !band.IsNull()) {
      if (!band.IsSequence() || band.size() != 2 || !band[0].IsScalar() || !band[1].IsScalar())
        m.fail("section_band", "expected [low, high], section radii as fractions of the sphere radius");
      const double low = m.number(band[0].Scalar(), "section_band[0]");
      const double high = m.number(band[1].Scalar(), "section_band[1]");
      if (!(low >= 0 && high > low && high <= 1.5))
        m.fail("section_band", "[" + band[0].Scalar() + ", " + band[1].Scalar() +
                                   "]: expected 0 <= low < high <= 1.5 (fractions of the sphere radius)");
      ds.section_band_low = low;
      ds.section_band_high = high;
      ds.section_band_given = true;
    }

    const YAML::Node scanner = root["scanner"];
    if (scanner.IsDefined() && !scanner.IsNull()) {
      if (!scanner.IsMap()) m.fail("scanner", "expected a map {bow: mm, fov_x: mm}");
      m.checkKeys(scanner, "scanner.", {"bow", "fov_x"});
      Dataset::ScannerSpec spec;
      spec.bow_mm = m.length(m.scalar(scanner, "bow", "scanner.bow"), "scanner.bow", ds.unit_scale, kMaxSphereRadiusMm);
      if (!(spec.bow_mm >= 0)) m.fail("scanner.bow", "must be >= 0 (the bow's size; its sign is not needed), got " + messageNumber(spec.bow_mm / ds.unit_scale));
      spec.fov_x_mm = m.length(m.scalar(scanner, "fov_x", "scanner.fov_x"), "scanner.fov_x", ds.unit_scale, kMaxLengthMm);
      if (!(spec.fov_x_mm > 0)) m.fail("scanner.fov_x", "must be > 0, got " + messageNumber(spec.fov_x_mm / ds.unit_scale));
      ds.scanner = spec;
    }

    if (const std::optional<std::string> sensor = m.optionalScalar(root, "sensor", "sensor"))
      ds.sensor = parseSensorKind(*sensor, shown + ": sensor");

    const std::optional<std::string> side = m.optionalScalar(root, "center_side", "center_side");
    ds.center_side = side ? parseSide(*side, shown + ": center_side", true) : Side::Plus;

    if (const std::optional<std::string> acquired = m.optionalScalar(root, "acquired", "acquired")) {
      if (!isIsoDate(*acquired))
        m.fail("acquired", quoteInput(*acquired) + " is not a date YYYY-MM-DD (optionally THH:MM[:SS])");
      ds.acquired = *acquired;
    }

    const std::string file = m.scalar(poses, "file", "poses.file");
    if (file.empty()) m.fail("poses.file", "empty, expected a file name");
    ds.convention = parsePoseConvention(m.scalar(poses, "convention", "poses.convention"),
                                        shown + ": poses.convention");
    for (const char* key : {"tool", "frame"})
      if (const std::optional<std::string> v = m.optionalScalar(poses, key, std::string("poses.") + key)) {
        if (v->empty()) m.fail(std::string("poses.") + key, "empty, expected the name of a frame");
        (key[0] == 't' ? ds.pose_tool : ds.pose_frame) = *v;
      }
    loadPoses(ds, manifest.parent_path(), shown, file);
  } catch (const YAML::Exception& e) {
    // Conversion errors inside yaml-cpp (should not happen: we read scalars as text).
    throw InvalidInput(shown + ": " + escapeInput(e.msg));
  }
  return ds;
}

bool isDatasetManifest(const fs::path& path) {
  try {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return false;
    const std::uintmax_t size = fs::file_size(path, ec);
    if (ec || size > kMaxManifestBytes) return false;
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    // Cheapest rejections first, on the first bytes: binary content, a PCD header.
    std::string text(std::min<std::uintmax_t>(size, 512), '\0');
    in.read(text.data(), static_cast<std::streamsize>(text.size()));
    if (text.find('\0') != std::string::npos || text.rfind("# .PCD", 0) == 0 ||
        text.rfind("VERSION", 0) == 0)
      return false;
    std::ostringstream ss;
    ss << in.rdbuf();
    text += ss.str();
    // Cheap filter before parsing: most files under a data root are scans and results.
    if (text.find("spherecal_dataset") == std::string::npos) return false;
    const YAML::Node root = YAML::Load(text);
    return root.IsMap() && root["spherecal_dataset"].IsDefined();
  } catch (...) {
    return false;
  }
}

}  // namespace spherecal
