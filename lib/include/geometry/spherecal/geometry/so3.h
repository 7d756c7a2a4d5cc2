// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Small rotation and statistics helpers shared by every room (header-only): pi, degree
/// <-> radian, the nearest rotation to a 3x3 matrix, the median of a sample. One definition
/// each, so that every room's results round the same way.
///
/// \code
///   const Eigen::Matrix3d R = spherecal::nearestRotation(noisy);  // det R = +1
///   const double a = spherecal::radToDeg(std::acos(c));
/// \endcode
#include <Eigen/Core>
#include <Eigen/SVD>
#include <algorithm>
#include <cstddef>
#include <vector>

namespace spherecal {

constexpr double kPi = 3.14159265358979323846;

/// deg x pi / 180 (in this order: callers' results depend on it).
inline double degToRad(double deg) { return deg * kPi / 180.0; }
/// rad x 180 / pi (in this order: callers' results depend on it).
inline double radToDeg(double rad) { return rad * 180.0 / kPi; }

/// The rotation nearest to `m` in the Frobenius sense (orthogonal Procrustes, also Umeyama's
/// rotation when `m` is a cross-covariance): m = U S V^T, R = U diag(1, 1, det(U V^T)) V^T,
/// i.e. the weakest direction flipped when U V^T would be a reflection. det R = +1. The one
/// projection onto SO(3) of the project.
inline Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

/// Median of `v` (the mean of the two middle values for an even size); 0 when empty.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h), v.end());
  double m = v[h];
  if (v.size() % 2 == 0)
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h)));
  return m;
}

}  // namespace spherecal
