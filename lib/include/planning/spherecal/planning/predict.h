// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Predicted accuracy of a pose set before any scan exists (docs/planning.md): the
/// sphere centre each pose puts in the scanner frame, its covariance from the circle fit's
/// propagation, and the covariance of the rigid solve (rotation, translation, sphere centre)
/// from the Jacobian of formats.md's model.
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/planning/cell.h"

namespace spherecal {

/// One pose as the cell's nominal geometry sees it.
struct PoseGeometry {
  Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();
  Eigen::Vector3d center_scanner = Eigen::Vector3d::Zero();  ///< predicted c_i (frame C)
  double section_radius = 0;   ///< sqrt(R^2 - y^2), 0 when the plane misses the sphere
  bool plane_hits = false;     ///< |y| < R
  bool in_view = false;        ///< the lit arc (apex and both ends) inside the field of view
  double view_margin = 0;      ///< smallest distance of those points inside the field, mm
  double incidence_deg = 0;    ///< see CellDescription::facing
  double tilt_deg[3] = {0, 0, 0};  ///< about the reference flange axes
  bool in_reach = false;
  int arc_points = 0;          ///< predicted points on the lit arc that the receiver sees
  /// Receiver visibility (scanner.receiver): the fraction of the lit arc's pixels (in view,
  /// not grazing) the receiver sees; 1 without a receiver (not checked).
  double visible_fraction = 1;
  bool shadowed = false;       ///< visible_fraction < scanner.min_visible: the triangulation shadow
  Eigen::Matrix3d center_covariance = Eigen::Matrix3d::Zero();  ///< of c_i, mm^2
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Geometry of `T_BE` under the cell's nominal transform and sphere centre.
PoseGeometry poseGeometry(const CellDescription& cell, const Eigen::Isometry3d& T_BE);
/// True when the pose is usable for planning: in view with the nominal margin (0.5 mm + the root sum
/// of squares of nominal_translation_mm and nominal_rotation_deg x |c_i|), section radius in the band for
/// any centre within that margin across the laser plane, the receiver seeing at least
/// scanner.min_visible of the lit arc with the centre that margin toward it across the plane,
/// incidence, tilt and reach within limits.
bool poseFeasible(const CellDescription& cell, const PoseGeometry& g);

/// The fraction of the lit arc of the section through a sphere centred at `c` (frame C) that
/// the cell's receiver sees: pixels in view and not grazing (cos i >= 0.25), a pixel seen
/// when the surface there faces the receiver. 1 without a receiver; 0 when the plane misses.
double visibleArcFraction(const CellDescription& cell, const Eigen::Vector3d& c);
/// For a centre in the receiver's shadow: the largest distance |y| from the laser plane, on
/// the same side and at the same x and z, at which the receiver sees scanner.min_visible of
/// the arc (0 when none does, |c.y| when not shadowed). The fix `check` names.
double shadowFreeOffset(const CellDescription& cell, const Eigen::Vector3d& c);

/// The model residual of formats.md written as r = R c + t - A p - b (methods-solve.md),
/// and its Jacobian with respect to (left rotation vector about the parent frame's axes,
/// translation, sphere centre): the parametrisation of HandEyeSolution::covariance.
Eigen::Vector3d modelResidual(Setup setup, const Eigen::Isometry3d& T, const Eigen::Vector3d& p,
                              const Eigen::Vector3d& c, const Eigen::Isometry3d& T_BE);
Eigen::Matrix<double, 3, 9> modelJacobian(Setup setup, const Eigen::Isometry3d& T,
                                          const Eigen::Vector3d& p, const Eigen::Vector3d& c,
                                          const Eigen::Isometry3d& T_BE);

/// One pose's terms of the solver's normal equations at the nominal solution (9 x 9, order
/// rotation, translation, centre): a = J^T W J and b = J^T W S W J, W the solver's weight
/// (centre covariance + solver robot_sigma^2, inverted), S the predicted noise (centre
/// covariance + the robot's repeatability, position and rotation). Sums over the poses give
/// the sandwich covariance A^-1 B A^-1 of the estimate.
struct PoseInformation {
  Eigen::Matrix<double, 9, 9> a = Eigen::Matrix<double, 9, 9>::Zero(), b = Eigen::Matrix<double, 9, 9>::Zero();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};
PoseInformation poseInformation(const CellDescription& cell, const PoseGeometry& pose);

/// sum_k G_k^T G_k / K over the working-volume points, G_k = d(point error)/d(rotation,
/// translation): trace(M cov_66) is the predicted mean squared working-volume error.
Eigen::Matrix<double, 6, 6> workingVolumeMetric(const CellDescription& cell);

struct AccuracyPrediction {
  /// Covariance of the solver's estimate (rotation vector rad, translation mm, centre mm),
  /// the sandwich A^-1 B A^-1 with the solver's weights (centre covariance + solver
  /// robot_sigma^2) and the predicted noise (centre covariance + robot repeatability);
  /// the centre block is zero when the centre is given.
  Eigen::Matrix<double, 9, 9> covariance = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Vector3d sigma_rotation_deg = Eigen::Vector3d::Zero();  ///< about the parent axes
  Eigen::Vector3d sigma_rotation_scanner_deg = Eigen::Vector3d::Zero();  ///< about C's axes
  Eigen::Vector3d sigma_translation_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_sphere_center_mm = Eigen::Vector3d::Zero();
  /// RMS over the working volume (the field of view's laser-plane grid) of the predicted
  /// error of a scanner point mapped into the parent frame, mm.
  double working_volume_rms_mm = 0;
  double condition_number = 0;  ///< of the Jacobi-scaled information matrix
  bool valid = false;           ///< false: singular (some direction not determined at all)
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Predict the solve from the poses `poses` (only those whose geometry hits the sphere and
/// lies in view are counted). `estimate_center` as the manifest would say.
AccuracyPrediction predictAccuracy(const CellDescription& cell,
                                   const AlignedVector<PoseGeometry>& poses, bool estimate_center);

/// Working-volume points (frame C, laser plane): a 5 x 5 grid over the field of view.
AlignedVector<Eigen::Vector3d> workingVolumePoints(const CellDescription& cell);
/// RMS over those points of |T_a x - T_b x|, mm: the true calibration error of an estimate.
double workingVolumeError(const CellDescription& cell, const Eigen::Isometry3d& T_a,
                          const Eigen::Isometry3d& T_b);

}  // namespace spherecal
