// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file From the circle of one laser section to the sphere centre (Liu 2021 eq. 3).
#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

struct SectionCenter {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();       ///< (x_c, s d, z_c), d = sqrt(R^2-r^2)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();   ///< propagated from the circle's
  double d = 0;             ///< distance of the laser plane from the centre, >= 0
  double sigma_d = 0;       ///< its standard deviation
  bool clipped = false;     ///< r exceeded R within noise; d set to 0
};

/// The second-order floor of d's spread: d^2 = R^2 - r^2 has std 2 r sigma_r, so near the
/// equator d is of order sqrt(2 R sigma_r) even where the linearised r / d sigma_r diverges.
inline double sectionDepthFloor(double sphere_radius, double sigma_r) {
  return std::sqrt(2.0 * sphere_radius * sigma_r);
}

/// The standard deviation of d = sqrt(R^2 - r^2) for a section of radius r, sd sigma_r:
/// r / d sigma_r, at most sectionDepthFloor (which it is at d = 0). Every reader of d's sd
/// (the section, an observation moved to another radius, the radius covariance) takes it here.
inline double sectionDepthSd(double r, double d, double sphere_radius, double sigma_r) {
  const double floor = sectionDepthFloor(sphere_radius, sigma_r);
  return d > 0 ? std::min(r / d * sigma_r, floor) : floor;
}

/// Eq. (3) with covariance propagation. `side` must be +1 or -1.
/// \throws DegenerateData when r exceeds R by more than the noise allows (message says by
/// how much), or R <= 0.
SectionCenter sectionToSphereCenter(const CircleFit& fit, double sphere_radius, Side side);

}  // namespace spherecal
