// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A diagnostic of the real-data benches: best's circle refitted without
// the last `margin_deg` of its arc at each end (angles about best's circle, from the inliers'
// extreme directions; biweight at best's final tuning 5 from best's circle). It asks whether
// the arcs' outermost points (the end bumps) are what separates best from the labelled
// reference; bench/results/realdata.md, "End margin", has the answer (not a rule of best).
#include <algorithm>
#include <cmath>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/geometry/circle_fit.h"

namespace spherecal::bench {

template <typename PointT>
CircleFit withEndMargin(const pcl::PointCloud<PointT>& cloud, const ProfileFitResult& r, double margin_deg) {
  const Circle& c = r.fit.circle;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const pcl::index_t i : r.inliers) mean += Eigen::Vector2d(cloud[i].x - c.x, cloud[i].z - c.z).normalized();
  const double mid = std::atan2(mean.y(), mean.x());
  auto angle = [&](pcl::index_t i) {
    return std::remainder(std::atan2(cloud[i].z - c.z, cloud[i].x - c.x) - mid, 2 * M_PI);
  };
  double lo = 1e9, hi = -1e9;
  for (const pcl::index_t i : r.inliers) {
    lo = std::min(lo, angle(i));
    hi = std::max(hi, angle(i));
  }
  const double m = margin_deg * M_PI / 180;
  std::vector<Eigen::Vector2d> pts;
  for (const pcl::index_t i : r.kept) {
    const double a = angle(i);
    if (a >= lo + m && a <= hi - m) pts.emplace_back(cloud[i].x, cloud[i].z);
  }
  CircleFitOptions o;
  o.weight = TukeyWeight::Biweight;
  o.tuning = 5.0;
  o.tolerance = 1e-9;
  return fitCircle(pts, c, o);
}

}  // namespace spherecal::bench
