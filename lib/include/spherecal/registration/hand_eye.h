// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Hand-eye solve from sphere centres (Liu 2021 eq. 1-2, 9-13) for both setups.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/types.h"

namespace spherecal {

/// One sample for the solver: a measured section and the robot pose.
struct HandEyeObservation {
  double x = 0, z = 0;   ///< circle centre in the laser plane (scanner x, z), mm
  double d = 0;          ///< |y| of the sphere centre, sqrt(R^2 - r^2) >= 0, mm
  /// Covariance of (x, d, z) (i.e. of the centre with side +1). The y part grows as r -> R.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 1e-4;
  Side side = +1;        ///< +1, -1, or kSideAuto (solver chooses)
  Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

enum class HandEyeMethod {
  PaperBaseline,  ///< affine 3x4 least squares (eq. 9-10)
  Paper,          ///< affine 3x4 with the reweighting of eq. 11-13
  Best,           ///< rigid, covariance-weighted, robust, joint sphere centre
};
HandEyeMethod parseHandEyeMethod(const std::string& name);  ///< throws InvalidInput
std::string toString(HandEyeMethod method);

struct HandEyeOptions {
  Setup setup = Setup::EyeToHand;
  HandEyeMethod method = HandEyeMethod::Best;
  std::optional<Eigen::Vector3d> sphere_center;  ///< p_E / p_B when known; else estimated
  bool leave_one_out = true;                     ///< compute the LOO error
};

struct HandEyeSolution {
  /// Scanner into base (eye-to-hand) or flange (eye-in-hand); affine for paper methods.
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();
  bool sphere_center_estimated = false;
  std::vector<Side> sides;          ///< sign chosen per observation
  std::vector<double> weights;      ///< final weight per observation (0 = rejected)
  std::vector<double> residuals;    ///< e_i per observation, mm
  std::vector<std::string> reasons; ///< non-empty where weight == 0
  double condition_number = 0;
  std::optional<double> loo_mean, loo_max;
  std::optional<Eigen::Vector3d> sigma_translation_mm, sigma_rotation_deg, sigma_sphere_center_mm;
  int iterations = 0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Solve. \throws DegenerateData (too few samples, rotations about one axis only or all
/// equal when the sphere centre is unknown, nearly collinear positions), InvalidInput.
HandEyeSolution solveHandEye(const AlignedVector<HandEyeObservation>& observations,
                             const HandEyeOptions& options);

/// e_i of formats.md for a given matrix/sphere centre; side from obs.side, and for
/// kSideAuto the smaller residual of the two signs.
double handEyeResidual(Setup setup, const Eigen::Matrix4d& matrix,
                       const Eigen::Vector3d& sphere_center, const HandEyeObservation& obs);

}  // namespace spherecal
