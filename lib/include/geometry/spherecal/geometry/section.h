// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file From the circle of one laser section to the sphere centre (Liu 2021 eq. 3).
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

/// Eq. (3) with covariance propagation. `side` must be +1 or -1.
/// \throws DegenerateData when r exceeds R by more than the noise allows (message says by
/// how much), or R <= 0.
SectionCenter sectionToSphereCenter(const CircleFit& fit, double sphere_radius, Side side);

}  // namespace spherecal
