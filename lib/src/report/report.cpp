// SPDX-License-Identifier: BSD-3-Clause
// The calibration report page: summary tables and warnings as HTML, with the plots (Vega
// specs from report_plots.cpp and profile_plot.cpp) built from the result (and the dataset
// when given).
#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/SVD>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/poses.h"
#include "spherecal/registration/observation.h"  // residualVectorScanner
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "report_internal.h"

namespace spherecal {
namespace {

using detail::axis;
using detail::fmtNum;
using detail::jnum;
using detail::specText;
using detail::jround;
using detail::json;
using detail::linearScale;
using detail::statusScale;
using detail::topLegend;
using detail::vegaSpec;
using detail::componentSpec;
using detail::CoveragePoint;
using detail::coverage;
using detail::kEnlargedPoints;
using detail::modelSpec;
using detail::profileSpec;
using detail::projectionSpec;
using detail::radiusSpec;
using detail::residualSpec;
using detail::isEvaluation;
using detail::sampleStatus;

using detail::kRadToDeg;

// Thresholds of the plain-words warnings.
constexpr double kNearEquator = 0.95;   // r/R above: the centre's y is poorly determined
constexpr double kNearPole = 0.20;      // r/R below: few points, short arc
constexpr double kHighCondition = 1e3;  // scaled condition number of the solve
constexpr std::size_t kFewSamples = 12;
constexpr double kMinRotationSpreadDeg = 5.0;  // RMS about an axis, for a well-posed solve

std::string parentFrame(const CalibrationResult& r) { return transformParentName(r); }
/// What the poses are of and in (the result's pose_tool / pose_frame): "flange" or "TCP of
/// UTOOL 4"; "base" or "UFRAME 1".
std::string poseTool(const CalibrationResult& r) { return r.pose_tool.empty() ? "flange" : "TCP of " + r.pose_tool; }
std::string poseFrame(const CalibrationResult& r) { return r.pose_frame.empty() ? "base" : r.pose_frame; }
std::string capitalised(std::string s) {
  if (!s.empty() && s[0] >= 'a' && s[0] <= 'z') s[0] = static_cast<char>(s[0] - 'a' + 'A');
  return s;
}

/// The radius the sections were placed at, for r/R: the certified one; after `sphere.radius:
/// estimate`, the radius of the last run (sphere_radius_solved_at) or the estimate R_eff, not
/// the nominal (a start the estimate may have rejected).
std::optional<double> sphereRadius(const CalibrationResult& r, const Dataset* ds) {
  if (r.sphere_radius_estimated) {
    if (r.sphere_radius_solved_at) return r.sphere_radius_solved_at;
    if (r.sphere_radius_effective) return r.sphere_radius_effective;
  }
  if (r.sphere_radius) return r.sphere_radius;
  if (ds) return ds->sphere_radius;
  return std::nullopt;
}

// --- HTML parts -------------------------------------------------------------------------

std::string row(const std::string& key, const std::string& value_html) {
  return "<tr><th>" + htmlEscape(key) + "</th><td>" + value_html + "</td></tr>\n";
}

std::string vec3(const Eigen::Vector3d& v, const char* format = "%.4f") {
  return fmtNum(v.x(), format) + ", " + fmtNum(v.y(), format) + ", " + fmtNum(v.z(), format);
}

std::string statsRow(const std::string& name, const ResidualStats& s) {
  return "<tr><td>" + htmlEscape(name) + "</td><td class=\"num\">" + std::to_string(s.count) +
         "</td><td class=\"num\">" + fmtNum(s.rms) + "</td><td class=\"num\">" + fmtNum(s.mean) +
         "</td><td class=\"num\">" + fmtNum(s.max) + "</td></tr>\n";
}

/// The RMS spread (degrees) of the flange rotations about the base axes, relative to
/// their chordal mean: whether the poses cover enough orientations.
Eigen::Vector3d rotationSpreadDeg(const Dataset& ds) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const DatasetSample& s : ds.samples) sum += s.T_BE.linear();
  const Eigen::Matrix3d mean = nearestRotation(sum);  // the chordal mean rotation
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (const DatasetSample& s : ds.samples) {
    const Eigen::AngleAxisd aa(s.T_BE.linear() * mean.transpose());
    const Eigen::Vector3d v = aa.axis() * aa.angle() * kRadToDeg;
    acc += v.cwiseAbs2();
  }
  return (acc / double(std::max<std::size_t>(ds.samples.size(), 1))).cwiseSqrt();
}

