// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/filters/arc_trim.h"
#include "spherecal/geometry/arc_ends.h"

namespace spherecal {

namespace detail {
inline bool finitePoint(const float* d) {
  return std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]);
}
/// Throws InvalidOption("setIndices") naming the first index outside `input` (PCL's filters
/// read out of range; the segmentation, SACSegmentationTukeyCircle, refuses them so too).
template <typename CloudPtr, typename IndicesPtr>
void checkIndices(const char* who, const CloudPtr& input, const IndicesPtr& indices) {
  const auto n = static_cast<pcl::index_t>(input->size());
  for (std::size_t i = 0; i < indices->size(); ++i)
    if ((*indices)[i] < 0 || (*indices)[i] >= n)
      throw InvalidOption("setIndices", std::string(who) + ": index " + std::to_string((*indices)[i]) + " at position " +
                                            std::to_string(i) + " of setIndices is outside the cloud of " +
                                            std::to_string(n) + " points");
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
void ArcTrim<PointT>::setSensorOrigin(const Eigen::Vector2d& origin) {
  if (!origin.allFinite())
    throw InvalidOption("setSensorOrigin", "ArcTrim::setSensorOrigin: (" + messageNumber(origin.x()) + ", " +
                                               messageNumber(origin.y()) + ") is not finite");
  sensor_ = origin;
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
  detail::checkIndices("ArcTrim", input_, indices_);
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (detail::finitePoint(p.data)) pts.emplace_back(p.data[axis_a_], p.data[axis_b_]);
  }
  if (pts.empty()) {  // nothing finite (or no index): every point is removed
    if (extract_removed_indices_) *removed_indices_ = *indices_;
    return;
  }
  if (!has_circle_) {
    try {
      circle_ = fitCircle(pts).circle;
    } catch (const DegenerateData& e) {
      throw DegenerateData(std::string("ArcTrim: cannot find the profile's circle: ") + e.what());
    }
  }
  if (sensor_ == Eigen::Vector2d(circle_.x, circle_.z))  // atan2(0, 0) would say +x
    throw DegenerateData("ArcTrim: the sensor origin is the circle's centre: the apex direction is undefined");
  ArcCut cut = arcCutAboutApex(circle_, sensor_, max_angle_deg_, apex_band_deg_);
  // ArcFraction: the arc runs from the first point after the largest angular gap between its
  // points (min/max of the wrapped angles took an arc across +-180 deg from the apex, the
  // sensor beyond the centre, for the full circle and kept its ends); each point's offset u
  // along it, in [0, 2 pi), and its extent, the largest offset, are the same arithmetic on the
  // same floats, so with f = 0 both ends are kept exactly.
  double start = 0, span = 0;
  auto offset = [&](double t) {
    const double u = t - start;
    return u < 0 ? u + 2 * M_PI : u;
  };
  if (mode_ == ArcTrimMode::ArcFraction) {
    std::vector<double> t;
    t.reserve(pts.size());
    for (const Eigen::Vector2d& p : pts) t.push_back(cut.angle(p.x(), p.y()));
    std::sort(t.begin(), t.end());
    std::size_t after = 0;  // the first point after the largest gap
    double gap = t.front() + 2 * M_PI - t.back();
    for (std::size_t k = 1; k < t.size(); ++k)
      if (t[k] - t[k - 1] > gap) gap = t[k] - t[k - 1], after = k;
    start = t[after];
    for (const double tk : t) span = std::max(span, offset(tk));
  }
  auto keeps = [&](double a, double b) {
    if (mode_ != ArcTrimMode::ArcFraction) return cut.keeps(a, b);
    const double t = cut.angle(a, b), u = offset(t);
    return u >= end_fraction_ * span && u <= span - end_fraction_ * span && !(cut.band > 0 && std::abs(t) < cut.band);
  };
  indices.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const PointT& p = (*input_)[idx];
    if (!detail::finitePoint(p.data)) {
      if (extract_removed_indices_) removed_indices_->push_back(idx);
      continue;
    }
    const bool keep = keeps(p.data[axis_a_], p.data[axis_b_]);
    if (keep != negative_)
      indices.push_back(idx);
    else if (extract_removed_indices_)
      removed_indices_->push_back(idx);
  }
}

}  // namespace spherecal

#define PCL_INSTANTIATE_ArcTrim(T) template class spherecal::ArcTrim<T>;
