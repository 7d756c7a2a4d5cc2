// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file How the robot rotations of a pose set spread: what separates the sphere centre from
/// the translation (the solve's observability check, and `spherecal check` without a cell).
#include <string>

#include <Eigen/Geometry>

#include "spherecal/types.h"

namespace spherecal {

/// RMS spread of the rotations about their principal axes, ascending (deg; the eigenvalues
/// of mean (A_i - mean A)^T (A_i - mean A), whose square roots are the RMS rotation spread in
/// rad times sqrt 2), and those axes as columns.
struct RotationSpread {
  Eigen::Vector3d spread_deg = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
};

/// `A`: the rotation that carries the sphere centre unknown into the solve's frame per pose:
/// R_i (eye-to-hand, axes in the flange frame) or R_i^T (eye-in-hand, axes in the base).
RotationSpread rotationSpread(const AlignedVector<Eigen::Matrix3d>& A);

/// The same from robot poses (flange in base) and the setup.
RotationSpread rotationSpread(const AlignedVector<Eigen::Isometry3d>& T_BE, Setup setup);

/// Why rotations spread as `rs` cannot separate an unknown sphere centre from the translation,
/// in the words the solve and `spherecal check` both print: all equal, or all about one axis
/// (given in `frame`), each below `min_spread_deg`; empty when they can.
std::string rotationDegeneracy(const RotationSpread& rs, double min_spread_deg, const std::string& frame);

}  // namespace spherecal
