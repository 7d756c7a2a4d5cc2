// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Robot pose conventions of formats.md ("Poses (CSV)"), rotation part only.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace spherecal {

enum class PoseConvention {
  Quaternion,      ///< qw,qx,qy,qz (alias abb)
  QuaternionXyzw,  ///< qx,qy,qz,qw
  Kuka,            ///< a,b,c degrees, R = Rz(a) Ry(b) Rx(c)
  Fanuc,           ///< w,p,r degrees, R = Rz(r) Ry(p) Rx(w) (alias yaskawa)
  Staubli,         ///< rx,ry,rz degrees, R = Rx(rx) Ry(ry) Rz(rz)
  Ur,              ///< rx,ry,rz rotation vector, radians
  Matrix,          ///< r11..r33 row-major
};

/// Accepts the spec's names and aliases ("abb", "yaskawa"); throws InvalidInput naming `what`.
PoseConvention parsePoseConvention(const std::string& name, const std::string& what);
/// The canonical spec name ("quaternion", "quaternion-xyzw", "kuka", ...).
std::string toString(PoseConvention convention);
/// All canonical names, for --help texts and tests.
std::vector<PoseConvention> allPoseConventions();
/// The CSV rotation columns of a convention, in the spec's order.
std::vector<std::string> rotationColumns(PoseConvention convention);

/// Rotation from the convention's column values (same order as rotationColumns).
/// Quaternions are renormalised; a norm off by more than 1e-3, a matrix not orthonormal
/// within 1e-6 (or with det -1) or a non-finite value throws InvalidInput whose message
/// says what was wrong (the caller prefixes file:row).
Eigen::Matrix3d rotationFromValues(PoseConvention convention, const std::vector<double>& values);
/// Inverse of rotationFromValues: values for a proper rotation matrix (any, including
/// gimbal lock, where a valid angle triple is returned).
std::vector<double> rotationToValues(PoseConvention convention, const Eigen::Matrix3d& rotation);

}  // namespace spherecal
