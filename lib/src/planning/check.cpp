// SPDX-License-Identifier: BSD-3-Clause
// `spherecal check` (docs/planning.md, "What check reports").
#include "spherecal/planning/check.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/pose_spread.h"
#include "spherecal/text.h"

namespace spherecal {
namespace {


const char* kAxis[3] = {"x", "y", "z"};

double median3(const Eigen::Vector3d& v) { return median({v[0], v[1], v[2]}); }

/// Index of the axis whose sigma exceeds ratio x the median of the three, or -1.
int weakAxis(const Eigen::Vector3d& sigma, double ratio) {
  Eigen::Index k;
  const double mx = sigma.maxCoeff(&k);
  const double med = median3(sigma);
  return med > 0 && mx > ratio * med ? static_cast<int>(k) : -1;
}

std::string others(int k) { return std::string(kAxis[(k + 1) % 3]) + " and " + kAxis[(k + 2) % 3]; }

void add(PoseSetCheck& out, CheckVerdict severity, std::string message) {
  out.findings.push_back({severity, std::move(message)});
  if (severity == CheckVerdict::Degenerate) out.verdict = CheckVerdict::Degenerate;
  else if (out.verdict == CheckVerdict::Good) out.verdict = CheckVerdict::Weak;
}

/// The shadow finding of one pose: what the receiver sees and the fix (the centre on the
/// other side of the laser plane, or nearer it), each checked with the visibility model.
std::string shadowMessage(const CellDescription& cell, const std::string& who, const PoseGeometry& g) {
  const Eigen::Vector3d& c = g.center_scanner;
  const Eigen::Vector3d& q = *cell.scanner.receiver;
  const bool receiver_side = (c.y() >= 0) == (q.y() >= 0);
  const Eigen::Vector3d mirrored(c.x(), -c.y(), c.z());
  const bool other_side_ok = visibleArcFraction(cell, mirrored) >= cell.scanner.min_visible;
  const double nearer = shadowFreeOffset(cell, c);
  const std::string y_text = "y " + formatSignificant(c.y(), 3) + " mm";
  std::string fix;
  if (other_side_ok) fix = std::string("put the sphere centre on the other side of the laser plane (scanner y ") +
                           (c.y() >= 0 ? "< 0" : "> 0") + ")";
  if (nearer > 0) fix += (fix.empty() ? "bring the sphere centre within " : ", or within ") + formatSignificant(nearer, 3) + " mm of it";
  fix = fix.empty() ? std::string("move the sphere elsewhere in the field of view")
                    : fix + " (tilt or move the flange to shift it there)";
  return who + ": in the receiver's shadow: the receiver sees " + formatSignificant(100 * g.visible_fraction, 3) +
         " % of the lit arc, " + formatSignificant(100 * cell.scanner.min_visible, 3) + " % needed (sphere centre " + y_text +
         (receiver_side ? ", on the receiver's side of the laser plane" : "") + "): " + fix;
}

/// One finding per pose that repeats an earlier one within 0.01 mm and 0.001 deg: a repeat
/// capture, no geometry. The same words with and without a cell.
std::vector<std::string> repeatedPoses(const AlignedVector<Eigen::Isometry3d>& poses, const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < poses.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) {
      const Eigen::AngleAxisd d(poses[i].linear() * poses[j].linear().transpose());
      if ((poses[i].translation() - poses[j].translation()).norm() <= 0.01 && d.angle() * 180 / kPi <= 0.001) {
        out.push_back(names[i] + " repeats the pose of " + names[j] +
                      ": it adds a repeat capture, no geometry (move it elsewhere)");
        break;
      }
    }
  return out;
}

PoseSetCheck run(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                 const std::vector<std::string>& names, bool estimate_center, const CheckOptions& options) {
  PoseSetCheck out;
  out.estimate_center = estimate_center;
  out.scans = names;
  out.visibility_checked = cell.scanner.receiver.has_value();
  const double R = cell.sphere_radius;
  AlignedVector<HandEyeObservation> obs;
  AlignedVector<PoseGeometry> usable;
  double r_min = R, r_max = 0;
  bool quarter[4] = {false, false, false, false};
  int outside_band = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PoseGeometry g = poseGeometry(cell, poses[i]);
    out.poses.push_back(g);
    const std::string who = names[i].rfind("pose ", 0) == 0 ? names[i]
                                                            : "pose " + std::to_string(i + 1) + " (" + names[i] + ")";
    if (!g.plane_hits) {
      add(out, CheckVerdict::Weak, who + ": sphere out of view: the laser plane passes " +
                                       formatSignificant(std::abs(g.center_scanner.y()) - R, 3) +
                                       " mm beyond the sphere; move it toward the scanner's y = 0 plane");
      continue;
    }
    if (g.shadowed && g.view_margin >= 0) {
      add(out, CheckVerdict::Weak, shadowMessage(cell, who, g));
      ++out.shadowed;
      if (!g.in_view) continue;  // too few points seen to fit: out of the prediction
    }
    if (!g.in_view) {
      add(out, CheckVerdict::Weak, who + ": sphere out of view: the lit arc is " + formatSignificant(-g.view_margin, 3) +
                                       " mm outside the scanner's field of view (centre x " +
                                       formatSignificant(g.center_scanner.x(), 3) + ", z " + formatSignificant(g.center_scanner.z(), 3) +
                                       " mm); move it into the measuring range");
      continue;
    }
    usable.push_back(g);
    const double r = g.section_radius;
    r_min = std::min(r_min, r);
    r_max = std::max(r_max, r);
    const double u = (r / R - cell.band_min) / (cell.band_max - cell.band_min);
    if (u < 0 || u > 1) ++outside_band;
    else quarter[std::min(3, static_cast<int>(u * 4))] = true;
    HandEyeObservation o;
    o.x = g.center_scanner.x();
    o.z = g.center_scanner.z();
    o.d = std::abs(g.center_scanner.y());
    o.side = g.center_scanner.y() >= 0 ? Side::Plus : Side::Minus;
    const Eigen::Vector3d flip(1, sign(o.side), 1);
    o.covariance = flip.asDiagonal() * g.center_covariance * flip.asDiagonal();
    o.T_BE = g.T_BE;
    obs.push_back(o);
  }
  out.usable = static_cast<int>(usable.size());
  out.section_min = usable.empty() ? 0 : r_min;
  out.section_max = usable.empty() ? 0 : r_max;
  out.band_quarters = quarter[0] + quarter[1] + quarter[2] + quarter[3];
  for (const std::string& r : repeatedPoses(poses, names)) add(out, CheckVerdict::Weak, r);

