// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The plain robust baseline, shared by the real-data benches: MSAC with our Tukey
// circle model (no trimming, no ramp or drift filters), then the library's direct robust fit
// (Hyper start, biweight IRLS, geometric refinement) on the MSAC inliers.
#include <algorithm>
#include <cmath>
#include <vector>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>

#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"

namespace spherecal::bench {

/// MSAC inlier threshold, mm: several times the noise of the real profiles (~0.01-0.03 mm).
constexpr double kPlainThreshold = 0.1;
constexpr int kPlainIterations = 1000;

struct PlainFit {
  CircleFit fit;
  std::size_t inliers = 0;
};

/// \throws DegenerateData when MSAC finds no circle or too few inliers remain.
inline PlainFit plainFit(const pcl::PointCloud<pcl::PointXYZI>& cloud, double sphere_radius) {
  pcl::PointCloud<pcl::PointXYZI>::Ptr finite(new pcl::PointCloud<pcl::PointXYZI>);
  for (const auto& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.z)) finite->push_back(p);
  SACSegmentationTukeyCircle<pcl::PointXYZI> seg;
  seg.setInputCloud(finite);
  seg.setMethodType(pcl::SAC_MSAC);
  seg.setDistanceThreshold(kPlainThreshold);
  seg.setRadiusLimits(1.0, 1.02 * sphere_radius);  // a section is at most R, within noise
  seg.setMaxIterations(kPlainIterations);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  seg.segment(inliers, coefficients);
  if (coefficients.values.empty() || inliers.indices.size() < 10)
    throw DegenerateData("plain MSAC: no circle with at least 10 inliers");
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(inliers.indices.size());
  for (int i : inliers.indices) pts.emplace_back((*finite)[i].x, (*finite)[i].z);
  PlainFit out;
  out.fit = fitCircle(pts);
  out.inliers = pts.size();
  return out;
}

/// Percentile (0..1) of `v` by linear interpolation between order statistics; NaN if empty.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace spherecal::bench