struct Warning {
  bool bad = false;
  std::string text;
};

std::vector<Warning> warnings(const CalibrationResult& r, const Dataset* ds, std::optional<double> R,
                              const std::vector<ProfileView>* views) {
  std::vector<Warning> w;
  std::size_t calib = 0, used = 0, no_centre = 0, equator = 0, pole = 0;
  for (const SampleResult& s : r.samples) {
    if (s.role == Role::Calibrate) ++calib, used += s.used;
    if (!std::isfinite(s.residual)) ++no_centre;
    if (R && *R > 0 && std::isfinite(s.section_radius)) {
      equator += s.section_radius / *R > kNearEquator;
      pole += s.section_radius / *R < kNearPole;
    }
  }
  const bool evaluation = isEvaluation(r);
  if (evaluation)
    w.push_back({false, "An evaluation (verify -o): the calibration was solved on another dataset and every sample here "
                        "is a verify sample; nothing was calibrated on these."});
  if (used < calib && !evaluation)
    w.push_back({used * 4 < calib * 3, std::to_string(calib - used) + " of " + std::to_string(calib) +
                                           " calibrate samples were not used (reasons in the sample table)."});
  if (no_centre > 0)
    w.push_back({false, std::to_string(no_centre) + " profile(s) gave no sphere centre (the fit failed; reasons in the sample table)."});
  if (used < kFewSamples && !evaluation)
    w.push_back({used < 6, "Only " + std::to_string(used) + " samples determine the transform; 20-30 well spread poses are recommended."});
  if (equator > 0)
    w.push_back({false, std::to_string(equator) + " section(s) were cut near the sphere's equator (r/R > " + fmtNum(kNearEquator, "%.2f") +
                            "): their centre's y (across the laser plane) is poorly determined; residuals dominated by scanner y point there."});
  if (pole > 0)
    w.push_back({false, std::to_string(pole) + " section(s) were cut near a pole (r/R < " + fmtNum(kNearPole, "%.2f") +
                            "): short arcs with few points give noisy centres."});
  if (r.condition_number > kHighCondition)
    w.push_back({r.condition_number > 10 * kHighCondition,
                 "The solve is weakly determined (condition number " + fmtNum(r.condition_number, "%.3g") +
                     "): add poses with more varied orientations."});
  if (r.loo_max && r.calibrate.max > 0 && *r.loo_max > 2 * r.calibrate.max)
    w.push_back({false, "The leave-one-out error (max " + fmtNum(*r.loo_max) + " mm) is more than twice the calibrate residuals (max " +
                            fmtNum(r.calibrate.max) + " mm): the result depends strongly on individual samples."});
  if (r.verify && r.verify->count > 0 && r.calibrate.rms > 0 && r.verify->rms > 2 * r.calibrate.rms)
    w.push_back({r.verify->rms > 4 * r.calibrate.rms,
                 "The verify residuals (rms " + fmtNum(r.verify->rms) + " mm) are more than twice the calibrate residuals (rms " +
                     fmtNum(r.calibrate.rms) + " mm): the calibration does not generalise to the verify poses."});
  const Eigen::Matrix3d A = r.transform.matrix().topLeftCorner<3, 3>();
  const double ortho = (A.transpose() * A - Eigen::Matrix3d::Identity()).norm();
  if (ortho > 1e-6)
    w.push_back({false, "The transform is affine, not rigid (|A^T A - I| = " + fmtNum(ortho, "%.2g") +
                            ", method " + r.method + "): its rotation block contains scale and shear; the rigid part is shown."});
  if (ds && ds->samples.size() >= 3) {
    const Eigen::Vector3d spread = rotationSpreadDeg(*ds);
    if (spread.minCoeff() < kMinRotationSpreadDeg)
      w.push_back({false, "The " + poseTool(r) + " orientations vary little about one axis (RMS spread " +
                              vec3(spread, "%.1f") + " deg about " + poseFrame(r) +
                              " x, y, z): the rotation about it is weakly determined."});
  }
  if (views) {
    std::size_t failed = 0;
    for (const ProfileView& v : *views) failed += !v.fitted;
    if (failed > 0) w.push_back({false, std::to_string(failed) + " profile(s) could not be fitted when redone for this report."});
    // The refit of a scan the calibration saw gives its section radius (the same file, fit and
    // radius: the same bits; an older version's fit within its noise). Beyond 5 standard
    // errors of r (its inliers' rms * sqrt(2 / n)) the file is not the one calibrated on.
    std::vector<std::string> changed;
    for (std::size_t i = 0; i < views->size() && i < r.samples.size(); ++i) {
      const ProfileView& v = (*views)[i];
      const double was = r.samples[i].section_radius;
      if (!v.fitted || !std::isfinite(was) || v.inliers == 0) continue;
      const double se = v.rms * std::sqrt(2.0 / static_cast<double>(v.inliers));
      if (std::abs(v.r - was) > 5 * se + 1e-9 * was)
        changed.push_back(v.scan + " (r " + fmtNum(v.r, "%.3f") + " mm now, " + fmtNum(was, "%.3f") + " mm in the result)");
    }
    if (!changed.empty()) {
      std::string list;
      for (std::size_t k = 0; k < changed.size() && k < 5; ++k) list += (k ? "; " : "") + changed[k];
      if (changed.size() > 5) list += "; and " + std::to_string(changed.size() - 5) + " more";
      w.push_back({true, std::to_string(changed.size()) + " profile(s) refit to another section radius than the result's: "
                         "the scans changed since the calibration, or the dataset is not the one calibrated (" +
                         list + ")."});
    }
  }
  bool vectors = false;
  for (const SampleResult& s : r.samples) vectors |= s.residual_vector.has_value();
  if (!vectors && !r.samples.empty())
    w.push_back({false, "This result has no per-sample residual vectors (written before spherecal 0.1 added them): "
                        "the x, y, z split is not shown. Recalibrate to get it."});
  return w;
}

