// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/filters/arc_end_trim.h"
#include "spherecal/filters/impl/arc_trim.hpp"
#include "spherecal/geometry/arc_ends.h"

namespace spherecal {

static_assert(std::is_same<pcl::Indices, PointPositions>::value, "positions are cloud indices' type");

template <typename PointT>
void ArcEndTrim<PointT>::setMargin(double margin) {
  if (!(margin > 0 && margin <= 1))
    throw InvalidOption("setMargin", "ArcEndTrim::setMargin: " + messageNumber(margin) + ", expected in (0, 1]");
  margin_ = margin;
}

template <typename PointT>
void ArcEndTrim<PointT>::setAxes(int first, int second) {
  detail::checkAxes("ArcEndTrim", first, second);
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void ArcEndTrim<PointT>::applyFilter(pcl::Indices& indices) {
  indices.clear();
  removed_indices_->clear();
  fired_ = false;
  detail::checkIndices("ArcEndTrim", input_, indices_);
  const std::size_t n = indices_->size();
  if (fit_.weights.size() != n)
    throw InvalidInput("ArcEndTrim: the fit has " + std::to_string(fit_.weights.size()) +
                       " weights for " + std::to_string(n) + " points (setFit: the fit of the points filtered)");
  // Only the two axes of the fit plane are read (the fit has no other).
  std::vector<Eigen::Vector2d> pts(n);
  for (std::size_t k = 0; k < n; ++k) {
    const float* d = (*input_)[(*indices_)[k]].data;
    if (!(std::isfinite(d[axis_a_]) && std::isfinite(d[axis_b_])))
      throw InvalidInput("ArcEndTrim: point " + std::to_string((*indices_)[k]) + " is not finite");
    pts[k] = Eigen::Vector2d(d[axis_a_], d[axis_b_]);
  }
  const pcl::Indices kept = test_ == ArcEndTest::Ramp
                                ? trimEndRamp(pts, fit_)
                                : trimDriftingEnds(pts, fit_, margin_, correlated_);
  fired_ = !kept.empty();
  // kept: ascending positions into indices_ (empty: nothing trimmed, every point kept).
  std::size_t next = 0;
  indices.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const bool keep = !fired_ || (next < kept.size() && kept[next] == static_cast<pcl::index_t>(k));
    if (keep && fired_) ++next;
    if (keep != negative_)
      indices.push_back((*indices_)[k]);
    else if (extract_removed_indices_)
      removed_indices_->push_back((*indices_)[k]);
  }
}

}  // namespace spherecal

#define PCL_INSTANTIATE_ArcEndTrim(T) template class spherecal::ArcEndTrim<T>;
