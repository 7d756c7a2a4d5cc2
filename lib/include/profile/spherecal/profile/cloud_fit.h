// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One 3D cloud of the sphere (RGB-D, structured light, stereo; a `sensor: cloud`
/// dataset's scan) -> the sphere at the certified radius with the centre's covariance, and a
/// free-radius fit. PCL-style pieces: background planes by pcl::SACSegmentation, clusters by
/// pcl::EuclideanClusterExtraction, the sphere by SampleConsensusModelTukeySphere in PCL's
/// RANSAC (radius limits around R), then fitSphere's Tukey IRLS (geometry/sphere_fit.h).
/// docs/methods-fit.md, "Sphere fit of a cloud".
///
/// \code
///   spherecal::CloudFitOptions o;
///   o.sphere_radius = 75.0;  // mm
///   const spherecal::CloudFitResult r = spherecal::fitCloud(cloud, o);
///   // r.fit.sphere.center, r.fit.covariance.topLeftCorner<3, 3>(), r.free.sphere.r
/// \endcode
#include <cstddef>
#include <string>

#include <Eigen/Core>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/types.h>

#include "spherecal/geometry/sphere_fit.h"

namespace spherecal {

struct CloudFitOptions {
  double sphere_radius = 0;  ///< certified R (scan units), > 0
  /// The radius a sphere may have to be taken for the certified one, relative to R: RANSAC's
  /// radius limits and the free fit's acceptance, R (1 +- radius_tolerance). A physical
  /// tolerance (a 3D sensor's depth bias shows as a radius error of a few per cent), not a
  /// noise level. In (0, 1).
  double radius_tolerance = 0.15;
  /// Half-width of the segmentation's band about a surface (sphere or plane), relative to R:
  /// RANSAC's inlier threshold and the candidates handed to the IRLS, which then sets its own
  /// tau from the residuals (eq. 8). In (0, 1).
  double band = 0.1;
  /// Background planes removed before the sphere is searched: at most this many, each the
  /// largest plane left whose inliers are a tenth of the points left at least (a slab through
  /// scattered clutter is not a surface) and span more than R (a patch of the sphere within
  /// the band spans at most sqrt(2 band) R < R). 0: none.
  int max_planes = 3;
  /// The segmentation runs on a regular subsample of at most this many points (RANSAC and
  /// the clustering are statistical; the IRLS uses every point).
  std::size_t max_segmentation_points = 20000;
  int max_ransac_iterations = 5000;  ///< per cluster
  /// Fewest inliers for a sphere: well above the 3 (4) parameters, so that the spread of the
  /// residuals and the covariance are estimated.
  std::size_t min_inliers = 30;
  /// Where the sensor looks from, in the cloud's frame (the camera's origin for RGB-D):
  /// mixed pixels are told by their ray grazing the sphere's silhouette.
  Eigen::Vector3d sensor_origin = Eigen::Vector3d::Zero();
  SphereFitOptions fit{};  ///< the IRLS (fixed_radius is set from sphere_radius)
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// \throws InvalidInput naming the field for a bad option.
void validateCloudFitOptions(const CloudFitOptions& options);

struct CloudFitResult {
  std::size_t points = 0;        ///< finite points in the cloud
  int planes = 0;                ///< background planes removed
  std::size_t plane_points = 0;  ///< points on them (and not on the sphere)
  std::size_t clusters = 0;      ///< clusters searched for the sphere
  std::size_t candidates = 0;    ///< points within the band of the segmented sphere
  /// Points off the sphere whose viewing ray passes within the band of the sphere's
  /// silhouette and that are not in front of it: depth edge pixels averaging the sphere and
  /// what lies behind it.
  std::size_t mixed_pixels = 0;
  std::size_t outliers = 0;      ///< candidates the IRLS gave weight 0 to
  std::size_t clutter = 0;       ///< all other points (neither sphere, plane nor mixed)
  /// Half-angle (degrees) of the cap the inliers cover, about their mean direction from the
  /// centre (95th percentile): 90 is a full hemisphere, small values a partial view whose
  /// centre is poorly fixed along the view (the covariance says how poorly).
  double cap_half_angle_deg = 0;
  SphereFit fit;                 ///< at the certified radius: the centre and its covariance
  SphereFit free;                ///< radius fitted too (rigid+radius model, sanity check)
  pcl::Indices inliers;          ///< into the input cloud: weight > 0 in `fit`
  /// One line for a report: "1203 of 9040 points on the sphere, 1 plane (6512 points), ...".
  std::string summary() const;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Segment and fit the sphere of radius options.sphere_radius in `cloud` (NaN points skipped).
/// \throws DegenerateData with the reason when no sphere of the certified radius is found
/// (too few points, no cluster holding one, a free radius outside the tolerance or not fixed
/// to it by the points (1 sd above radius_tolerance R), a singular fit); InvalidInput for bad
/// options.
template <typename PointT>
CloudFitResult fitCloud(const pcl::PointCloud<PointT>& cloud, const CloudFitOptions& options);

}  // namespace spherecal

// The templates over the point type are defined here, for every type with x, y, z (they only
// copy or map points; the work is compiled in the library).
#include "spherecal/profile/impl/cloud_fit.hpp"