std::string eulerHtml(const CalibrationResult& r, const Dataset* ds, const Eigen::Matrix3d& R) {
  std::optional<PoseConvention> conv;
  if (ds) conv = ds->convention;
  if (!conv && !r.pose_convention.empty()) {
    try {
      conv = parsePoseConvention(r.pose_convention, "pose_convention");
    } catch (const InvalidInput&) {
    }
  }
  const PoseConvention c = conv.value_or(PoseConvention::Kuka);
  if (c == PoseConvention::Matrix) return "";  // the matrix is shown already
  const std::vector<std::string> cols = rotationColumns(c);
  const std::vector<double> values = rotationToValues(c, R);
  const bool radians = c == PoseConvention::Ur;
  const bool quaternion = c == PoseConvention::Quaternion || c == PoseConvention::QuaternionXyzw;
  std::string text;
  for (std::size_t k = 0; k < cols.size() && k < values.size(); ++k)
    text += (k ? ", " : "") + cols[k] + " = " + fmtNum(values[k], quaternion || radians ? "%.6f" : "%.4f");
  if (!quaternion) text += radians ? " rad" : " deg";
  std::string name = "rotation in the robot's convention (" + toString(c) + ")";
  if (!conv) name = "Euler angles (not recorded: shown as kuka, R = Rz(a) Ry(b) Rx(c))";
  std::string out = row(name, htmlEscape(text));
  if (quaternion) {  // quaternion robots (ABB) also show Euler ZYX on their pendants
    const std::vector<double> zyx = rotationToValues(PoseConvention::Kuka, R);
    out += row("Euler ZYX (R = Rz Ry Rx), deg", fmtNum(zyx[0]) + ", " + fmtNum(zyx[1]) + ", " + fmtNum(zyx[2]));
  }
  return out;
}

