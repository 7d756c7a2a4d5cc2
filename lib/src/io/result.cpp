// SPDX-License-Identifier: BSD-3-Clause
// What a calibration result says beyond its keys (formats.md, "Calibration result"): the
// transform's kind from method and model, its frames' names, and the check that a solution is
// finite before it is written. Written in result_writer.cpp, read in result_reader.cpp.
#include "spherecal/io/result.h"

#include <cmath>
#include <string>

#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"  // kMaxLengthMm
#include "spherecal/text.h"

namespace spherecal {

Eigen::Isometry3d rigidPart(const Eigen::Matrix4d& matrix) {
  return ScannerTransform::affine(Eigen::Affine3d(matrix)).rigidPart();
}

ScannerTransform::Kind resultTransformKind(const std::string& method, const std::string& model) {
  const bool rigid = method == "best" && (model.empty() || model == "rigid" || model == "rigid+radius");
  return rigid ? ScannerTransform::Kind::Rigid : ScannerTransform::Kind::Affine;
}

void requireMatchingSetup(const CalibrationResult& calibration, const Dataset& dataset) {
  if (calibration.setup != dataset.setup)
    throw InvalidInput(dataset.manifest_path.string() + ": setup " + toString(dataset.setup) +
                       " does not match the calibration's " + toString(calibration.setup));
}

void requireFiniteSolution(const CalibrationResult& r, const std::string& shown) {
  const auto fail = [&](const std::string& key) {
    throw DegenerateData(shown + ": the solution's " + key + " is not finite (the solve diverged; "
                         "look for absurd poses or a degenerate pose set)");
  };
  if (!r.transform.matrix().allFinite()) fail("transform.matrix");
  if (!r.sphere_center.allFinite()) fail("sphere_center");
  const auto stats = [&](const ResidualStats& s, const std::string& key) {
    // count 0: no figures, .nan by design (formats.md)
    if (s.count > 0 && (!std::isfinite(s.rms) || !std::isfinite(s.mean) || !std::isfinite(s.max))) fail(key);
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

void requireUsableCalibration(const CalibrationResult& c, const std::string& shown) {
  // formats.md, status: a refused calibration is written for the report only.
  if (c.status != "ok")
    throw InvalidInput(shown + ": status: " + quoteInput(c.status) +
                       (c.failure.empty() ? std::string() : " (" + quoteInput(c.failure) + ")") +
                       ": a calibration spherecal refused, written for the report only: not a usable calibration");
  const Eigen::Matrix4d& M = c.transform.matrix();
  if (!M.allFinite()) throw InvalidInput(shown + ": transform.matrix has entries that are not finite: not a usable calibration");
  if (M.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw InvalidInput(shown + ": transform.matrix: the last row is not (0, 0, 0, 1)");
  const auto within = [](const Eigen::Vector3d& v) { return v.allFinite() && v.cwiseAbs().maxCoeff() <= kMaxLengthMm; };
  if (!within(M.topRightCorner<3, 1>()))
    throw InvalidInput(shown + ": transform.matrix: the translation lies beyond +-" + formatSignificant(kMaxLengthMm, 3) +
                       " mm (formats.md, Limits): not a usable calibration");
  if (!within(c.sphere_center))
    throw InvalidInput(shown + ": sphere_center is not finite or lies beyond +-" + formatSignificant(kMaxLengthMm, 3) +
                       " mm (formats.md, Limits): not a usable calibration");
}

std::string transformParentName(const CalibrationResult& r) {
  if (r.setup == Setup::EyeToHand) return r.pose_frame.empty() ? "base" : r.pose_frame;
  return r.pose_tool.empty() ? "flange" : "TCP of " + r.pose_tool;
}

std::string sphereCenterFrameName(const CalibrationResult& r) {
  if (r.setup == Setup::EyeToHand) return r.pose_tool.empty() ? "flange" : "TCP of " + r.pose_tool;
  return r.pose_frame.empty() ? "base" : r.pose_frame;
}

}  // namespace spherecal
