// SPDX-License-Identifier: BSD-3-Clause
// The calibration result YAML written (formats.md, "Calibration result"), through YamlWriter
// so that the layout follows the spec (block maps, flow lists) and every double round-trips
// exactly (yamlNumber: the shortest text that reads back to the same value). The keys go in
// the spec's order: the transform, the sphere centre, residuals and samples, then the extras.
#include <string>
#include <vector>

#include "spherecal/io/atomic_file.h"
#include "spherecal/io/result.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"

namespace spherecal {
namespace {

std::string residualStatsYaml(const ResidualStats& s) {
  return YamlFlowMap().integer("count", s.count).number("rms", s.rms).number("mean", s.mean).number("max", s.max).str();
}

std::string numberPairYaml(const Eigen::Vector2d& v) { return yamlNumbers({v(0), v(1)}); }

void writeResultTransform(YamlWriter& y, const CalibrationResult& r) {
  const Eigen::Matrix4d& matrix = r.transform.matrix();  // the YAML boundary
  const Eigen::Isometry3d rigid = r.transform.rigidPart();
  Eigen::Quaterniond q(rigid.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d t = matrix.topRightCorner<3, 1>();
  const std::string parent = r.setup == Setup::EyeToHand ? "base" : "flange";
  y.begin("transform", "scanner frame into " + parent);
  y.text("parent", parent);
  y.text("child", "scanner");
  std::vector<std::string> rows;
  for (int i = 0; i < 4; ++i) rows.push_back(yamlNumbers({matrix(i, 0), matrix(i, 1), matrix(i, 2), matrix(i, 3)}));
  y.value("matrix", yamlFlowSequence(rows));
  y.value("translation", yamlNumbers(t));
  y.value("quaternion", yamlNumbers({q.w(), q.x(), q.y(), q.z()}));
  y.end();
}

void writeResultSamples(YamlWriter& y, const std::vector<SampleResult>& samples) {
  if (samples.empty()) {
    y.value("samples", "[]");
    return;
  }
  y.begin("samples");
  for (const SampleResult& s : samples) {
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

/// The method, leave-one-out, uncertainty and where the result came from.
void writeResultProvenance(YamlWriter& y, const CalibrationResult& r) {
  y.text("method", r.method);
  y.flag("sphere_center_estimated", r.sphere_center_estimated);
  if (r.loo_mean || r.loo_max) {
    YamlFlowMap m;
    if (r.loo_mean) m.number("mean", *r.loo_mean);
    if (r.loo_max) m.number("max", *r.loo_max);
    if (r.loo_folds_from_full) m.text("folds", "from-full");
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
  if (r.sphere_radius_estimated) y.flag("sphere_radius_estimated", true);
  if (r.sphere_radius_solved_at) y.number("sphere_radius_solved_at", *r.sphere_radius_solved_at);
  if (!r.pose_convention.empty()) y.text("pose_convention", r.pose_convention);
  if (r.acquired) y.text("acquired", *r.acquired);
  if (!r.pose_tool.empty()) y.text("pose_tool", r.pose_tool);
  if (!r.pose_frame.empty()) y.text("pose_frame", r.pose_frame);
  if (!r.notes.empty()) {
    y.begin("notes");
    for (const std::string& n : r.notes) y.item(yamlScalar(n));
    y.end();
  }
}

/// The candidate models, the chosen one's extra unknowns, the input and the section band.
void writeResultModels(YamlWriter& y, const CalibrationResult& r) {
  if (!r.models.empty()) {
    y.begin("models", "leave-one-out per candidate model");
    for (const ModelScore& s : r.models) {
      YamlFlowMap m;
      m.text("name", s.name).number("loo_mean", s.loo_mean).number("loo_max", s.loo_max).flag("chosen", s.chosen);
      if (s.sphere_radius_effective) m.number("sphere_radius_effective", *s.sphere_radius_effective);
      if (s.scanner_scale) m.value("scanner_scale", numberPairYaml(*s.scanner_scale));
      y.item(m.str());
    }
    y.end();
  }
  if (!r.model.empty()) y.text("model", r.model);
  if (r.sphere_radius_effective) y.number("sphere_radius_effective", *r.sphere_radius_effective);
  if (r.sphere_radius_effective_sigma) y.number("sphere_radius_effective_sigma", *r.sphere_radius_effective_sigma);
  if (r.scanner_scale) y.value("scanner_scale", numberPairYaml(*r.scanner_scale));
  if (r.scanner_scale_sigma) y.value("scanner_scale_sigma", numberPairYaml(*r.scanner_scale_sigma));
  if (r.centres_only) y.text("input", "centres");
  if (r.section_band) y.value("section_band", numberPairYaml(*r.section_band));
}

/// The robot noise and plausibility records, the status and why it failed.
void writeResultChecks(YamlWriter& y, const CalibrationResult& r) {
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
}

}  // namespace

std::string resultToYaml(const CalibrationResult& r) {
  YamlWriter y(28);
  y.integer("spherecal_calibration", 1);
  y.text("setup", toString(r.setup));
  y.text("units", r.units);
  writeResultTransform(y, r);
  y.value("sphere_center", yamlNumbers(r.sphere_center));
  y.begin("residuals");
  y.value("calibrate", residualStatsYaml(r.calibrate));
  if (r.verify) y.value("verify", residualStatsYaml(*r.verify));
  y.end();
  writeResultSamples(y, r.samples);
  // Extras (formats.md: readers ignore keys they don't know).
  writeResultProvenance(y, r);
  writeResultModels(y, r);
  writeResultChecks(y, r);
  return y.str();
}

void writeResult(const CalibrationResult& result, const std::filesystem::path& path) {
  writeFileAtomic(path, resultToYaml(result));
}

}  // namespace spherecal
