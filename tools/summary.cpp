// SPDX-License-Identifier: BSD-3-Clause
#include "summary.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "spherecal/error.h"

namespace spherecal::cli {
namespace {

std::string fmt(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c, d);
  return buf;
}

void printStats(std::ostream& out, const char* name, const ResidualStats& s) {
  out << "  " << name << ": " << s.count << " samples, ";
  if (s.count == 0)
    out << "none usable (no rms, mean or max)\n";
  else
    out << fmt("rms %.4f  mean %.4f  max %.4f mm\n", s.rms, s.mean, s.max);
}

}  // namespace

std::string poseToolName(const std::string& tool) { return tool.empty() ? "flange" : "TCP of " + tool; }
std::string poseFrameName(const std::string& frame) { return frame.empty() ? "base" : frame; }

void requireSameFrames(const CalibrationResult& r, const Dataset& d, const std::string& calibration,
                       const std::string& manifest) {
  if (r.pose_tool == d.pose_tool && r.pose_frame == d.pose_frame) return;
  throw InvalidInput(calibration + ": the calibration is relative to the " + poseToolName(r.pose_tool) + " in the " +
                     poseFrameName(r.pose_frame) + " (pose_tool / pose_frame), but " + manifest +
                     "'s poses are the " + poseToolName(d.pose_tool) + " in the " + poseFrameName(d.pose_frame) +
                     " (poses.tool / poses.frame): import both with the same tool and frame (docs/import.md, "
                     "\"Frames\")");
}

void printSummary(std::ostream& out, const CalibrationResult& r) {
  out << "method " << r.method << ", " << toString(r.setup) << ", transform scanner -> "
      << transformParentName(r) << " (mm):\n";
  const Eigen::Matrix4d& M = r.transform.matrix();
  for (int i = 0; i < 4; ++i)
    out << fmt("  [%12.6f %12.6f %12.6f", M(i, 0), M(i, 1), M(i, 2)) << fmt(" %12.4f]\n", M(i, 3));
  out << "sphere centre " << (r.setup == Setup::EyeToHand ? "p_E" : "p_B")
      << (r.pose_tool.empty() && r.pose_frame.empty() ? "" : " in " + sphereCenterFrameName(r))
      << (r.sphere_center_estimated ? " (estimated)" : " (given)")
      << fmt(": %.4f %.4f %.4f mm\n", r.sphere_center.x(), r.sphere_center.y(), r.sphere_center.z());
  out << "residuals:\n";
  printStats(out, "calibrate", r.calibrate);
  if (r.verify) printStats(out, "verify", *r.verify);
  if (r.loo_mean && r.loo_max)
    out << fmt("  leave-one-out: mean %.4f  max %.4f mm", *r.loo_mean, *r.loo_max)
        << (r.loo_folds_from_full ? " (folds from the full solutions: --fast-loo)\n" : "\n");
  if (r.sigma_translation_mm && r.sigma_rotation_deg)
    out << fmt("std dev: translation %.4f %.4f %.4f mm", r.sigma_translation_mm->x(),
               r.sigma_translation_mm->y(), r.sigma_translation_mm->z())
        << fmt(", rotation %.5f %.5f %.5f deg\n", r.sigma_rotation_deg->x(),
               r.sigma_rotation_deg->y(), r.sigma_rotation_deg->z());
  if (!r.model.empty()) {
    out << "model " << r.model;
    if (r.sphere_radius_effective)
      out << fmt(", effective sphere radius %.4f", *r.sphere_radius_effective)
          << (r.sphere_radius_effective_sigma ? fmt(" +- %.4f", *r.sphere_radius_effective_sigma) : std::string()) << " mm";
    if (r.sphere_radius_effective && r.sphere_radius_estimated && r.sphere_radius)
      out << fmt(" (estimated, nominal %.4f mm)", *r.sphere_radius);
    if (r.scanner_scale) out << fmt(", scanner scale s_x %.6f s_z %.6f", (*r.scanner_scale)(0), (*r.scanner_scale)(1));
    out << '\n';
    // The radius estimate's rounds (calibrate: a nominal the estimate rejects is replaced).
    for (const std::string& note : r.notes)
      if (note.rfind(kRadiusRoundsNote, 0) == 0) out << "  " << note << '\n';
    for (const ModelScore& m : r.models)
      out << "  " << m.name << std::string(m.name.size() < 13 ? 13 - m.name.size() : 0, ' ')
          << fmt(" leave-one-out mean %.4f  max %.4f mm", m.loo_mean, m.loo_max)
          << (m.chosen ? "  (chosen)" : "")
          // What the richer models saw, even when not chosen: a sphere radius or scanner scale
          // far from nominal is worth checking in the cell (certificate, scanner calibration).
          << (m.sphere_radius_effective ? fmt("  R_eff %.3f mm", *m.sphere_radius_effective) : std::string())
          << (m.scanner_scale ? fmt("  s_x %.5f s_z %.5f", (*m.scanner_scale)(0), (*m.scanner_scale)(1)) : std::string())
          << '\n';
  }
  out << fmt("condition number %.3g\n", r.condition_number);
  if (r.robot_noise)
    out << fmt("noise model: robot %.4f mm per axis", r.robot_noise->sigma_mm)
        << (!r.robot_noise->estimated ? std::string(" (given)")
            : r.centres_only          ? std::string(" (estimated; with the measured centres' noise, see the notes)")
                                      : fmt(" (estimated), circle-fit sigmas x %.3g", r.robot_noise->profile_scale))
        << (r.robot_noise->rotation_sigma_deg ? fmt(", orientation %.4f deg", *r.robot_noise->rotation_sigma_deg)
                                              : std::string())
        << '\n';
  if (r.plausibility)
    out << fmt("plausibility: chi-square %.1f, limit %.1f", r.plausibility->chi2, r.plausibility->limit)
        << fmt(" (%g degrees of freedom, robot error bound %.3g mm)", r.plausibility->dof, r.plausibility->bound_mm)
        << (r.plausibility->passed ? "" : ": FAILED") << '\n';
  if (r.status == "failed") out << "FAILED: " << r.failure << '\n';
  std::size_t rejected = 0;
  for (const SampleResult& s : r.samples)
    if (!s.used && s.role == Role::Calibrate) ++rejected;
  if (rejected > 0) {
    out << rejected << " calibrate sample(s) not used:\n";
    for (const SampleResult& s : r.samples)
      if (!s.used && s.role == Role::Calibrate) out << "  " << s.scan << ": " << s.reason << '\n';
  }
  for (const SampleResult& s : r.samples)
    if (s.role == Role::Verify && !std::isfinite(s.residual))
      out << "  verify " << s.scan << " not evaluated: " << s.reason << '\n';
}