  // The solver's own refusals, in its words (calibrate prints the same).
  HandEyeOptions he;
  he.setup = cell.setup;
  he.leave_one_out = false;
  he.robot_sigma = cell.solver_robot_sigma;
  if (!estimate_center) he.sphere_center = cell.sphere_center;
  try {
    solveHandEye(obs, he);
  } catch (const DegenerateData& e) {
    add(out, CheckVerdict::Degenerate, e.what());
  }
  out.prediction = predictAccuracy(cell, usable, estimate_center);
  const AccuracyPrediction& p = out.prediction;
  if (out.verdict != CheckVerdict::Degenerate && !p.valid)
    add(out, CheckVerdict::Degenerate,
        "the poses do not determine the transform (condition number " + formatSignificant(p.condition_number, 3) + ")");

  if (p.valid) {
    const int kr = weakAxis(p.sigma_rotation_scanner_deg, options.max_axis_ratio);
    if (kr >= 0)
      add(out, CheckVerdict::Weak,
          std::string("rotation about the scanner's ") + kAxis[kr] + " axis is weakly determined (sigma " +
              formatSignificant(p.sigma_rotation_scanner_deg[kr], 3) + " deg, " + formatSignificant(median3(p.sigma_rotation_scanner_deg), 3) +
              " deg about the others): add poses tilted about " + kAxis[kr] +
              " by 20 deg or more, with the sphere centres spread across the scanner's " + others(kr));
    const std::string parent = cell.setup == Setup::EyeToHand ? "base" : "flange";
    const int kt = weakAxis(p.sigma_translation_mm, options.max_axis_ratio);
    if (kt >= 0)
      add(out, CheckVerdict::Weak,
          "translation along the " + parent + "'s " + kAxis[kt] + " axis is weakly determined (sigma " +
              formatSignificant(p.sigma_translation_mm[kt], 3) + " mm, " + formatSignificant(median3(p.sigma_translation_mm), 3) +
              " mm along the others): add poses tilted about the " + parent + "'s " + others(kt) +
              " axes by 20 deg or more");
    if (estimate_center) {
      const std::string frame = cell.setup == Setup::EyeToHand ? "flange" : "base";
      const int kp = weakAxis(p.sigma_sphere_center_mm, options.max_axis_ratio);
      if (kp >= 0)
        add(out, CheckVerdict::Weak,
            "sphere centre along the " + frame + "'s " + kAxis[kp] + " axis is weakly determined (sigma " +
                formatSignificant(p.sigma_sphere_center_mm[kp], 3) + " mm): add poses tilted about the " + frame + "'s " +
                others(kp) + " axes by 20 deg or more");
    }
    if (p.working_volume_rms_mm > options.max_error_mm)
      add(out, CheckVerdict::Weak,
          "predicted error at the working volume " + formatSignificant(p.working_volume_rms_mm, 3) + " mm exceeds " +
              formatSignificant(options.max_error_mm, 3) + " mm: add poses (spread the tilts and section radii)");
  }
  if (!usable.empty() && r_min / R > 0.95)
    add(out, CheckVerdict::Weak,
        "sections all near the equator (radii " + formatSignificant(r_min, 3) + "-" + formatSignificant(r_max, 3) + " mm of R = " + formatSignificant(R, 3) +
            " mm): the centre's offset from the laser plane is poorly known; add poses with the laser plane " +
            formatSignificant(0.3 * R, 3) + "-" + formatSignificant(0.8 * R, 3) + " mm from the sphere centre");
  else if (!usable.empty() && out.band_quarters < options.min_band_quarters)
    add(out, CheckVerdict::Weak,
        "section radii cover " + formatSignificant(r_min, 3) + "-" + formatSignificant(r_max, 3) + " mm, " + std::to_string(out.band_quarters) +
            " of the 4 quarters of the band " + formatSignificant(cell.band_min * R, 3) + "-" + formatSignificant(cell.band_max * R, 3) +
            " mm: add poses with sections across the band");
  std::stable_sort(out.findings.begin(), out.findings.end(), [](const CheckFinding& a, const CheckFinding& b) {
    return static_cast<int>(a.severity) > static_cast<int>(b.severity);
  });
  return out;
}

