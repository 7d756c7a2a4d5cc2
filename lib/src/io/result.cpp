// SPDX-License-Identifier: BSD-3-Clause
// The calibration result YAML (formats.md, "Calibration result"). Written through
// YamlWriter so that the layout follows the spec (block maps, flow lists) and every double
// round-trips exactly (yamlNumber: the shortest text that reads back to the same value);
// read with yaml-cpp.
#include "spherecal/io/result.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "yaml_input.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

// --- writing ---------------------------------------------------------------------------

std::string stats(const ResidualStats& s) {
  return YamlFlowMap().integer("count", s.count).number("rms", s.rms).number("mean", s.mean).number("max", s.max).str();
}

// --- reading ---------------------------------------------------------------------------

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

  const std::string& shown() const { return shown_; }

private:
  std::string shown_;
};

}  // namespace

Eigen::Isometry3d rigidPart(const Eigen::Matrix4d& matrix) {
  return ScannerTransform::affine(Eigen::Affine3d(matrix)).rigidPart();
}

ScannerTransform::Kind resultTransformKind(const std::string& method, const std::string& model) {
  const bool rigid = method == "best" && (model.empty() || model == "rigid" || model == "rigid+radius");
  return rigid ? ScannerTransform::Kind::Rigid : ScannerTransform::Kind::Affine;
}

