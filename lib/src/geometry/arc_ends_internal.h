// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Private to the geometry room: what the arc-end tests (arc_ends.cpp) take from the
/// arc's order (arc_order.cpp).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/arc_ends.h"
#include "spherecal/geometry/circle_fit.h"

namespace spherecal {
namespace arc_detail {

/// sqrt((1 + rho) / (1 - rho)), rho the lag correlation of the residuals `d` in arc order
/// (>= 1): the factor by which both end tests widen their standard errors.
double correlationFactor(const double* d, std::size_t n);

/// The unit direction (ux, uz) from the circle's centre to the middle of the arc the inliers
/// of `fit` cover; false when they give none.
bool arcDirection(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double& ux, double& uz);

/// An inlier's angle (a monotone stand-in, about the arc's middle direction) and residual.
struct AngleResidual {
  double t, d;
};

/// The inliers of `fit` (weight != 0) as (angle, residual) in input order, into `items`
/// (room for every point); their count, and in `sorted` whether the angles come ascending.
std::size_t angleResiduals(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double ux, double uz,
                           AngleResidual* items, bool& sorted);

/// The positions of the points (inliers and outliers) whose angle about `c` from (ux, uz)
/// lies in [tlo, thi].
PointPositions keepAngleRange(const std::vector<Eigen::Vector2d>& pts, const Circle& c, double ux, double uz,
                              double tlo, double thi);

}  // namespace arc_detail
}  // namespace spherecal
