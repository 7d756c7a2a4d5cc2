// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/measure.h"

#include <pcl/memory.h>

#include "spherecal/error.h"
#include "spherecal/io/profile.h"

namespace spherecal {

ScanProfile loadScanProfile(const std::filesystem::path& path, double unit_scale) {
  ScanProfile scan;
  try {
    scan.cloud = loadProfile(path, unit_scale).cloud;
  } catch (const EmptyProfile& e) {
    // The one refusal of a well-formed file (io/profile.h): a rejected sample, not a bad
    // file. Everything else (not a PCD, truncated, no x field) stays an error.
    const std::string what = e.what();
    const std::string shown = path.string() + ": ";
    scan.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
    scan.unusable = what.rfind(shown, 0) == 0 ? what.substr(shown.size()) : what;
  }
  return scan;
}

ProfileMeasurement measureProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                  const Eigen::Isometry3d& T_BE, Side side) {
  ProfileMeasurement m;
  m.observation.T_BE = T_BE;
  m.observation.side = side;
  if (cloud.empty()) {
    m.reason = "no finite point";
    return m;
  }
  if (cloud.size() < 3) {
    m.reason = "too few points for a circle: " + std::to_string(cloud.size()) + " finite point" +
               (cloud.size() == 1 ? "" : "s") + ", need at least 3";
    return m;
  }
  try {
    m.fit = fitProfile(cloud, options);
    m.section_radius = m.fit.fit.circle.r;
    // Side +1 here: the covariance of (x, d, z) is what the solver wants; it applies the side.
    m.section = sectionToSphereCenter(m.fit.fit, options.sphere_radius, Side::Plus);
    m.observation = makeObservation(m.fit.fit, m.section, options.sphere_radius, T_BE, side);
    std::vector<Eigen::Vector2d> arc;
    arc.reserve(m.fit.inliers.size());
    for (const auto i : m.fit.inliers) arc.emplace_back(cloud[static_cast<std::size_t>(i)].x, cloud[static_cast<std::size_t>(i)].z);
    m.observation.bow_response = bowResponse(m.fit.fit.circle, arc);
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
