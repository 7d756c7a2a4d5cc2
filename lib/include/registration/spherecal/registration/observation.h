// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One sample as the hand-eye solver sees it (a sphere centre with its covariance, the
/// robot pose, the side), and one sample judged by a calibration (its residual e_i of
/// formats.md). Shared by the calibration pipeline, `verify` and `fit`.
#include <string>

#include <Eigen/Geometry>

#include "spherecal/geometry/section.h"
#include "spherecal/registration/hand_eye.h"

namespace spherecal {

/// The observation of one section (Liu 2021 eq. 3): `section` is sectionToSphereCenter of
/// `fit` for side +1 (its covariance is of (x, d, z); the solver applies `side`, which may
/// be kSideAuto), `sphere_radius` the R that gave d.
HandEyeObservation makeObservation(const CircleFit& fit, const SectionCenter& section, double sphere_radius,
                                   const Eigen::Isometry3d& T_BE, Side side);

/// The observation of a sphere centre measured directly in the sensor frame (a sphere fitted
/// to a 3D cloud, or a centre the sensor's software reports): `centre` (mm) with its 3x3
/// `covariance` (mm^2) at pose `T_BE`. No section: r = sigma_r = sphere_radius = 0 (model
/// rigid+radius is unavailable) and a zero bow_response. The side is the sign of the centre's
/// y, d = |y| and the covariance is stored for (x, d, z), so that centerWithSide(obs, obs.side)
/// and covarianceWithSide(obs, obs.side) give `centre` and `covariance` back exactly.
HandEyeObservation makeCentreObservation(const Eigen::Vector3d& centre, const Eigen::Matrix3d& covariance,
                                         const Eigen::Isometry3d& T_BE);

/// HandEyeObservation::bow_response of a circle fitted to `points` (x, z): the linear response
/// (dx_c, dz_c, dr) of the fit to radial offsets x_j^2 of its points, unweighted least squares
/// over the unit radial directions. A bowed laser sheet lifts a hit at x by kappa x^2 out of
/// the plane the head reports (SimScanner::bow), and a hit lifted by dy lies dy C_y / r
/// farther from the section's axis, so a bow kappa moves the measured centre by
/// kappa (C_y / r f_x, -f_r, C_y / r f_z) whatever the side. Zero for fewer than 3 points.
Eigen::Vector3d bowResponse(const Circle& circle, const std::vector<Eigen::Vector2d>& points);

/// Why the solver cannot use `obs` (its centre or covariance is not finite and positive
/// semi-definite: a fit of garbage that happened to parse), or empty.
std::string observationDefect(const HandEyeObservation& obs);

/// The centre in the scanner frame for a decided `side` (Plus or Minus): (x, sign(side) d, z).
/// \throws std::logic_error for Side::Auto (decide the side first, e.g. evaluateObservation).
Eigen::Vector3d centerWithSide(const HandEyeObservation& obs, Side side);
/// The covariance of centerWithSide(obs, side): obs.covariance is of (x, d, z), and y = -d
/// flips the sign of y's row and column for Side::Minus. \throws std::logic_error for Auto.
Eigen::Matrix3d covarianceWithSide(const HandEyeObservation& obs, Side side);

/// One observation judged by a calibration (matrix, sphere centre p).
struct ObservationEvaluation {
  Side side = Side::Plus;            ///< obs.side, or for kSideAuto the smaller residual's
  Eigen::Vector3d center_scanner;    ///< centerWithSide(obs, side)
  double residual = 0;               ///< e_i of formats.md, mm
  Eigen::Vector3d residual_vector;   ///< e_i as a vector in the scanner frame (see below)
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The residual e_i as a vector, rotated into the scanner frame (`rotation`, that of
/// transform.rigidPart(), undone) so that a plot can split it into scanner x, y, z.
Eigen::Vector3d residualVectorScanner(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                                      const Eigen::Vector3d& p, const Eigen::Isometry3d& T_BE,
                                      const Eigen::Vector3d& center);

/// Evaluate `obs` under (transform, p); `rotation` is the rotation of transform.rigidPart()
/// (the nearest rotation, for every kind).
ObservationEvaluation evaluateObservation(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                                          const Eigen::Vector3d& p, const HandEyeObservation& obs);

}  // namespace spherecal
