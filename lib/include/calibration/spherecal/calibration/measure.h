// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One profile measured for the hand-eye solve: the section circle (fitProfile), the
/// sphere centre (eq. 3) and the solver's observation, or the reason it gave none. What
/// `calibrate`, `verify` and `fit` do with each profile.
#include <limits>
#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/calibration/profile_fit.h"
#include "spherecal/geometry/section.h"
#include "spherecal/registration/observation.h"

namespace spherecal {

struct ProfileMeasurement {
  bool ok = false;     ///< the profile gave a usable centre
  std::string reason;  ///< why not, when !ok (the fit's or the section's DegenerateData, or a defect)
  /// The section radius r (NaN when the fit failed) and r / R.
  double section_radius = std::numeric_limits<double>::quiet_NaN();
  ProfileFitResult fit;            ///< valid when section_radius is finite
  SectionCenter section;           ///< for side +1 (y = +d), valid when ok
  HandEyeObservation observation;  ///< valid when ok
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Fit `cloud` with `options` (options.sphere_radius > 0 is R), turn the circle into the
/// sphere centre and the observation with pose `T_BE` and `side` (+1, -1 or kSideAuto).
/// A profile that cannot give a centre is returned with ok = false and its reason.
/// \throws InvalidInput for bad options (as fitProfile).
ProfileMeasurement measureProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                  const Eigen::Isometry3d& T_BE = Eigen::Isometry3d::Identity(),
                                  Side side = Side::Plus);

}  // namespace spherecal
