// SPDX-License-Identifier: BSD-3-Clause
// The calibration result YAML read (formats.md, "Calibration result") with yaml-cpp: the
// required keys, then the extras (all optional), each refusal naming the key.
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/result.h"
#include "spherecal/io/yaml_writer.h"
#include "yaml_input.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

class Reader {
public:
  explicit Reader(std::string shown) : shown_(std::move(shown)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InvalidInput(shown_ + ": " + key + ": " + what);
  }
  [[noreturn]] void missing(const std::string& key) const {
    throw InvalidInput(shown_ + ": missing required key " + quoteInput(key));
  }

  static bool present(const YAML::Node& parent, const std::string& key) {
    const YAML::Node n = parent[key];
    return n.IsDefined() && !n.IsNull();
  }

  YAML::Node get(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    if (!present(parent, key)) missing(path);
    return parent[key];
  }

  YAML::Node map(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const YAML::Node n = get(parent, key, path);
    if (!n.IsMap()) fail(path, "expected a map of keys");
    return n;
  }

  std::string text(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(path, "expected a single value");
    return n.Scalar();
  }
  std::string text(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    return text(get(parent, key, path), path);
  }

  double number(const YAML::Node& n, const std::string& path) const {
    const std::string s = text(n, path);
    if (s == ".nan" || s == ".NaN" || s == ".NAN") return std::numeric_limits<double>::quiet_NaN();
    if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf" || s == "+.Inf" || s == "+.INF")
      return std::numeric_limits<double>::infinity();
    if (s == "-.inf" || s == "-.Inf" || s == "-.INF") return -std::numeric_limits<double>::infinity();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end == s.c_str() || *end != '\0' || s.find_first_of("xX") != std::string::npos ||
        std::isnan(v))
      fail(path, quoteInput(s) + " is not a number");
    return v;
  }
  double number(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    return number(get(parent, key, path), path);
  }

  std::size_t count(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const std::string s = text(parent, key, path);
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18)
      fail(path, quoteInput(s) + " is not a non-negative integer");
    return static_cast<std::size_t>(std::strtoull(s.c_str(), nullptr, 10));
  }

  bool boolean(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const std::string s = text(parent, key, path);
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
    fail(path, quoteInput(s) + " is not true or false");
  }

  Eigen::Vector3d vector3(const YAML::Node& n, const std::string& path) const {
    if (!n.IsSequence() || n.size() != 3) fail(path, "expected a list of 3 numbers");
    Eigen::Vector3d v;
    for (std::size_t i = 0; i < 3; ++i)
      v[static_cast<Eigen::Index>(i)] = number(n[i], path + "[" + std::to_string(i) + "]");
    return v;
  }
  Eigen::Vector3d vector3(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    return vector3(get(parent, key, path), path);
  }

  ResidualStats stats(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const YAML::Node n = map(parent, key, path);
    ResidualStats s;
    s.count = count(n, "count", path + ".count");
    s.rms = number(n, "rms", path + ".rms");
    s.mean = number(n, "mean", path + ".mean");
    s.max = number(n, "max", path + ".max");
    return s;
  }

  /// `parent[key]`, a list of 2 numbers (`shape` names them in the message).
  Eigen::Vector2d numberPair(const YAML::Node& parent, const char* key, const char* shape = "[s_x, s_z]") const {
    const YAML::Node v = parent[key];
    if (!v.IsSequence() || v.size() != 2) fail(key, std::string("expected a list of 2 numbers ") + shape);
    const std::string k = key;
    return Eigen::Vector2d(number(v[0], k + "[0]"), number(v[1], k + "[1]"));
  }

  /// A count written as a number: whole, >= 0 and at most 1e9.
  int wholeNumber(const YAML::Node& m, const char* key, const std::string& path) const {
    const double v = number(m, key, path);
    if (!(v >= 0 && v <= 1e9 && v == std::floor(v))) fail(path, "expected a whole number >= 0");
    return static_cast<int>(v);
  }

  const std::string& shown() const { return shown_; }

private:
  std::string shown_;
};

