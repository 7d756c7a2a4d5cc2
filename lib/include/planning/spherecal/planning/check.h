// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file `spherecal check`: how good a pose set will be, before or after scanning
/// (docs/planning.md, "What check reports").
///
/// \code
///   spherecal::CellDescription cell = spherecal::loadCell("cell.yaml");
///   spherecal::Dataset ds = spherecal::loadDataset("dataset.yaml");
///   spherecal::PoseSetCheck c = spherecal::checkPoseSet(cell, ds, {});
///   if (c.verdict != spherecal::CheckVerdict::Good) for (auto& f : c.findings) ...
/// \endcode
#include <string>
#include <vector>

#include "spherecal/io/dataset.h"
#include "spherecal/planning/predict.h"

namespace spherecal {

enum class CheckVerdict { Good, Weak, Degenerate };

struct CheckOptions {
  /// Weak when the predicted working-volume RMS error exceeds this, mm.
  double max_error_mm = 0.05;
  /// Weak when one axis's rotation (or translation / centre) sigma exceeds this many times
  /// the median of the three (that axis is the weak direction).
  double max_axis_ratio = 4.0;
  /// Weak when fewer than this many of the four quarters of the radius band hold a section
  /// (2: all sections in one quarter). The prediction weighs the coverage in any case; the
  /// planner itself keeps away from band edges a nominal transform's error could cross.
  int min_band_quarters = 2;
};

struct CheckFinding {
  CheckVerdict severity = CheckVerdict::Weak;
  std::string message;  ///< one line, plain words, with the remedy
};

struct PoseSetCheck {
  CheckVerdict verdict = CheckVerdict::Good;
  std::vector<CheckFinding> findings;       ///< weak and degenerate findings, worst first
  AlignedVector<PoseGeometry> poses;        ///< per calibrate sample, in manifest order
  std::vector<std::string> scans;           ///< their scan names
  AccuracyPrediction prediction;            ///< valid unless degenerate
  int usable = 0;                           ///< in view, section in the sphere
  /// The cell gives a receiver (scanner.receiver): poses in its shadow are findings. False:
  /// receiver visibility was not checked.
  bool visibility_checked = false;
  int shadowed = 0;                         ///< poses in the receiver's shadow
  bool estimate_center = true;
  /// Section radius coverage: [min, max] of the usable sections, mm, and band quarters hit.
  double section_min = 0, section_max = 0;
  int band_quarters = 0;
};

/// Judge the calibrate samples of `dataset` (poses only; no scan is read) with the cell's
/// nominal transform, field of view and noise. Degenerate sets get the words solveHandEye
/// (and so `calibrate`) uses. Never throws for a degenerate set: the verdict says it.
PoseSetCheck checkPoseSet(const CellDescription& cell, const Dataset& dataset,
                          const CheckOptions& options);
/// Same for poses given directly (all calibrate; names "pose 1".."pose n").
PoseSetCheck checkPoseSet(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                          bool estimate_center, const CheckOptions& options);

/// What the poses alone determine, with no cell (`spherecal check MANIFEST` without --cell):
/// how the rotations spread about each axis (what separates the sphere centre
/// from the translation), how the flange positions spread, repeated poses, and the
/// degenerate patterns calibrate refuses. What a cell would add (the sphere in view, section
/// radii, receiver visibility, predicted accuracy in mm) is not judged.
struct PoseOnlyCheck {
  CheckVerdict verdict = CheckVerdict::Good;
  std::vector<CheckFinding> findings;  ///< worst first
  int poses = 0;                       ///< calibrate poses
  bool estimate_center = true;
  /// rotationSpread of the calibrate poses: RMS spread about the principal axes (ascending,
  /// deg) and the axes (columns; flange frame eye-to-hand, base eye-in-hand).
  Eigen::Vector3d rotation_spread_deg = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_axes = Eigen::Matrix3d::Identity();
  /// Principal standard deviations of the flange positions, ascending, mm.
  Eigen::Vector3d position_spread_mm = Eigen::Vector3d::Zero();
};

/// Judge the calibrate poses of `dataset` alone. Degenerate: fewer poses than the unknowns
/// need, or rotations calibrate refuses (HandEyeOptions::min_rotation_spread_deg, the same
/// words). Weak: a rotation axis spread less than 1 / options.max_axis_ratio of the best axis
/// (the sphere centre along it is that many times worse determined, the same ratio rule as
/// the cell check's sigmas), or a pose repeated (within 0.01 mm and 0.001 deg of another).
PoseOnlyCheck checkPosesAlone(const Dataset& dataset, const CheckOptions& options);

}  // namespace spherecal
