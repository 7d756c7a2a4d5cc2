// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One profile measured for the hand-eye solve: the section circle (fitProfile), the
/// sphere centre (eq. 3) and the solver's observation, or the reason it gave none. What
/// `calibrate`, `verify` and `fit` do with each profile.
#include <filesystem>
#include <limits>
#include <optional>
#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/profile/cloud_fit.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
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
  /// A 3D cloud's sphere fit (measureCloud), when the scan was one; `fit` and `section` are
  /// then unused and section_radius is NaN (a cloud has no section).
  std::optional<CloudFitResult> cloud;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// A dataset's scan as calibration reads it: the finite points (mm, scanner
/// frame), or none with `unusable` saying why when the file is a valid PCD without a finite
/// point (a profiler writes one whenever the sphere is not seen: shadow, out of range, a
/// missed trigger). Such a scan is a rejected sample, not an invalid dataset.
struct ScanProfile {
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr cloud;  ///< never null; empty when `unusable`
  std::string unusable;  ///< e.g. "no finite point (800 points in the file, all NaN or inf)"
  bool y_read = true;    ///< false: a profile file's y was not read (loadScanProfile: y = 0)
};

/// loadProfile, except that a readable PCD without a finite point gives an empty cloud and
/// its reason. \throws IoError / InvalidInput as loadProfile for a file that is not a valid PCD.
ScanProfile loadScanProfile(const std::filesystem::path& path, double unit_scale);

/// A dataset's scan as its `sensor` says: loadScanProfile for a profile, else the 3D cloud
/// (io's loadCloud: y kept), a cloud without a finite point being unusable likewise.
ScanProfile loadScan(const std::filesystem::path& path, double unit_scale, SensorKind sensor);

/// One 3D cloud of the sphere measured (a `sensor: cloud` dataset's scan, `spherecal fit` on
/// a cloud): fitCloud at options.sphere_radius, and the centre at the certified radius with
/// its covariance as the observation at pose `T_BE` (makeCentreObservation: the side is the
/// centre's). A cloud where no sphere of that radius is found is returned with ok = false and
/// fitCloud's reason. \throws InvalidInput for bad options.
ProfileMeasurement measureCloud(const pcl::PointCloud<pcl::PointXYZI>& cloud, const CloudFitOptions& options,
                                const Eigen::Isometry3d& T_BE = Eigen::Isometry3d::Identity());

/// measureCloud of a dataset's scan with the default CloudFitOptions at `sphere_radius`; an
/// unusable scan (loadScan) is returned with ok = false and its reason.
ProfileMeasurement measureCloudScan(const ScanProfile& scan, double sphere_radius, const Eigen::Isometry3d& T_BE);

/// Whether a scan read with its y (loadCloud) is a 3D cloud rather than a laser profile
/// (ySpreadsOutOfPlane, io/profile.h). Used by `spherecal fit` when no sensor is given.
bool looksLikeCloud(const Profile& scan_with_y);

/// Fit `cloud` with `options` (options.sphere_radius > 0 is R), turn the circle into the
/// sphere centre and the observation with pose `T_BE` and `side` (+1, -1 or kSideAuto).
/// A profile that cannot give a centre is returned with ok = false and its reason (an empty
/// cloud: "no finite point"; fewer than 3 points: "too few points for a circle ...").
/// \throws InvalidOption for bad options (validateProfileFitOptions).
ProfileMeasurement measureProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                  const Eigen::Isometry3d& T_BE = Eigen::Isometry3d::Identity(),
                                  Side side = Side::Plus);

namespace detail {
/// measureProfile for options the caller has validated (validateProfileFitOptions): what
/// calibrate() runs per profile after checking its options once for the dataset.
ProfileMeasurement measureProfileChecked(const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitOptions& options,
                                         const Eigen::Isometry3d& T_BE, Side side);
}  // namespace detail

}  // namespace spherecal
