// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file ArcEndTrim: best's arc-end tests (end ramps, drifting ends) as a pcl::FilterIndices.
#include <pcl/filters/filter_indices.h>
#include <pcl/memory.h>

#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT
#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// Which arc-end test ArcEndTrim runs (docs/methods-fit.md, "Where an arc's ends are").
enum class ArcEndTest {
  /// One-sided end ramp by a matched filter (template (1 - s/L)^2 against the circle's
  /// linearized model); trims the stronger end only, one end per call (refit and call again).
  Ramp,
  /// Region-mean test: drops outer regions (up to a third of the arc per end) whose mean
  /// residual is significant, both ends at once.
  Drift,
};

/// ArcEndTrim keeps the points of one profile inside the angular range its arc-end test
/// trusts, given the circle fitted to exactly the points it filters: setFit takes that fit,
/// whose weights (CircleFit::weights) are in the order of the indices given with setIndices
/// (all points when none are given). Both tests use the fit's inliers (weight > 0) and its
/// robust sigma, widened by the residuals' lag correlation (real arcs correlate at ~0.75:
/// bench/results/realdata.md) unless setCorrelated(false). A point is kept (inlier or not)
/// when its angle lies inside the retained range. Nothing significant: every point is kept
/// and getFired() is false.
///
/// This is what `fitProfile` (method best) composes: filter, refit on the kept points, and
/// filter again while the test fires.
///
/// \code
///   spherecal::CircleFit fit = spherecal::fitCircle(points_of(indices));
///   spherecal::ArcEndTrim<pcl::PointXYZ> ramp;
///   ramp.setInputCloud(profile);
///   ramp.setIndices(indices_ptr);
///   ramp.setTest(spherecal::ArcEndTest::Ramp);
///   ramp.setFit(fit);
///   pcl::Indices kept;
///   ramp.filter(kept);
///   if (ramp.getFired()) { /* refit on kept, filter again */ }
/// \endcode
///
/// Negative mode returns the trimmed points. Points not finite on the two axes are not
/// allowed: the fit has none (applyFilter throws InvalidInput naming the index).
template <typename PointT>
class ArcEndTrim : public pcl::FilterIndices<PointT> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT);
  using Base = pcl::FilterIndices<PointT>;
  using PointCloud = typename Base::PointCloud;
  using Ptr = pcl::shared_ptr<ArcEndTrim<PointT>>;
  using ConstPtr = pcl::shared_ptr<const ArcEndTrim<PointT>>;

  explicit ArcEndTrim(bool extract_removed_indices = false) : Base(extract_removed_indices) {
    this->filter_name_ = "ArcEndTrim";
  }

  void setTest(ArcEndTest test) { test_ = test; }
  ArcEndTest getTest() const { return test_; }
  /// The circle fit of the points to filter, weights in their order.
  void setFit(const CircleFit& fit) { fit_ = fit; }
  const CircleFit& getFit() const { return fit_; }
  /// Drift test only: thresholds times `margin` (and the 60-inlier minimum divided by it).
  /// With margin < 1, getFired() means "a drift may be there" (fitProfile's check that a coarse
  /// fit is clearly free of drift). \throws InvalidOption ("setMargin") unless 0 < margin <= 1.
  void setMargin(double margin);
  double getMargin() const { return margin_; }
  /// Widen the standard errors by the residuals' lag correlation (default true).
  void setCorrelated(bool correlated) { correlated_ = correlated; }
  bool getCorrelated() const { return correlated_; }
  /// Plane axes as indices into (x, y, z); default (0, 2), the laser plane.
  /// \throws InvalidOption ("setAxes") unless two different indices in 0..2.
  void setAxes(int first, int second);
  /// Whether the last filter call's test fired (something to trim, or with margin < 1 a
  /// drift that may be there).
  bool getFired() const { return fired_; }

protected:
  using Base::indices_;
  using Base::input_;
  using Base::negative_;
  using Base::removed_indices_;
  using Base::extract_removed_indices_;

  /// \throws InvalidInput when the fit's weights do not match the points, or a point is not
  /// finite on the two axes.
  void applyFilter(pcl::Indices& indices) override;

private:
  ArcEndTest test_ = ArcEndTest::Ramp;
  CircleFit fit_{};
  double margin_ = 1.0;
  bool correlated_ = true;
  int axis_a_ = 0, axis_b_ = 2;
  bool fired_ = false;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/filters/impl/arc_end_trim.hpp"
#endif