std::string resultToYaml(const CalibrationResult& r) {
  const Eigen::Matrix4d& matrix = r.transform.matrix();  // the YAML boundary
  const Eigen::Isometry3d rigid = r.transform.rigidPart();
  Eigen::Quaterniond q(rigid.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d t = matrix.topRightCorner<3, 1>();
  const std::string parent = r.setup == Setup::EyeToHand ? "base" : "flange";
  const auto pair = [](const Eigen::Vector2d& v) { return yamlNumbers({v(0), v(1)}); };

  YamlWriter y(28);
  y.integer("spherecal_calibration", 1);
  y.text("setup", toString(r.setup));
  y.text("units", r.units);
  y.begin("transform", "scanner frame into " + parent);
  y.text("parent", parent);
  y.text("child", "scanner");
  std::vector<std::string> rows;
  for (int i = 0; i < 4; ++i) rows.push_back(yamlNumbers({matrix(i, 0), matrix(i, 1), matrix(i, 2), matrix(i, 3)}));
  y.value("matrix", yamlFlowSequence(rows));
  y.value("translation", yamlNumbers(t));
  y.value("quaternion", yamlNumbers({q.w(), q.x(), q.y(), q.z()}));
  y.end();
  y.value("sphere_center", yamlNumbers(r.sphere_center));
  y.begin("residuals");
  y.value("calibrate", stats(r.calibrate));
  if (r.verify) y.value("verify", stats(*r.verify));
  y.end();
  if (r.samples.empty()) {
    y.value("samples", "[]");
  } else {
    y.begin("samples");
    for (const SampleResult& s : r.samples) {
      YamlFlowMap m;
      m.text("scan", s.scan).text("role", toString(s.role)).flag("used", s.used);
      m.number("section_radius", s.section_radius).value("center_scanner", yamlNumbers(s.center_scanner));
      m.number("residual", s.residual).number("weight", s.weight).text("side", sideToString(s.side));
      if (!s.reason.empty()) m.text("reason", s.reason);
      if (s.residual_vector) m.value("residual_vector", yamlNumbers(*s.residual_vector));
      if (s.threshold) m.number("threshold", *s.threshold);
      if (s.r_over_R) m.number("r_over_R", *s.r_over_R);
      if (s.in_band) m.flag("in_band", *s.in_band);
      y.item(m.str());
    }
    y.end();
  }
  // Extras (formats.md: readers ignore keys they don't know).
  y.text("method", r.method);
  y.flag("sphere_center_estimated", r.sphere_center_estimated);
  if (r.loo_mean || r.loo_max) {
    YamlFlowMap m;
    if (r.loo_mean) m.number("mean", *r.loo_mean);
    if (r.loo_max) m.number("max", *r.loo_max);
    y.value("leave_one_out", m.str());
  }
  if (r.sigma_translation_mm || r.sigma_rotation_deg || r.sigma_sphere_center_mm) {
    y.begin("uncertainty", "one standard deviation");
    if (r.sigma_translation_mm) y.value("translation_mm", yamlNumbers(*r.sigma_translation_mm));
    if (r.sigma_rotation_deg) y.value("rotation_deg", yamlNumbers(*r.sigma_rotation_deg));
    if (r.sigma_sphere_center_mm) y.value("sphere_center_mm", yamlNumbers(*r.sigma_sphere_center_mm));
    y.end();
  }
  y.number("condition_number", r.condition_number);
  y.text("tool_version", r.tool_version);
  y.text("dataset", r.dataset);
  if (r.sphere_radius) y.number("sphere_radius", *r.sphere_radius);
  if (!r.pose_convention.empty()) y.text("pose_convention", r.pose_convention);
  if (r.acquired) y.text("acquired", *r.acquired);
  if (!r.pose_tool.empty()) y.text("pose_tool", r.pose_tool);
  if (!r.pose_frame.empty()) y.text("pose_frame", r.pose_frame);
  if (!r.notes.empty()) {
    y.begin("notes");
    for (const std::string& n : r.notes) y.item(yamlScalar(n));
    y.end();
  }
  if (!r.models.empty()) {
    y.begin("models", "leave-one-out per candidate model");
    for (const ModelScore& s : r.models) {
      YamlFlowMap m;
      m.text("name", s.name).number("loo_mean", s.loo_mean).number("loo_max", s.loo_max).flag("chosen", s.chosen);
      if (s.sphere_radius_effective) m.number("sphere_radius_effective", *s.sphere_radius_effective);
      if (s.scanner_scale) m.value("scanner_scale", pair(*s.scanner_scale));
      y.item(m.str());
    }
    y.end();
  }
  if (!r.model.empty()) y.text("model", r.model);
  if (r.sphere_radius_effective) y.number("sphere_radius_effective", *r.sphere_radius_effective);
  if (r.sphere_radius_effective_sigma) y.number("sphere_radius_effective_sigma", *r.sphere_radius_effective_sigma);
  if (r.scanner_scale) y.value("scanner_scale", pair(*r.scanner_scale));
  if (r.scanner_scale_sigma) y.value("scanner_scale_sigma", pair(*r.scanner_scale_sigma));
  if (r.centres_only) y.text("input", "centres");
  if (r.section_band) y.value("section_band", pair(*r.section_band));
  if (r.robot_noise) {
    const RobotNoiseRecord& n = *r.robot_noise;
    YamlFlowMap m;
    m.number("sigma", n.sigma_mm).flag("estimated", n.estimated).number("prior", n.prior_mm);
    m.integer("samples", n.samples).integer("dof", n.dof).number("profile_scale", n.profile_scale);
    if (n.rotation_sigma_deg) m.number("rotation_sigma", *n.rotation_sigma_deg);
    y.value("robot_noise", m.str());
  }
  if (r.plausibility) {
    const PlausibilityRecord& p = *r.plausibility;
    YamlFlowMap m;
    m.number("chi2", p.chi2).integer("dof", p.dof).number("limit", p.limit).number("bound", p.bound_mm);
    y.value("plausibility", m.flag("passed", p.passed).str());
  }
  y.text("status", r.status);
  if (!r.failure.empty()) y.text("failure", r.failure);
  return y.str();
}

void writeResult(const CalibrationResult& result, const fs::path& path) {
  writeFileAtomic(path, resultToYaml(result));
}

void requireFiniteSolution(const CalibrationResult& r, const std::string& shown) {
  const auto fail = [&](const std::string& key) {
    throw DegenerateData(shown + ": the solution's " + key + " is not finite (the solve diverged; "
                         "look for absurd poses or a degenerate pose set)");
  };
  if (!r.transform.matrix().allFinite()) fail("transform.matrix");
  if (!r.sphere_center.allFinite()) fail("sphere_center");
  const auto stats = [&](const ResidualStats& s, const std::string& key) {
    if (!std::isfinite(s.rms) || !std::isfinite(s.mean) || !std::isfinite(s.max)) fail(key);
  };
  stats(r.calibrate, "residuals.calibrate");
  if (r.verify) stats(*r.verify, "residuals.verify");
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    // A sample without a centre keeps its .nan values (formats.md); one that took part in
    // the solve must be finite.
    if (s.used && (!std::isfinite(s.residual) || !s.center_scanner.allFinite() || !std::isfinite(s.weight)))
      fail("samples[" + std::to_string(i) + "] (" + quoteInput(s.scan) + ")");
  }
  if ((r.loo_mean && !std::isfinite(*r.loo_mean)) || (r.loo_max && !std::isfinite(*r.loo_max)))
    fail("leave_one_out");
  for (const auto* v : {&r.sigma_translation_mm, &r.sigma_rotation_deg, &r.sigma_sphere_center_mm})
    if (*v && !(*v)->allFinite()) fail("uncertainty");
  if (!std::isfinite(r.condition_number)) fail("condition_number");
}

