// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "spherecal/error.h"
#include "spherecal/filters/impl/arc_trim.hpp"
#include "spherecal/filters/radius_band.h"

namespace spherecal {

template <typename PointT>
void RadiusBand<PointT>::setSphereRadius(double radius) {
  if (!(radius > 0) || !std::isfinite(radius))
    throw InvalidOption("setSphereRadius",
                        "RadiusBand::setSphereRadius: " + messageNumber(radius) + ", expected > 0 and finite");
  sphere_radius_ = radius;
}

template <typename PointT>
bool RadiusBand<PointT>::contains(double section_radius) const {
  if (relative_ && !(sphere_radius_ > 0))
    throw InvalidInput("RadiusBand: a band relative to the sphere radius needs setSphereRadius");
  const double scale = relative_ ? sphere_radius_ : 1.0;
  return section_radius >= low_ * scale && section_radius <= high_ * scale;
}

template <typename PointT>
void RadiusBand<PointT>::setBand(double low, double high, bool relative) {
  if (!(low >= 0 && high > low) || !std::isfinite(high))
    throw InvalidOption("setBand", "RadiusBand::setBand: [" + messageNumber(low) + ", " + messageNumber(high) +
                                       "], expected 0 <= low < high, finite");
  low_ = low;
  high_ = high;
  relative_ = relative;
}

template <typename PointT>
void RadiusBand<PointT>::setAxes(int first, int second) {
  detail::checkAxes("RadiusBand", first, second);
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void RadiusBand<PointT>::applyFilter(pcl::Indices& indices) {
  indices.clear();
  removed_indices_->clear();
  profiles_.clear();
  detail::checkIndices("RadiusBand", input_, indices_);
  if (relative_ && !(sphere_radius_ > 0))
    throw InvalidInput("RadiusBand: a band relative to the sphere radius needs setSphereRadius");
  const bool labelled = !labels_.empty();
  if (labelled && labels_.size() != input_->size())
    throw InvalidInput("RadiusBand: " + std::to_string(labels_.size()) + " profile labels for " +
                       std::to_string(input_->size()) + " points");
  const bool rows = !labelled && input_->height > 1;
  auto profileOf = [&](pcl::index_t idx) -> int {
    if (labelled) return labels_[idx];
    if (rows) return static_cast<int>(idx / input_->width);
    return 0;
  };
  std::map<int, std::vector<Eigen::Vector2d>> groups;
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (detail::finitePoint(p.data))
      groups[profileOf(idx)].emplace_back(p.data[axis_a_], p.data[axis_b_]);
  }
  std::map<int, bool> keep;
  for (auto& [id, pts] : groups) {
    ProfileRadius pr;
    pr.profile = id;
    pr.points = pts.size();
    pr.radius = std::numeric_limits<double>::quiet_NaN();
    if (!radii_.empty()) {  // given: judged by it, nothing fitted
      if (id >= 0 && static_cast<std::size_t>(id) < radii_.size()) pr.radius = radii_[static_cast<std::size_t>(id)];
    } else if (pts.size() >= std::max<std::size_t>(min_points_, 3)) {
      try {
        pr.radius = fitCircle(pts).circle.r;
      } catch (const Error&) {
        // an unfittable profile is removed
      }
    }
    pr.kept = std::isfinite(pr.radius) && contains(pr.radius);
    keep[id] = pr.kept;
    profiles_.push_back(pr);
  }
  indices.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (!detail::finitePoint(p.data)) {
      if (extract_removed_indices_) removed_indices_->push_back(idx);
      continue;
    }
    const bool k = keep[profileOf(idx)];
    if (k != negative_)
      indices.push_back(idx);
    else if (extract_removed_indices_)
      removed_indices_->push_back(idx);
  }
}

}  // namespace spherecal

#define PCL_INSTANTIATE_RadiusBand(T) template class spherecal::RadiusBand<T>;
