// SPDX-License-Identifier: BSD-3-Clause
// The dataset manifest (formats.md, "Dataset manifest"): its keys read and checked, in the
// manifest's units, then its poses CSV (dataset_poses.cpp).
#include "spherecal/io/dataset.h"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "dataset_internal.h"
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

std::string rotationAxesFrame(const Dataset& dataset) {
  if (dataset.setup == Setup::EyeToHand) return dataset.pose_tool.empty() ? "flange" : "TCP of " + dataset.pose_tool;
  return dataset.pose_frame.empty() ? "base" : dataset.pose_frame;
}

namespace dataset_detail {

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

}  // namespace dataset_detail

namespace {

namespace fs = std::filesystem;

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
  // A day the month has (Gregorian leap years): 2024-02-30 and 2023-02-29 are not dates.
  const int year = std::stoi(s.substr(0, 4)), month = std::stoi(s.substr(5, 2)), day = std::stoi(s.substr(8, 2));
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (day > kDays[month - 1] + (month == 2 && leap ? 1 : 0)) return false;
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
    if (!dataset_detail::parseNumber(text, v, not_finite))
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

void readManifestUnits(const Manifest& m, const YAML::Node& root, Dataset& ds) {
  ds.units = m.scalar(root, "units", "units");
  if (ds.units == "mm")
    ds.unit_scale = 1.0;
  else if (ds.units == "m")
    ds.unit_scale = 1000.0;
  else
    m.fail("units", "unknown units " + quoteInput(ds.units) + ", expected mm or m");
}

/// The sphere's radius (or `estimate` from a nominal) and its centre when known, in mm.
void readManifestSphere(const Manifest& m, const YAML::Node& sphere, Dataset& ds) {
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
}

void readManifestSectionBand(const Manifest& m, const YAML::Node& root, Dataset& ds) {
  const YAML::Node band = root["section_band"];
  if (!band.IsDefined() || band.IsNull()) return;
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

void readManifestScanner(const Manifest& m, const YAML::Node& root, Dataset& ds) {
  const YAML::Node scanner = root["scanner"];
  if (!scanner.IsDefined() || scanner.IsNull()) return;
  if (!scanner.IsMap()) m.fail("scanner", "expected a map {bow: mm, fov_x: mm}");
  m.checkKeys(scanner, "scanner.", {"bow", "fov_x"});
  Dataset::ScannerSpec spec;
  spec.bow_mm = m.length(m.scalar(scanner, "bow", "scanner.bow"), "scanner.bow", ds.unit_scale, kMaxSphereRadiusMm);
  if (!(spec.bow_mm >= 0)) m.fail("scanner.bow", "must be >= 0 (the bow's size; its sign is not needed), got " + messageNumber(spec.bow_mm / ds.unit_scale));
  spec.fov_x_mm = m.length(m.scalar(scanner, "fov_x", "scanner.fov_x"), "scanner.fov_x", ds.unit_scale, kMaxLengthMm);
  if (!(spec.fov_x_mm > 0)) m.fail("scanner.fov_x", "must be > 0, got " + messageNumber(spec.fov_x_mm / ds.unit_scale));
  ds.scanner = spec;
}

/// The sensor, the centre's side and the acquisition date, each optional.
void readManifestContext(const Manifest& m, const YAML::Node& root, Dataset& ds) {
  if (const std::optional<std::string> sensor = m.optionalScalar(root, "sensor", "sensor"))
    ds.sensor = parseSensorKind(*sensor, m.shown() + ": sensor");

  const std::optional<std::string> side = m.optionalScalar(root, "center_side", "center_side");
  ds.center_side = side ? parseSide(*side, m.shown() + ": center_side", true) : Side::Plus;

  if (const std::optional<std::string> acquired = m.optionalScalar(root, "acquired", "acquired")) {
    if (!isIsoDate(*acquired))
      m.fail("acquired", quoteInput(*acquired) + " is not a date YYYY-MM-DD (optionally THH:MM[:SS])");
    ds.acquired = *acquired;
  }
}

/// The `poses` map's convention and frames; returns its `file`.
std::string readManifestPoses(const Manifest& m, const YAML::Node& poses, Dataset& ds) {
  const std::string file = m.scalar(poses, "file", "poses.file");
  if (file.empty()) m.fail("poses.file", "empty, expected a file name");
  ds.convention = parsePoseConvention(m.scalar(poses, "convention", "poses.convention"),
                                      m.shown() + ": poses.convention");
  for (const char* key : {"tool", "frame"})
    if (const std::optional<std::string> v = m.optionalScalar(poses, key, std::string("poses.") + key)) {
      if (v->empty()) m.fail(std::string("poses.") + key, "empty, expected the name of a frame");
      (key[0] == 't' ? ds.pose_tool : ds.pose_frame) = *v;
    }
  return file;
}

}  // namespace

std::vector<std::pair<std::string, fs::path>> datasetInputs(const Dataset& dataset) {
  std::vector<std::pair<std::string, fs::path>> in = {{"the manifest", dataset.manifest_path},
                                                      {"the poses file", dataset.poses_path}};
  for (const DatasetSample& s : dataset.samples)
    if (!s.scan_path.empty()) in.emplace_back("the scan " + s.scan, s.scan_path);
  return in;
}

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
    readManifestUnits(m, root, ds);
    readManifestSphere(m, sphere, ds);
    readManifestSectionBand(m, root, ds);
    readManifestScanner(m, root, ds);
    readManifestContext(m, root, ds);
    const std::string file = readManifestPoses(m, poses, ds);
    dataset_detail::loadPoses(ds, manifest.parent_path(), shown, file);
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
