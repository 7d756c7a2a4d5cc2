// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// fitProfile on bare (x, z) points, for the profile-fit property tests.
#include <vector>

#include <Eigen/Core>

#include "spherecal/profile/profile_fit.h"
#include "support/arc_synth.h"

namespace spherecal::test {

/// The points as a PointXYZI profile (y = 0), fitted with method `m`, sphere radius R mm.
inline ProfileFitResult fitPoints(const std::vector<Eigen::Vector2d>& pts, ProfileFitMethod m, double R = 15) {
  Arc a;
  a.points = pts;
  ProfileFitOptions o;
  o.method = m;
  o.sphere_radius = R;
  return fitProfile(*toCloud<pcl::PointXYZI>(a), o);
}

}  // namespace spherecal::test