/// The calibrate samples' poses and scan names, in manifest order.
void calibratePoses(const Dataset& dataset, AlignedVector<Eigen::Isometry3d>& poses, std::vector<std::string>& names) {
  for (const DatasetSample& s : dataset.samples) {
    if (s.role != Role::Calibrate) continue;
    poses.push_back(s.T_BE);
    names.push_back(s.scan);
  }
}

}  // namespace

PoseSetCheck checkPoseSet(const CellDescription& cell_in, const Dataset& dataset, const CheckOptions& options) {
  if (dataset.setup != cell_in.setup)
    throw InvalidInput(dataset.manifest_path.string() + ": setup " + toString(dataset.setup) +
                       " differs from the cell's " + toString(cell_in.setup));
  CellDescription cell = cell_in;
  cell.sphere_radius = dataset.sphere_radius;
  if (dataset.sphere_center) cell.sphere_center = *dataset.sphere_center;
  AlignedVector<Eigen::Isometry3d> poses;
  std::vector<std::string> names;
  calibratePoses(dataset, poses, names);
  return run(cell, poses, names, !dataset.sphere_center.has_value(), options);
}

PoseSetCheck checkPoseSet(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                          bool estimate_center, const CheckOptions& options) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < poses.size(); ++i) names.push_back("pose " + std::to_string(i + 1));
  return run(cell, poses, names, estimate_center, options);
}

