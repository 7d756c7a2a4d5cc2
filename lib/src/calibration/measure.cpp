// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/measure.h"

#include "spherecal/error.h"

namespace spherecal {

ProfileMeasurement measureProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                  const Eigen::Isometry3d& T_BE, Side side) {
  ProfileMeasurement m;
  m.observation.T_BE = T_BE;
  m.observation.side = side;
  try {
    m.fit = fitProfile(cloud, options);
    m.section_radius = m.fit.fit.circle.r;
    // Side +1 here: the covariance of (x, d, z) is what the solver wants; it applies the side.
    m.section = sectionToSphereCenter(m.fit.fit, options.sphere_radius, Side::Plus);
    m.observation = makeObservation(m.fit.fit, m.section, options.sphere_radius, T_BE, side);
    // A fit of garbage (e.g. a binary body under an ascii header that happened to parse) can
    // give a covariance the solver cannot whiten: rejected here, where the scan is known,
    // rather than failing the whole solve.
    m.reason = observationDefect(m.observation);
    m.ok = m.reason.empty();
  } catch (const DegenerateData& e) {
    m.reason = e.what();
  }
  return m;
}

}  // namespace spherecal