std::string summaryHtml(const CalibrationResult& r, const Dataset* ds) {
  const Eigen::Isometry3d rigid = r.transform.rigidPart();
  Eigen::Quaterniond q(rigid.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  std::string h = "<div class=\"grid\"><div><table>\n";
  h += row("setup", htmlEscape(toString(r.setup)) + (r.setup == Setup::EyeToHand ? " (scanner fixed, sphere on the flange)"
                                                                                  : " (scanner on the flange, sphere fixed)"));
  h += row("method", htmlEscape(r.method.empty() ? "unknown" : r.method));
  for (const ModelScore& m : r.models)
    if (m.chosen) h += row("chosen model", htmlEscape(m.name));
  if (r.models.empty() && !r.model.empty()) h += row("model", htmlEscape(r.model) + " (not compared: no leave-one-out)");
  h += row("transform", "scanner &rarr; " + htmlEscape(parentFrame(r)) + " (T_" + (r.setup == Setup::EyeToHand ? "BC" : "EC") + "), mm");
  h += row("translation (mm)", vec3(rigid.translation()));
  if (r.sigma_translation_mm) h += row("σ translation (mm)", vec3(*r.sigma_translation_mm));
  h += row("quaternion (qw, qx, qy, qz)", fmtNum(q.w(), "%.6f") + ", " + fmtNum(q.x(), "%.6f") + ", " + fmtNum(q.y(), "%.6f") +
                                               ", " + fmtNum(q.z(), "%.6f"));
  h += eulerHtml(r, ds, rigid.linear());
  if (r.sigma_rotation_deg) h += row("σ rotation (deg, about " + parentFrame(r) + " x, y, z)", vec3(*r.sigma_rotation_deg, "%.5f"));
  h += row(std::string("sphere centre ") + (r.setup == Setup::EyeToHand ? "p_E" : "p_B") +
               (r.pose_tool.empty() && r.pose_frame.empty() ? std::string() : " in " + sphereCenterFrameName(r)) +
               " (mm)",
           vec3(r.sphere_center) + (r.sphere_center_estimated ? " (estimated)" : " (given)"));
  if (r.sigma_sphere_center_mm && r.sphere_center_estimated)
    h += row("σ sphere centre (mm)", vec3(*r.sigma_sphere_center_mm));
  const auto effective = [&] {
    return fmtNum(*r.sphere_radius_effective) +
           (r.sphere_radius_effective_sigma ? " &plusmn; " + fmtNum(*r.sphere_radius_effective_sigma) : std::string());
  };
  if (r.sphere_radius_estimated && r.sphere_radius) {
    h += row("sphere radius (mm)", (r.sphere_radius_effective ? "estimated R_eff " + effective() + "; " : std::string()) +
                                       "nominal " + fmtNum(*r.sphere_radius) + " (a start, not a certificate)" +
                                       (r.sphere_radius_solved_at ? "; sections placed at " + fmtNum(*r.sphere_radius_solved_at)
                                                                  : std::string()));
  } else if (auto R = sphereRadius(r, ds)) {
    h += row("sphere radius R (mm)", fmtNum(*R) + (r.sphere_radius_effective ? "; as the scanner sees it (rigid+radius) R_eff " +
                                                                                   effective()
                                                                             : std::string()));
  }
  if (r.scanner_scale)
    h += row("scanner scale (s_x, s_z)", fmtNum(r.scanner_scale->x(), "%.6f") + ", " + fmtNum(r.scanner_scale->y(), "%.6f") +
                                             " (rigid+scale, in the matrix)");
  if (r.robot_noise) {
    const RobotNoiseRecord& n = *r.robot_noise;
    h += row("robot noise (mm per axis)",
             fmtNum(n.sigma_mm) + (n.estimated ? " estimated from the residuals (" + std::to_string(n.samples) + " samples, " +
                                                     std::to_string(n.dof) + " degrees of freedom; prior " + fmtNum(n.prior_mm) + ")"
                                               : " as given") +
                 (n.rotation_sigma_deg ? "; orientation " + fmtNum(*n.rotation_sigma_deg, "%.4f") + " deg" : std::string()) +
                 (n.profile_scale != 1 ? "; circle-fit uncertainty x " + fmtNum(n.profile_scale, "%.3g") : std::string()));
  }
  if (r.plausibility) {
    const PlausibilityRecord& t = *r.plausibility;
    h += row("plausibility", std::string(t.passed ? "passed" : "<b>failed</b>") + ": chi-square " + fmtNum(t.chi2, "%.1f") +
                                 (t.dof > 0 ? " against " + fmtNum(t.limit, "%.1f") + " (99.9 %, " + std::to_string(t.dof) + " dof)"
                                            : std::string()) +
                                 " at the largest plausible robot error " + fmtNum(t.bound_mm, "%.3f") + " mm");
  }
  h += row("condition number", fmtNum(r.condition_number, "%.3g"));
  if (r.acquired) h += row("acquired", htmlEscape(*r.acquired));
  h += "</table></div><div>\n<table class=\"matrix\"><caption class=\"note\">matrix (scanner &rarr; " + htmlEscape(parentFrame(r)) +
       ", mm)</caption>\n";
  for (int i = 0; i < 4; ++i) {
    h += "<tr>";
    for (int j = 0; j < 4; ++j) h += "<td>" + fmtNum(r.transform.matrix()(i, j), j == 3 ? "%.4f" : "%.7f") + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n<table><tr><th>residuals (mm)</th><th>count</th><th>rms</th><th>mean</th><th>max</th></tr>\n";
  h += statsRow("calibrate", r.calibrate);
  if (r.verify) h += statsRow("verify", *r.verify);
  if (r.loo_mean || r.loo_max)
    h += "<tr><td>leave-one-out</td><td></td><td></td><td class=\"num\">" + fmtNum(r.loo_mean.value_or(NAN)) +
         "</td><td class=\"num\">" + fmtNum(r.loo_max.value_or(NAN)) + "</td></tr>\n";
  h += "</table>\n</div></div>\n";
  return h;
}

std::string sampleTable(const CalibrationResult& r, std::optional<double> R) {
  std::string h = "<table><tr><th>#</th><th>scan</th><th>role</th><th>status</th><th>r (mm)</th><th>r/R</th>"
                  "<th>residual (mm)</th><th>threshold (mm)</th><th>weight</th><th>reason</th></tr>\n";
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    h += "<tr><td class=\"num\">" + std::to_string(i) + "</td><td class=\"mono\">" + htmlEscape(s.scan) + "</td><td>" +
         htmlEscape(toString(s.role)) + "</td><td>" + htmlEscape(sampleStatus(s, isEvaluation(r))) + "</td><td class=\"num\">" +
         fmtNum(s.section_radius, "%.3f") + "</td><td class=\"num\">" +
         (R && *R > 0 ? fmtNum(s.section_radius / *R, "%.3f") : "\u2013") + "</td><td class=\"num\">" +
         fmtNum(s.residual) + "</td><td class=\"num\">" + (s.threshold ? fmtNum(*s.threshold) : "\u2013") +
         "</td><td class=\"num\">" + fmtNum(s.weight, "%.3g") + "</td><td>" + htmlEscape(s.reason) + "</td></tr>\n";
  }
  return h + "</table>\n";
}

/// The result's residual vector of sample i was computed (calibrate.cpp, observation.cpp) from
/// its centre, the transform, the sphere centre and the sample's robot pose, all of which the
/// result holds except the pose: recomputed with the dataset's pose it is the result's to
/// rounding (the YAML round trip is exact; 1e-9 relative is rounding's bound with a wide
/// margin), and a pose edited since, or another dataset laid out like this one (scans/000.pcd
/// ...), moves it by the pose's change.
void requireSamePose(const CalibrationResult& r, const Dataset& ds, std::size_t i) {
  const SampleResult& s = r.samples[i];
  const DatasetSample& d = ds.samples[i];
  if (!s.residual_vector || !s.residual_vector->allFinite() || !s.center_scanner.allFinite() ||
      !r.transform.matrix().allFinite() || !r.sphere_center.allFinite())
    return;
  const Eigen::Matrix3d rotation = r.transform.rigidPart().linear();
  const Eigen::Vector3d e = residualVectorScanner(r.setup, r.transform, rotation, r.sphere_center, d.T_BE, s.center_scanner);
  const double scale = 1 + s.center_scanner.norm() + d.T_BE.translation().norm() + r.sphere_center.norm() +
                       r.transform.matrix().topRightCorner<3, 1>().norm();
  if ((e - *s.residual_vector).norm() <= 1e-9 * scale) return;
  const std::string row = ds.poses_path.filename().string() + ":" + std::to_string(d.line);
  throw InvalidInput(ds.manifest_path.string() + ": sample " + std::to_string(i) + "'s robot pose (" + row +
                     ") is not the one the result was computed with: its residual vector would be " +
                     formatSignificant(e.norm(), 4) + " mm long, the result's is " +
                     formatSignificant(s.residual_vector->norm(), 4) +
                     " mm: not the dataset it was calibrated (or verified) on, or its poses changed since");
}

}  // namespace