std::string transformParentName(const CalibrationResult& r) {
  if (r.setup == Setup::EyeToHand) return r.pose_frame.empty() ? "base" : r.pose_frame;
  return r.pose_tool.empty() ? "flange" : "TCP of " + r.pose_tool;
}

std::string sphereCenterFrameName(const CalibrationResult& r) {
  if (r.setup == Setup::EyeToHand) return r.pose_tool.empty() ? "flange" : "TCP of " + r.pose_tool;
  return r.pose_frame.empty() ? "base" : r.pose_frame;
}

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

    const YAML::Node tf = rd.map(root, "transform", "transform");
    if (Reader::present(tf, "parent")) {
      const std::string parent = rd.text(tf, "parent", "transform.parent");
      const std::string expected = r.setup == Setup::EyeToHand ? "base" : "flange";
      if (parent != expected)
        rd.fail("transform.parent", quoteInput(parent) + " contradicts setup " + toString(r.setup) +
                                        " (expected " + expected + ")");
    }
    // The matrix is classified once method and model are read (resultTransformKind).
    Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
    bool from_quaternion = false;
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
    r.sphere_center = rd.vector3(root, "sphere_center", "sphere_center");

    const YAML::Node res = rd.map(root, "residuals", "residuals");
    r.calibrate = rd.stats(res, "calibrate", "residuals.calibrate");
    if (Reader::present(res, "verify")) r.verify = rd.stats(res, "verify", "residuals.verify");

    const YAML::Node samples = rd.get(root, "samples", "samples");
    if (!samples.IsSequence()) rd.fail("samples", "expected a list");
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const std::string p = "samples[" + std::to_string(i) + "]";
      const YAML::Node n = samples[i];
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
      r.samples.push_back(s);
    }

    // Extras: all optional.
    if (Reader::present(root, "method")) r.method = rd.text(root, "method", "method");
    if (Reader::present(root, "sphere_center_estimated"))
      r.sphere_center_estimated = rd.boolean(root, "sphere_center_estimated", "sphere_center_estimated");
    if (Reader::present(root, "leave_one_out")) {
      const YAML::Node loo = rd.map(root, "leave_one_out", "leave_one_out");
      if (Reader::present(loo, "mean")) r.loo_mean = rd.number(loo, "mean", "leave_one_out.mean");
      if (Reader::present(loo, "max")) r.loo_max = rd.number(loo, "max", "leave_one_out.max");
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
    if (Reader::present(root, "models")) {
      const YAML::Node models = root["models"];
      if (!models.IsSequence()) rd.fail("models", "expected a list");
      for (std::size_t i = 0; i < models.size(); ++i) {
        const std::string p = "models[" + std::to_string(i) + "]";
        if (!models[i].IsMap()) rd.fail(p, "expected a map of keys");
        ModelScore m;
        m.name = rd.text(models[i], "name", p + ".name");
        m.loo_mean = rd.number(models[i], "loo_mean", p + ".loo_mean");
        m.loo_max = rd.number(models[i], "loo_max", p + ".loo_max");
        if (Reader::present(models[i], "chosen")) m.chosen = rd.boolean(models[i], "chosen", p + ".chosen");
        if (Reader::present(models[i], "sphere_radius_effective"))
          m.sphere_radius_effective = rd.number(models[i], "sphere_radius_effective", p + ".sphere_radius_effective");
        if (Reader::present(models[i], "scanner_scale")) {
          const YAML::Node v = models[i]["scanner_scale"];
          if (!v.IsSequence() || v.size() != 2) rd.fail(p + ".scanner_scale", "expected a list of 2 numbers [s_x, s_z]");
          m.scanner_scale = Eigen::Vector2d(rd.number(v[0], p + ".scanner_scale[0]"), rd.number(v[1], p + ".scanner_scale[1]"));
        }
        r.models.push_back(m);
      }
    }
    if (Reader::present(root, "model")) r.model = rd.text(root, "model", "model");
    // A quaternion defines a rotation whatever the method; a matrix is of the kind method and
    // model say, and one said to be rigid must be.
    r.transform = from_quaternion
                      ? ScannerTransform::rigid(Eigen::Isometry3d(matrix))
                      : ScannerTransform::fromMatrix(matrix, resultTransformKind(r.method, r.model),
                                                     shown + ": transform.matrix (method " + quoteInput(r.method) +
                                                         ", model " + quoteInput(r.model) + ")");
    if (Reader::present(root, "sphere_radius_effective")) {
      r.sphere_radius_effective = rd.number(root, "sphere_radius_effective", "sphere_radius_effective");
      if (!(*r.sphere_radius_effective > 0)) rd.fail("sphere_radius_effective", "expected a radius > 0");
    }
    if (Reader::present(root, "sphere_radius_effective_sigma"))
      r.sphere_radius_effective_sigma =
          rd.number(root, "sphere_radius_effective_sigma", "sphere_radius_effective_sigma");
    const auto pair = [&](const char* key, const char* shape = "[s_x, s_z]") {
      const YAML::Node v = root[key];
      if (!v.IsSequence() || v.size() != 2) rd.fail(key, std::string("expected a list of 2 numbers ") + shape);
      const std::string k = key;
      return Eigen::Vector2d(rd.number(v[0], k + "[0]"), rd.number(v[1], k + "[1]"));
    };
    if (Reader::present(root, "scanner_scale")) r.scanner_scale = pair("scanner_scale");
    if (Reader::present(root, "section_band")) r.section_band = pair("section_band", "[low, high]");
    if (Reader::present(root, "input")) {
      const std::string input = rd.text(root, "input", "input");
      if (input != "centres") rd.fail("input", quoteInput(input) + ": expected centres (absent for scans)");
      r.centres_only = true;
    }
    if (Reader::present(root, "scanner_scale_sigma")) r.scanner_scale_sigma = pair("scanner_scale_sigma");
    const auto count = [&](const YAML::Node& m, const char* key, const std::string& path) {
      const double v = rd.number(m, key, path);
      if (!(v >= 0 && v <= 1e9 && v == std::floor(v))) rd.fail(path, "expected a whole number >= 0");
      return static_cast<int>(v);
    };
    if (Reader::present(root, "robot_noise")) {
      const YAML::Node m = rd.map(root, "robot_noise", "robot_noise");
      RobotNoiseRecord n;
      n.sigma_mm = rd.number(m, "sigma", "robot_noise.sigma");
      if (Reader::present(m, "estimated")) n.estimated = rd.boolean(m, "estimated", "robot_noise.estimated");
      if (Reader::present(m, "prior")) n.prior_mm = rd.number(m, "prior", "robot_noise.prior");
      if (Reader::present(m, "samples")) n.samples = count(m, "samples", "robot_noise.samples");
      if (Reader::present(m, "dof")) n.dof = count(m, "dof", "robot_noise.dof");
      if (Reader::present(m, "profile_scale")) n.profile_scale = rd.number(m, "profile_scale", "robot_noise.profile_scale");
      if (Reader::present(m, "rotation_sigma"))
        n.rotation_sigma_deg = rd.number(m, "rotation_sigma", "robot_noise.rotation_sigma");
      r.robot_noise = n;
    }
    if (Reader::present(root, "plausibility")) {
      const YAML::Node m = rd.map(root, "plausibility", "plausibility");
      PlausibilityRecord t;
      t.chi2 = rd.number(m, "chi2", "plausibility.chi2");
      if (Reader::present(m, "dof")) t.dof = count(m, "dof", "plausibility.dof");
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
  } catch (const YAML::Exception& e) {
    throw InvalidInput(shown + ": " + escapeInput(e.msg));
  }
  return r;
}

}  // namespace spherecal