/// The transform's matrix as written, or from translation + quaternion (`from_quaternion`);
/// its kind is decided once method and model are read (resultTransformKind).
Eigen::Matrix4d readResultMatrix(const Reader& rd, const YAML::Node& root, Setup setup, bool& from_quaternion) {
  const YAML::Node tf = rd.map(root, "transform", "transform");
  if (Reader::present(tf, "parent")) {
    const std::string parent = rd.text(tf, "parent", "transform.parent");
    const std::string expected = setup == Setup::EyeToHand ? "base" : "flange";
    if (parent != expected)
      rd.fail("transform.parent", quoteInput(parent) + " contradicts setup " + toString(setup) +
                                      " (expected " + expected + ")");
  }
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  from_quaternion = false;
  if (Reader::present(tf, "matrix")) {
    const YAML::Node m = tf["matrix"];
    if (!m.IsSequence() || m.size() != 4) rd.fail("transform.matrix", "expected 4 rows of 4 numbers");
    for (std::size_t i = 0; i < 4; ++i) {
      const std::string row = "transform.matrix[" + std::to_string(i) + "]";
      if (!m[i].IsSequence() || m[i].size() != 4) rd.fail(row, "expected 4 numbers");
      for (std::size_t j = 0; j < 4; ++j)
        matrix(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
            rd.number(m[i][j], row + "[" + std::to_string(j) + "]");
    }
    // Whatever the kind (a result with the contract's keys alone reads as affine), a 4 x 4 of
    // a rigid or affine map ends in [0, 0, 0, 1]: anything else is not a transform.
    if ((matrix.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
      rd.fail("transform.matrix[3]", "[" + yamlNumber(matrix(3, 0)) + ", " + yamlNumber(matrix(3, 1)) + ", " +
                                         yamlNumber(matrix(3, 2)) + ", " + yamlNumber(matrix(3, 3)) +
                                         "], expected [0, 0, 0, 1]");
  } else if (Reader::present(tf, "translation") && Reader::present(tf, "quaternion")) {
    // A writer that gives only translation + quaternion still defines the transform.
    const YAML::Node qn = tf["quaternion"];
    if (!qn.IsSequence() || qn.size() != 4) rd.fail("transform.quaternion", "expected [qw, qx, qy, qz]");
    Eigen::Quaterniond q(rd.number(qn[0], "transform.quaternion[0]"), rd.number(qn[1], "transform.quaternion[1]"),
                         rd.number(qn[2], "transform.quaternion[2]"), rd.number(qn[3], "transform.quaternion[3]"));
    if (!(std::abs(q.norm() - 1.0) <= 1e-3))
      rd.fail("transform.quaternion", "norm " + yamlNumber(q.norm()) + ", expected 1");
    matrix.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
    matrix.topRightCorner<3, 1>() = rd.vector3(tf, "translation", "transform.translation");
    from_quaternion = true;
  } else {
    rd.missing("transform.matrix");
  }
  return matrix;
}

SampleResult readResultSample(const Reader& rd, const YAML::Node& n, const std::string& p) {
  const std::string& shown = rd.shown();
  if (!n.IsMap()) rd.fail(p, "expected a map of keys");
  SampleResult s;
  s.scan = rd.text(n, "scan", p + ".scan");
  s.role = parseRole(rd.text(n, "role", p + ".role"), shown + ": " + p + ".role");
  s.used = rd.boolean(n, "used", p + ".used");
  s.section_radius = rd.number(n, "section_radius", p + ".section_radius");
  s.center_scanner = rd.vector3(n, "center_scanner", p + ".center_scanner");
  s.residual = rd.number(n, "residual", p + ".residual");
  s.weight = rd.number(n, "weight", p + ".weight");
  if (Reader::present(n, "side"))
    s.side = parseSide(rd.text(n, "side", p + ".side"), shown + ": " + p + ".side", false);
  else
    s.side = s.center_scanner.y() < 0 ? Side::Minus : Side::Plus;
  if (Reader::present(n, "reason")) s.reason = rd.text(n, "reason", p + ".reason");
  if (Reader::present(n, "residual_vector"))
    s.residual_vector = rd.vector3(n, "residual_vector", p + ".residual_vector");
  if (Reader::present(n, "threshold")) s.threshold = rd.number(n, "threshold", p + ".threshold");
  if (Reader::present(n, "r_over_R")) s.r_over_R = rd.number(n, "r_over_R", p + ".r_over_R");
  if (Reader::present(n, "in_band")) s.in_band = rd.boolean(n, "in_band", p + ".in_band");
  return s;
}

/// The method, leave-one-out, uncertainty and where the result came from (all optional).
void readResultProvenance(const Reader& rd, const YAML::Node& root, CalibrationResult& r) {
  if (Reader::present(root, "method")) r.method = rd.text(root, "method", "method");
  if (Reader::present(root, "sphere_center_estimated"))
    r.sphere_center_estimated = rd.boolean(root, "sphere_center_estimated", "sphere_center_estimated");
  if (Reader::present(root, "leave_one_out")) {
    const YAML::Node loo = rd.map(root, "leave_one_out", "leave_one_out");
    if (Reader::present(loo, "mean")) r.loo_mean = rd.number(loo, "mean", "leave_one_out.mean");
    if (Reader::present(loo, "max")) r.loo_max = rd.number(loo, "max", "leave_one_out.max");
    if (Reader::present(loo, "folds")) {
      const std::string folds = rd.text(loo, "folds", "leave_one_out.folds");
      if (folds != "cold" && folds != "from-full")
        rd.fail("leave_one_out.folds", quoteInput(folds) + " is not cold or from-full");
      r.loo_folds_from_full = folds == "from-full";
    }
  }
  if (Reader::present(root, "uncertainty")) {
    const YAML::Node u = rd.map(root, "uncertainty", "uncertainty");
    if (Reader::present(u, "translation_mm"))
      r.sigma_translation_mm = rd.vector3(u, "translation_mm", "uncertainty.translation_mm");
    if (Reader::present(u, "rotation_deg"))
      r.sigma_rotation_deg = rd.vector3(u, "rotation_deg", "uncertainty.rotation_deg");
    if (Reader::present(u, "sphere_center_mm"))
      r.sigma_sphere_center_mm = rd.vector3(u, "sphere_center_mm", "uncertainty.sphere_center_mm");
  }
  if (Reader::present(root, "condition_number"))
    r.condition_number = rd.number(root, "condition_number", "condition_number");
  if (Reader::present(root, "tool_version")) r.tool_version = rd.text(root, "tool_version", "tool_version");
  if (Reader::present(root, "dataset")) r.dataset = rd.text(root, "dataset", "dataset");
  if (Reader::present(root, "sphere_radius")) r.sphere_radius = rd.number(root, "sphere_radius", "sphere_radius");
  if (Reader::present(root, "sphere_radius_estimated"))
    r.sphere_radius_estimated = rd.boolean(root, "sphere_radius_estimated", "sphere_radius_estimated");
  if (Reader::present(root, "sphere_radius_solved_at")) {
    const double v = rd.number(root, "sphere_radius_solved_at", "sphere_radius_solved_at");
    if (!(v > 0) || !std::isfinite(v)) rd.fail("sphere_radius_solved_at", "expected a radius > 0 (mm), got " + formatSignificant(v, 6));
    if (!r.sphere_radius_estimated)
      rd.fail("sphere_radius_solved_at", "only written with sphere_radius_estimated: true");
    r.sphere_radius_solved_at = v;
  }
  if (Reader::present(root, "pose_convention"))
    r.pose_convention = rd.text(root, "pose_convention", "pose_convention");
  if (Reader::present(root, "acquired")) r.acquired = rd.text(root, "acquired", "acquired");
  if (Reader::present(root, "pose_tool")) r.pose_tool = rd.text(root, "pose_tool", "pose_tool");
  if (Reader::present(root, "pose_frame")) r.pose_frame = rd.text(root, "pose_frame", "pose_frame");
  if (Reader::present(root, "notes")) {
    const YAML::Node notes = root["notes"];
    if (!notes.IsSequence()) rd.fail("notes", "expected a list");
    for (std::size_t i = 0; i < notes.size(); ++i)
      r.notes.push_back(rd.text(notes[i], "notes[" + std::to_string(i) + "]"));
  }
}

ModelScore readResultModelScore(const Reader& rd, const YAML::Node& n, const std::string& p) {
  if (!n.IsMap()) rd.fail(p, "expected a map of keys");
  ModelScore m;
  m.name = rd.text(n, "name", p + ".name");
  m.loo_mean = rd.number(n, "loo_mean", p + ".loo_mean");
  m.loo_max = rd.number(n, "loo_max", p + ".loo_max");
  if (Reader::present(n, "chosen")) m.chosen = rd.boolean(n, "chosen", p + ".chosen");
  if (Reader::present(n, "sphere_radius_effective"))
    m.sphere_radius_effective = rd.number(n, "sphere_radius_effective", p + ".sphere_radius_effective");
  if (Reader::present(n, "scanner_scale")) {
    const YAML::Node v = n["scanner_scale"];
    if (!v.IsSequence() || v.size() != 2) rd.fail(p + ".scanner_scale", "expected a list of 2 numbers [s_x, s_z]");
    m.scanner_scale = Eigen::Vector2d(rd.number(v[0], p + ".scanner_scale[0]"), rd.number(v[1], p + ".scanner_scale[1]"));
  }
  return m;
}

/// The chosen model's extra unknowns, the input and the section band (all optional).
void readResultModelExtras(const Reader& rd, const YAML::Node& root, CalibrationResult& r) {
  if (Reader::present(root, "sphere_radius_effective")) {
    r.sphere_radius_effective = rd.number(root, "sphere_radius_effective", "sphere_radius_effective");
    if (!(*r.sphere_radius_effective > 0)) rd.fail("sphere_radius_effective", "expected a radius > 0");
  }
  if (Reader::present(root, "sphere_radius_effective_sigma"))
    r.sphere_radius_effective_sigma =
        rd.number(root, "sphere_radius_effective_sigma", "sphere_radius_effective_sigma");
  if (Reader::present(root, "scanner_scale")) r.scanner_scale = rd.numberPair(root, "scanner_scale");
  if (Reader::present(root, "section_band")) r.section_band = rd.numberPair(root, "section_band", "[low, high]");
  if (Reader::present(root, "input")) {
    const std::string input = rd.text(root, "input", "input");
    if (input != "centres") rd.fail("input", quoteInput(input) + ": expected centres (absent for scans)");
    r.centres_only = true;
  }
  if (Reader::present(root, "scanner_scale_sigma")) r.scanner_scale_sigma = rd.numberPair(root, "scanner_scale_sigma");
}

/// The robot noise and plausibility records, the status and why it failed (all optional).
void readResultChecks(const Reader& rd, const YAML::Node& root, CalibrationResult& r) {
  if (Reader::present(root, "robot_noise")) {
    const YAML::Node m = rd.map(root, "robot_noise", "robot_noise");
    RobotNoiseRecord n;
    n.sigma_mm = rd.number(m, "sigma", "robot_noise.sigma");
    if (Reader::present(m, "estimated")) n.estimated = rd.boolean(m, "estimated", "robot_noise.estimated");
    if (Reader::present(m, "prior")) n.prior_mm = rd.number(m, "prior", "robot_noise.prior");
    if (Reader::present(m, "samples")) n.samples = rd.wholeNumber(m, "samples", "robot_noise.samples");
    if (Reader::present(m, "dof")) n.dof = rd.wholeNumber(m, "dof", "robot_noise.dof");
    if (Reader::present(m, "profile_scale")) n.profile_scale = rd.number(m, "profile_scale", "robot_noise.profile_scale");
    if (Reader::present(m, "rotation_sigma"))
      n.rotation_sigma_deg = rd.number(m, "rotation_sigma", "robot_noise.rotation_sigma");
    r.robot_noise = n;
  }
  if (Reader::present(root, "plausibility")) {
    const YAML::Node m = rd.map(root, "plausibility", "plausibility");
    PlausibilityRecord t;
    t.chi2 = rd.number(m, "chi2", "plausibility.chi2");
    if (Reader::present(m, "dof")) t.dof = rd.wholeNumber(m, "dof", "plausibility.dof");
    if (Reader::present(m, "limit")) t.limit = rd.number(m, "limit", "plausibility.limit");
    if (Reader::present(m, "bound")) t.bound_mm = rd.number(m, "bound", "plausibility.bound");
    if (Reader::present(m, "passed")) t.passed = rd.boolean(m, "passed", "plausibility.passed");
    r.plausibility = t;
  }
  if (Reader::present(root, "status")) {
    r.status = rd.text(root, "status", "status");
    if (r.status != "ok" && r.status != "failed") rd.fail("status", "expected ok or failed");
  }
  if (Reader::present(root, "failure")) r.failure = rd.text(root, "failure", "failure");
}

/// A result written in metres (`units: m`, every length in the file in m) as the same result
/// in mm, the unit every reader of CalibrationResult works in: each length times 1000;
/// ratios, angles, weights, counts and chi-square as they are, and so the keys that name
/// their unit (uncertainty's translation_mm and sphere_center_mm).
void toMillimetres(CalibrationResult& r) {
  constexpr double k = 1000.0;
  auto stats = [&](ResidualStats& s) { s.rms *= k, s.mean *= k, s.max *= k; };
  auto opt = [&](auto& v) {
    if (v) *v *= k;
  };
  Eigen::Matrix4d m = r.transform.matrix();
  m.topRightCorner<3, 1>() *= k;
  r.transform = r.transform.isRigid() ? ScannerTransform::rigid(Eigen::Isometry3d(m))
                                      : ScannerTransform::affine(Eigen::Affine3d(m));
  r.sphere_center *= k;
  stats(r.calibrate);
  if (r.verify) stats(*r.verify);
  for (SampleResult& s : r.samples) {
    s.section_radius *= k;
    s.center_scanner *= k;
    s.residual *= k;
    opt(s.residual_vector);
    opt(s.threshold);
  }
  opt(r.loo_mean);
  opt(r.loo_max);
  opt(r.sphere_radius);
  opt(r.sphere_radius_solved_at);
  opt(r.sphere_radius_effective);
  opt(r.sphere_radius_effective_sigma);
  for (ModelScore& sc : r.models) {
    sc.loo_mean *= k, sc.loo_max *= k;
    opt(sc.sphere_radius_effective);
  }
  if (r.robot_noise) r.robot_noise->sigma_mm *= k, r.robot_noise->prior_mm *= k;
  if (r.plausibility) r.plausibility->bound_mm *= k;
  r.units = "mm";
}

}  // namespace

CalibrationResult readResult(const fs::path& path) {
  const std::string shown = path.string();
  const YAML::Node root = detail::loadYamlInput(path, "calibration result", kMaxResultBytes);
  if (!root.IsMap()) throw InvalidInput(shown + ": expected a YAML map of keys (spherecal_calibration, ...)");
  const Reader rd(shown);
  CalibrationResult r;
  try {
    const std::string version = rd.text(root, "spherecal_calibration", "spherecal_calibration");
    if (version != "1") rd.fail("spherecal_calibration", "unsupported version " + quoteInput(version) + ", expected 1");
    r.setup = parseSetup(rd.text(root, "setup", "setup"), shown + ": setup");
    r.units = rd.text(root, "units", "units");
    if (r.units != "mm" && r.units != "m") rd.fail("units", "unknown units " + quoteInput(r.units) + ", expected mm or m");
    bool from_quaternion = false;
    const Eigen::Matrix4d matrix = readResultMatrix(rd, root, r.setup, from_quaternion);
    r.sphere_center = rd.vector3(root, "sphere_center", "sphere_center");

    const YAML::Node res = rd.map(root, "residuals", "residuals");
    r.calibrate = rd.stats(res, "calibrate", "residuals.calibrate");
    if (Reader::present(res, "verify")) r.verify = rd.stats(res, "verify", "residuals.verify");

    const YAML::Node samples = rd.get(root, "samples", "samples");
    if (!samples.IsSequence()) rd.fail("samples", "expected a list");
    for (std::size_t i = 0; i < samples.size(); ++i)
      r.samples.push_back(readResultSample(rd, samples[i], "samples[" + std::to_string(i) + "]"));

    readResultProvenance(rd, root, r);
    if (Reader::present(root, "models")) {
      const YAML::Node models = root["models"];
      if (!models.IsSequence()) rd.fail("models", "expected a list");
      for (std::size_t i = 0; i < models.size(); ++i)
        r.models.push_back(readResultModelScore(rd, models[i], "models[" + std::to_string(i) + "]"));
    }
    if (Reader::present(root, "model")) r.model = rd.text(root, "model", "model");
    // A quaternion defines a rotation whatever the method; a matrix is of the kind method and
    // model say, and one said to be rigid must be.
    r.transform = from_quaternion
                      ? ScannerTransform::rigid(Eigen::Isometry3d(matrix))
                      : ScannerTransform::fromMatrix(matrix, resultTransformKind(r.method, r.model),
                                                     shown + ": transform.matrix (method " + quoteInput(r.method) +
                                                         ", model " + quoteInput(r.model) + ")");
    readResultModelExtras(rd, root, r);
    readResultChecks(rd, root, r);
    if (r.units == "m") toMillimetres(r);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(shown + ": " + escapeInput(e.msg));
  }
  return r;
}

}  // namespace spherecal
