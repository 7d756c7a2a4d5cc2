// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Best's arc-end tests on plain points (filters/src/end_trimming.cpp): the numerics
/// behind ArcEndTrim (arc_end_trim.h). Public only so that impl/arc_end_trim.hpp can be
/// compiled for other point types (PCL_NO_PRECOMPILE); use ArcEndTrim.
#include <vector>

#include <Eigen/Core>
#include <pcl/types.h>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {
namespace detail {

/// Trims arc ends whose residuals drift one-sidedly (region-mean test, widened by the
/// residuals' correlation when `correlated`). `fit.weights[i]` belongs to `pts[i]`. Returns
/// the positions in `pts` of the kept points (ascending), or empty when nothing was
/// dropped. `margin` < 1 lowers the thresholds (a non-empty result: "a drift may be there").
pcl::Indices trimDriftingEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit,
                              double margin = 1.0, bool correlated = true);

/// One-sided end ramps by a matched filter on the inliers of `fit`; trims one end per call.
/// The positions of the kept points (ascending), or empty when no ramp is significant.
pcl::Indices trimEndRamp(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit);

/// The lag-1 correlation of the residuals of `fit`'s inliers (weight != 0) in arc order,
/// from their first and second differences (robust to contamination and to a smooth misfit;
/// end_trimming.cpp): ~0 for white noise, 0.74 +- 0.07 for AR(1) at 0.75 (800 points about a
/// tuning-4 fit), 0.95 on most labelled real arcs; in [0, 0.95]; 0 below 40 inliers. Points in
/// any order (a shuffled profile is ordered by angle first).
double residualCorrelation(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit);

}  // namespace detail
}  // namespace spherecal
