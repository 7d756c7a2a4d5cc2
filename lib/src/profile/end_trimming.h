// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Private to the profile room: best's arc-end tests (end_trimming.cpp), used by
/// fitProfile (profile_fit.cpp).
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {
namespace profile_detail {

/// Trims arc ends whose residuals drift one-sidedly (region-mean test, widened by the
/// residuals' correlation when `correlated`); the kept points, or empty when nothing was
/// dropped. `margin` < 1 lowers the thresholds (a non-empty result: "a drift may be there").
std::vector<Eigen::Vector2d> trimDriftingEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit,
                                              double margin = 1.0, bool correlated = true);

/// One-sided end ramps by a matched filter on the inliers of `fit`; trims one end per call.
/// The kept points, or empty when no ramp is significant.
std::vector<Eigen::Vector2d> trimEndRamp(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit);

}  // namespace profile_detail
}  // namespace spherecal
