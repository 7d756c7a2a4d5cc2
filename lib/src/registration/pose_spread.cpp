// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/registration/pose_spread.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "spherecal/geometry/so3.h"  // kPi
#include "spherecal/text.h"

namespace spherecal {

RotationSpread rotationSpread(const AlignedVector<Eigen::Matrix3d>& A) {
  RotationSpread out;
  if (A.empty()) return out;
  const double m = static_cast<double>(A.size());
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& a : A) mean += a / m;
  Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& a : A) G += (a - mean).transpose() * (a - mean) / m;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(G);
  out.spread_deg = es.eigenvalues().cwiseMax(0.0).cwiseSqrt() * (180.0 / kPi / std::sqrt(2.0));
  out.axes = es.eigenvectors();
  return out;
}

RotationSpread rotationSpread(const AlignedVector<Eigen::Isometry3d>& T_BE, Setup setup) {
  AlignedVector<Eigen::Matrix3d> A;
  for (const Eigen::Isometry3d& T : T_BE)
    A.push_back(setup == Setup::EyeToHand ? Eigen::Matrix3d(T.linear()) : Eigen::Matrix3d(T.linear().transpose()));
  return rotationSpread(A);
}

std::string rotationDegeneracy(const RotationSpread& rs, double min_spread_deg, const std::string& frame) {
  const auto deg = [min_spread_deg](double v) { return formatAgainst(v, min_spread_deg, 3) + " deg"; };
  const std::string bound = formatSignificant(min_spread_deg, 3) + " deg";
  if (rs.spread_deg(2) < min_spread_deg)
    return "the robot rotations are all equal (RMS spread " + deg(rs.spread_deg(2)) + " < " + bound +
           "): the sphere centre cannot be separated from the translation; vary the tool orientation or give "
           "sphere.center";
  if (rs.spread_deg(0) < min_spread_deg) {
    const Eigen::Vector3d a = rs.axes.col(0);
    return "the robot rotations are all about one axis ([" + formatSignificant(a.x(), 3) + ", " +
           formatSignificant(a.y(), 3) + ", " + formatSignificant(a.z(), 3) + "] in the " + frame +
           " frame; spread about other axes " + deg(rs.spread_deg(0)) + " < " + bound +
           "): the sphere centre along it cannot be separated from the translation; rotate about a second axis or "
           "give sphere.center";
  }
  return "";
}

}  // namespace spherecal