PoseOnlyCheck checkPosesAlone(const Dataset& dataset, const CheckOptions& options) {
  PoseOnlyCheck out;
  out.estimate_center = !dataset.sphere_center.has_value();
  AlignedVector<Eigen::Isometry3d> poses;
  std::vector<std::string> names;
  calibratePoses(dataset, poses, names);
  out.poses = static_cast<int>(poses.size());
  const auto add = [&](CheckVerdict v, const std::string& message) {
    out.findings.push_back({v, message});
    if (static_cast<int>(v) > static_cast<int>(out.verdict)) out.verdict = v;
  };
  if (poses.size() > kMaxHandEyeObservations)
    throw InvalidInput(dataset.manifest_path.string() + ": " + std::to_string(poses.size()) + " calibrate poses, at most " +
                       std::to_string(kMaxHandEyeObservations) + " (the solve's limit, registration/hand_eye.h)");
  const int need = minHandEyeObservations(out.estimate_center);  // the solve's minimum
  if (out.poses < need)
    add(CheckVerdict::Degenerate, std::to_string(out.poses) + " calibrate poses, need at least " + std::to_string(need) +
                                      (out.estimate_center ? " (sphere centre estimated: 9 unknowns; the closed-form start solves 15)"
                                                           : " (sphere centre given: 6 unknowns)"));
  if (!poses.empty()) {
    const RotationSpread rs = rotationSpread(poses, dataset.setup);
    out.rotation_spread_deg = rs.spread_deg;
    out.rotation_axes = rs.axes;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Isometry3d& T : poses) mean += T.translation() / static_cast<double>(poses.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Isometry3d& T : poses)
      cov += (T.translation() - mean) * (T.translation() - mean).transpose() / static_cast<double>(poses.size());
    out.position_spread_mm =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues().cwiseMax(0.0).cwiseSqrt();
    const std::string frame = rotationAxesFrame(dataset);
    const double min_spread = HandEyeOptions{}.min_rotation_spread_deg;
    const Eigen::Vector3d a = rs.axes.col(0);
    const std::string axis = "[" + formatSignificant(a.x(), 3) + ", " + formatSignificant(a.y(), 3) + ", " + formatSignificant(a.z(), 3) + "]";
    if (out.estimate_center && out.poses >= 2) {
      const std::string degenerate = rotationDegeneracy(rs, min_spread, frame);  // the solve's words
      if (!degenerate.empty())
        add(CheckVerdict::Degenerate, degenerate);
      else if (rs.spread_deg(0) * options.max_axis_ratio < rs.spread_deg(2))
        // spread_deg(k): the RMS rotation about the axes perpendicular to principal axis k (a
        // rotation about a moves nothing along a), so the smallest is that of the axis the
        // rotations are mostly about.
        add(CheckVerdict::Weak, "the rotations are mostly about " + axis + " (" + frame + " frame): about the axes "
                                    "perpendicular to it they spread " + formatSignificant(rs.spread_deg(0), 3) +
                                    " deg, against " + formatSignificant(rs.spread_deg(2), 3) +
                                    " deg for the best axis, so the sphere centre along it is weakly determined; "
                                    "add poses tilted about axes perpendicular to it");
    }
    for (const std::string& r : repeatedPoses(poses, names)) add(CheckVerdict::Weak, r);
  }
  std::stable_sort(out.findings.begin(), out.findings.end(), [](const CheckFinding& x, const CheckFinding& y) {
    return static_cast<int>(x.severity) > static_cast<int>(y.severity);
  });
  return out;
}

}  // namespace spherecal