void printTruthComparison(std::ostream& out, const CalibrationResult& r, const SimTruth& truth) {
  const Eigen::Isometry3d est = r.transform.rigidPart();
  const Eigen::Vector3d dt = est.translation() - truth.T_true.translation();
  const double angle_deg =
      Eigen::AngleAxisd(est.linear() * truth.T_true.linear().transpose()).angle() * 180.0 / M_PI;
  // True calibration error: where the estimated calibration puts the sphere centre versus
  // where it truly is, for the dataset's true poses (robot frame).
  double sum = 0, max = 0;
  const Eigen::Matrix4d T_true = truth.T_true.matrix();
  for (const auto& s : truth.samples) {
    const Eigen::Vector4d c(s.center_scanner.x(), s.center_scanner.y(), s.center_scanner.z(), 1);
    Eigen::Vector3d e;
    if (truth.setup == Setup::EyeToHand)
      e = (r.transform.matrix() * c).head<3>() - (T_true * c).head<3>();
    else
      e = s.T_BE_true.linear() * ((r.transform.matrix() * c).head<3>() - (T_true * c).head<3>());
    sum += e.norm();
    max = std::max(max, e.norm());
  }
  const double n = static_cast<double>(std::max<std::size_t>(truth.samples.size(), 1));
  out << "versus truth:\n"
      << fmt("  translation error %.4f mm (%.4f %.4f %.4f)\n", dt.norm(), dt.x(), dt.y(), dt.z())
      << fmt("  rotation error %.5f deg\n", angle_deg)
      << fmt("  sphere centre error %.4f mm\n", (r.sphere_center - truth.sphere_center).norm())
      << fmt("  true calibration error at the dataset's poses: mean %.4f  max %.4f mm\n", sum / n, max);
}

}  // namespace spherecal::cli