std::string renderCalibrationReport(const CalibrationResult& r, const Dataset* ds, const ReportOptions& options) {
  if (ds) requireMatchingSetup(r, *ds);  // its profiles and centres are drawn with r's transform
  // Profiles and poses are paired with the result's samples by position: another dataset's
  // were drawn beside this result's residuals without a word.
  if (ds) {
    const std::string shown = ds->manifest_path.string();
    if (ds->samples.size() != r.samples.size())
      throw InvalidInput(shown + ": " + std::to_string(ds->samples.size()) + " samples, the calibration's result has " +
                         std::to_string(r.samples.size()) + ": not the dataset it was calibrated (or verified) on");
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      if (ds->samples[i].scan != r.samples[i].scan)
        throw InvalidInput(shown + ": sample " + std::to_string(i) + " is " + quoteInput(ds->samples[i].scan) +
                           ", the result's is " + quoteInput(r.samples[i].scan) +
                           ": not the dataset it was calibrated (or verified) on");
      // Measured centres are named by their row (poses.csv:LINE): the centre itself tells.
      const Eigen::Vector3d& c = r.samples[i].center_scanner;
      if (ds->centres_only && c.allFinite() && (c - ds->samples[i].centre).norm() > 1e-9 * (1 + c.norm()))
        throw InvalidInput(shown + ": sample " + std::to_string(i) + "'s measured centre is not the result's " +
                           "(the dataset holds another measurement): not the dataset it was calibrated (or verified) on");
      requireSamePose(r, *ds, i);
    }
  }
  const std::optional<double> R = sphereRadius(r, ds);
  std::optional<std::vector<ProfileView>> views;
  if (ds && !ds->centres_only) views = profileViews(r, *ds, options.jobs);
  const std::string name = !r.dataset.empty() ? r.dataset : ds ? ds->manifest_path.string() : std::string("calibration");
  HtmlPage page(options.title.empty() ? "Calibration report: " + name : options.title);
  const std::string hint = "<code>" + htmlEscape(options.dataset_hint) + "</code>";

  std::string& b = page.body;
  if (!options.back_link.empty()) b += "<nav><a href=\"" + htmlEscape(options.back_link) + "\">&larr; index</a></nav>\n";
  b += "<h1>" + htmlEscape(page.title) + "</h1>\n";
  b += "<p class=\"sub\">" + htmlEscape(toString(r.setup)) + ", method " + htmlEscape(r.method.empty() ? "unknown" : r.method) +
       ", " + std::to_string(r.samples.size()) + " samples, lengths in mm" +
       (r.tool_version.empty() ? "" : ", spherecal " + htmlEscape(r.tool_version)) + "</p>\n";
  b += "<nav class=\"screen-only\"><a href=\"#summary\">summary</a><a href=\"#residuals\">residuals</a>"
       "<a href=\"#radius\">section radius</a><a href=\"#profiles\">profiles</a><a href=\"#coverage\">pose coverage</a>"
       "<a href=\"#samples\">samples</a></nav>\n";

  b += "<h2 id=\"summary\">Summary</h2>\n";
  const std::vector<Warning> ws = warnings(r, ds, R, views ? &*views : nullptr);
  if (r.status == "failed")
    b += "<p class=\"warn bad\">This calibration was refused: " + htmlEscape(r.failure) +
         ". Do not use its transform.</p>\n";
  if (ws.empty() && r.status != "failed") b += "<p class=\"okline\">No warnings: every check below passed.</p>\n";
  for (const Warning& w : ws) b += std::string("<p class=\"warn") + (w.bad ? " bad" : "") + "\">" + htmlEscape(w.text) + "</p>\n";
  for (const std::string& n : r.notes) b += "<p class=\"note\">Solver: " + htmlEscape(n) + ".</p>\n";
  b += summaryHtml(r, ds);

  b += "<h2 id=\"residuals\">Residuals per sample</h2>\n";
  b += page.plot("plot-residuals", specText(residualSpec(r, R)),
                 "Residual e_i = |predicted - measured sphere centre| (mm) per sample, by status; black ticks: the "
                 "threshold each residual was held against (ticks clipped at the top lie above the range shown). Hover "
                 "a bar for the scan and the reason of a rejection; pale full-height bars: no centre measured.");
  bool vectors = false;
  for (const SampleResult& s : r.samples) vectors |= s.residual_vector.has_value();
  if (vectors)
    b += page.plot("plot-components", specText(componentSpec(r)),
                   "The residual vector split in scanner x (along the laser line), y (across the laser plane) and z "
                   "(depth), mm. A y-dominated error is the signature of sections near the equator (r close to R).");

  b += "<h2 id=\"radius\">Section radius</h2>\n";
  const bool clouds = ds && ds->sensor == SensorKind::Cloud;
  if (clouds)
    b += "<p class=\"note\">3D clouds (sensor: cloud): each scan is a sphere fitted whole, with no section, so there "
         "is no section radius to plot.</p>\n";
  else if (r.centres_only)
    b += "<p class=\"note\">Measured centres (input: centres): the dataset holds no sections, so there is no section "
         "radius to plot.</p>\n";
  else if (R)
    b += page.plot("plot-radius", specText(radiusSpec(r, *R)),
                   "Residual (mm) against the section radius r/R of each sample (crosses at 0: no centre), over the "
                   "paper's best band (yellow, lower half) and RadiusBand's default (blue, upper half); dashed: the "
                   "simulated sphere-centre error (um, right axis) versus r/R from bench/results/fit.md.");
  else
    b += "<p class=\"note\">The sphere radius is not in this result (written before spherecal recorded it): give " +
         hint + " to plot r/R.</p>\n";

  b += "<h2 id=\"profiles\">Profiles</h2>\n";
  if (r.centres_only) {
    b += "<p class=\"note\">Measured centres (input: centres): the dataset holds no scans, so there are no profile "
         "panels; the residuals and the pose coverage above and below are those of the centres.</p>\n";
  } else if (clouds && views && !views->empty()) {
    b += page.plot("plot-profiles", specText(profileSpec(*views, options.thumbnail_points)),
                   "Each 3D cloud seen along the sensor's y axis (x right, z up), within 2.5 sphere radii of the fitted "
                   "sphere's centre in that view (thumbnails subsampled to " +
                       std::to_string(options.thumbnail_points) +
                       " points) with the outline of the sphere fitted at the certified radius (orange): its inliers, "
                       "and as trimmed every point off the sphere (background planes, clutter, mixed pixels). Click a "
                       "thumbnail to enlarge it below (all points up to " +
                       std::to_string(kEnlargedPoints) + ", mm).");
  } else if (views && !views->empty()) {
    b += page.plot("plot-profiles", specText(profileSpec(*views, options.thumbnail_points)),
                   "Each profile in the laser plane (scanner x right, z up; thumbnails subsampled to " +
                       std::to_string(options.thumbnail_points) +
                       " points) with the fitted circle (orange): inliers, outliers (weight 0) and points trimmed before the "
                       "fit. Click a thumbnail to enlarge it below (all points up to " +
                       std::to_string(kEnlargedPoints) + ", mm).");
  } else {
    b += "<p class=\"note\">Per-profile panels need the scans: give " + hint + ".</p>\n";
  }

  b += "<h2 id=\"coverage\">Pose coverage</h2>\n";
  double glyph = 0;
  const AlignedVector<CoveragePoint> cov = coverage(r, ds, &glyph);
  const bool glyphs = ds != nullptr;
  if (!cov.empty()) {
    // Captions are text (HtmlPage::plot escapes them): nothing escaped here.
    const std::string in_frame = r.pose_frame.empty() ? std::string("the robot base frame") : r.pose_frame;
    const std::string what = r.setup == Setup::EyeToHand ? "Sphere centres in " + in_frame : "Scanner positions in " + in_frame;
    const std::string glyph_text =
        glyphs ? std::string("; grey strokes (") + fmtNum(glyph, "%.0f") + " mm): the " +
                     (r.setup == Setup::EyeToHand ? poseTool(r) + " z axis" : "scanner z axis (viewing direction)")
               : " (give " + options.dataset_hint + " to see the orientations)";
    b += "<div class=\"grid\">\n";
    b += page.plot("plot-coverage-xy", specText(projectionSpec(cov, 0, 1, glyphs, poseFrame(r))), what + ", top view (x, y)" + glyph_text + ".");
    b += page.plot("plot-coverage-xz", specText(projectionSpec(cov, 0, 2, glyphs, poseFrame(r))), what + ", front view (x, z), mm.");
    b += page.plot("plot-coverage-yz", specText(projectionSpec(cov, 1, 2, glyphs, poseFrame(r))), what + ", side view (y, z), mm.");
    b += "</div>\n";
    if (ds && ds->samples.size() >= 3)
      b += "<p class=\"note\">" + htmlEscape(capitalised(poseTool(r))) + " orientation spread (RMS about " +
           htmlEscape(poseFrame(r)) + " x, y, z, relative to the mean): " +
           vec3(rotationSpreadDeg(*ds), "%.1f") + " deg.</p>\n";
  } else {
    b += "<p class=\"note\">Eye-in-hand: the positions need the robot poses: give " + hint + ".</p>\n";
  }

  if (!r.models.empty()) {
    b += "<h2 id=\"models\">Model comparison</h2>\n";
    b += page.plot("plot-models", specText(modelSpec(r)),
                   "Leave-one-out prediction error of each candidate model (mm; bar: mean, tick: max); dark: the chosen model.");
  }

  b += "<h2 id=\"samples\">Samples</h2>\n" + sampleTable(r, R);
  b += "<p class=\"note\">Generated by spherecal " + htmlEscape(version()) + " from " + htmlEscape(name) +
       ". Plots drawn by Vega 5 (" + (options.vega_src.empty() ? std::string("inlined); the file needs no network.")
                                   : "from " + htmlEscape(options.vega_src) + " in this folder); the folder needs no network.") +
       "</p>\n";
  page.vega_src = options.vega_src;
  return page.render(options.vega_dir.empty() ? defaultVegaDir() : options.vega_dir);
}

void writeCalibrationReport(const CalibrationResult& result, const Dataset* dataset, const std::filesystem::path& path,
                            const ReportOptions& options) {
  writeFileAtomic(path, renderCalibrationReport(result, dataset, options));
}

}  // namespace spherecal
