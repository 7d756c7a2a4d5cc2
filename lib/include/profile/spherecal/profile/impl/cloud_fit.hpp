// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>

#include <pcl/memory.h>

#include "spherecal/profile/cloud_fit.h"

namespace spherecal {
namespace detail {
/// fitCloud on the finite points (`finite`, a dense cloud) whose indices in the caller's
/// cloud are `original`. Defined in src/profile/cloud_fit.cpp.
CloudFitResult fitFiniteCloud(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& finite, const pcl::Indices& original,
                              const CloudFitOptions& options);
}  // namespace detail

template <typename PointT>
CloudFitResult fitCloud(const pcl::PointCloud<PointT>& cloud, const CloudFitOptions& options) {
  validateCloudFitOptions(options);
  auto finite = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::Indices original;
  finite->reserve(cloud.size());
  original.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointT& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    finite->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    original.push_back(static_cast<pcl::index_t>(i));
  }
  finite->width = static_cast<std::uint32_t>(finite->size());
  finite->height = 1;
  finite->is_dense = true;
  return detail::fitFiniteCloud(finite, original, options);
}

}  // namespace spherecal
