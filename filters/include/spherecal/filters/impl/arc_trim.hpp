// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <string>

#include "spherecal/error.h"
#include "spherecal/filters/arc_trim.h"
#include "spherecal/geometry/arc_ends.h"

namespace spherecal {

namespace detail {
inline bool finitePoint(const float* d) {
  return std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]);
}
inline void checkAxes(const char* who, int a, int b) {
  if (a < 0 || a > 2 || b < 0 || b > 2 || a == b)
    throw InvalidOption("setAxes", std::string(who) + "::setAxes: axes (" + std::to_string(a) + ", " +
                                       std::to_string(b) + "), expected two different indices in 0..2 (x, y, z)");
}
}  // namespace detail

template <typename PointT>
void ArcTrim<PointT>::setMaxAngleFromApex(double degrees) {
  if (!(degrees > 0 && degrees <= 180))
    throw InvalidOption("setMaxAngleFromApex", "ArcTrim::setMaxAngleFromApex: " + messageNumber(degrees) +
                                                   " degrees, expected in (0, 180]");
  max_angle_deg_ = degrees;
}

template <typename PointT>
void ArcTrim<PointT>::setEndFraction(double fraction) {
  if (!(fraction >= 0 && fraction < 0.5))
    throw InvalidOption("setEndFraction",
                        "ArcTrim::setEndFraction: " + messageNumber(fraction) + ", expected in [0, 0.5)");
  end_fraction_ = fraction;
}

template <typename PointT>
void ArcTrim<PointT>::setApexBand(double degrees) {
  if (!(degrees >= 0 && degrees < 90))
    throw InvalidOption("setApexBand",
                        "ArcTrim::setApexBand: " + messageNumber(degrees) + " degrees, expected in [0, 90)");
  apex_band_deg_ = degrees;
}

template <typename PointT>
void ArcTrim<PointT>::setCircle(const Circle& circle) {
  if (!std::isfinite(circle.x) || !std::isfinite(circle.z) || !(circle.r > 0))
    throw InvalidOption("setCircle", "ArcTrim::setCircle: not a finite circle with r > 0");
  circle_ = circle;
  has_circle_ = true;
}

template <typename PointT>
void ArcTrim<PointT>::setAxes(int first, int second) {
  detail::checkAxes("ArcTrim", first, second);
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void ArcTrim<PointT>::applyFilter(pcl::Indices& indices) {
  indices.clear();
  removed_indices_->clear();
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (detail::finitePoint(p.data)) pts.emplace_back(p.data[axis_a_], p.data[axis_b_]);
  }
  if (!has_circle_) {
    if (pts.empty()) return;  // nothing finite: everything is removed below
    try {
      circle_ = fitCircle(pts).circle;
    } catch (const DegenerateData& e) {
      throw DegenerateData(std::string("ArcTrim: cannot find the profile's circle: ") + e.what());
    }
  }
  ArcCut cut = arcCutAboutApex(circle_, sensor_, max_angle_deg_, apex_band_deg_);
  if (mode_ == ArcTrimMode::ArcFraction) {
    double tmin = M_PI, tmax = -M_PI;
    for (const Eigen::Vector2d& p : pts) {
      const double t = cut.angle(p.x(), p.y());
      tmin = std::min(tmin, t);
      tmax = std::max(tmax, t);
    }
    const double span = tmax - tmin;
    cut.lo = tmin + end_fraction_ * span;
    cut.hi = tmax - end_fraction_ * span;
  }
  indices.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (!detail::finitePoint(p.data)) {
      if (extract_removed_indices_) removed_indices_->push_back(idx);
      continue;
    }
    const bool keep = cut.keeps(p.data[axis_a_], p.data[axis_b_]);
    if (keep != negative_)
      indices.push_back(idx);
    else if (extract_removed_indices_)
      removed_indices_->push_back(idx);
  }
}

}  // namespace spherecal

#define PCL_INSTANTIATE_ArcTrim(T) template class spherecal::ArcTrim<T>;
