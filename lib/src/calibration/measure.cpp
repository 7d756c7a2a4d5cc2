// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/measure.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <pcl/memory.h>

#include "spherecal/error.h"
#include "spherecal/io/profile.h"

namespace spherecal {

namespace {

/// `load`'s cloud, or none and why for a well-formed file without a finite point.
template <typename Load>
ScanProfile loadUsable(const std::filesystem::path& path, Load load) {
  ScanProfile scan;
  try {
    scan.cloud = load().cloud;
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

}  // namespace

ScanProfile loadScanProfile(const std::filesystem::path& path, double unit_scale) {
  ScanProfile scan = loadUsable(path, [&] { return loadProfile(path, unit_scale); });
  scan.y_read = false;
  return scan;
}

ScanProfile loadScan(const std::filesystem::path& path, double unit_scale, SensorKind sensor) {
  if (sensor == SensorKind::Profile) return loadScanProfile(path, unit_scale);
  return loadUsable(path, [&] { return loadCloud(path, unit_scale); });
}

bool looksLikeCloud(const Profile& scan) {
  std::vector<double> x, y, z;
  for (const pcl::PointXYZI& p : *scan.cloud) x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
  return ySpreadsOutOfPlane(x, y, z);
}

ProfileMeasurement measureCloud(const pcl::PointCloud<pcl::PointXYZI>& cloud, const CloudFitOptions& options,
                                const Eigen::Isometry3d& T_BE) {
  validateCloudFitOptions(options);
  ProfileMeasurement m;
  m.observation.T_BE = T_BE;
  m.observation.side = Side::Plus;
  try {
    m.cloud = fitCloud(cloud, options);
    const SphereFit& f = m.cloud->fit;
    m.observation = makeCentreObservation(f.sphere.center, f.covariance.topLeftCorner<3, 3>(), T_BE);
    m.reason = observationDefect(m.observation);
    m.ok = m.reason.empty();
  } catch (const DegenerateData& e) {
    m.reason = e.what();
  }
  return m;
}

ProfileMeasurement measureCloudScan(const ScanProfile& scan, double sphere_radius, const Eigen::Isometry3d& T_BE) {
  if (!scan.unusable.empty()) {
    ProfileMeasurement m;
    m.observation.T_BE = T_BE;
    m.reason = scan.unusable;
    return m;
  }
  CloudFitOptions o;
  o.sphere_radius = sphere_radius;
  return measureCloud(*scan.cloud, o, T_BE);
}

ProfileMeasurement measureProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                  const Eigen::Isometry3d& T_BE, Side side) {
  validateProfileFitOptions(options);
  return detail::measureProfileChecked(cloud, options, T_BE, side);
}

ProfileMeasurement detail::measureProfileChecked(const pcl::PointCloud<pcl::PointXYZI>& cloud,
                                                 const ProfileFitOptions& options, const Eigen::Isometry3d& T_BE,
                                                 Side side) {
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
    m.fit = detail::fitProfilePointsChecked(extractProfilePoints(cloud), options);
    m.section_radius = m.fit.fit.circle.r;
    // Side +1 here: the covariance of (x, d, z) is what the solver wants; it applies the side.
    // A nominal radius being estimated is no bound: a section above it lies on the equator
    // at the nominal (the refusal below R + 3 sigma_r is for a certified radius), and the
    // fit's own check (r <= 1.03 R + 4 sigma_r) still refuses what is no section at all.
    const double r = m.fit.fit.circle.r;
    const bool above_nominal = options.sphere_radius_nominal && r > options.sphere_radius;
    m.section = sectionToSphereCenter(m.fit.fit, above_nominal ? r : options.sphere_radius, Side::Plus);
    m.section.clipped |= above_nominal;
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
