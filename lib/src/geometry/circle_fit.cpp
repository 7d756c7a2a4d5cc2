// SPDX-License-Identifier: BSD-3-Clause
// The circle fit (Liu 2021 eq. 4-8): input checks and the start, warm (a fit of a decimated
// subset) or cold (the algebraic fit). The pieces: circle_irls.cpp (the iterations, sigma
// policy and covariance), robust_weights.cpp (eq. 7-8), algebraic_fit.cpp,
// order_statistics.cpp, circle_passes.cpp.
#include "spherecal/geometry/circle_fit.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "circle_fit_internal.h"
#include "spherecal/error.h"

namespace spherecal {

using circle_detail::algebraicFit;
using circle_detail::checkPoints;
using circle_detail::fitFrom;

std::vector<double> circleResiduals(const std::vector<Eigen::Vector2d>& points, const Circle& c) {
  std::vector<double> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    d[i] = std::hypot(points[i].x() - c.x, points[i].y() - c.z) - c.r;
  return d;
}

namespace {

SPHERECAL_CLONES double sumOfSelfDifferences(const double* q, std::size_t m) {
  double bad = 0;
#pragma omp simd reduction(+ : bad)
  for (std::size_t k = 0; k < m; ++k) bad += q[k] - q[k];
  return bad;
}

}  // namespace

namespace circle_detail {

void checkPoints(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3)
    throw DegenerateData("circle fit: " + std::to_string(points.size()) +
                         " points, need at least 3");
  // v - v is 0 for a finite v and NaN for inf/NaN: one vectorized sum over all
  // coordinates tells whether any is not finite; only then is the culprit searched.
  const double bad = sumOfSelfDifferences(points.data()->data(), 2 * points.size());
  if (bad == 0) return;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      throw InvalidInput("circle fit: point " + std::to_string(i) + " is not finite");
}

[[noreturn]] void throwCollinear(std::size_t n) {
  throw DegenerateData("circle fit: the " + std::to_string(n) +
                       " points are collinear or coincident, no circle through them");
}

}  // namespace circle_detail

namespace {

void checkOptions(const CircleFitOptions& o) {
  if (!(o.tuning > 0) || !std::isfinite(o.tuning))
    throw InvalidInput("circle fit: tuning constant " + std::to_string(o.tuning) +
                       ", expected > 0");
  if (o.max_iterations < 0)
    throw InvalidInput("circle fit: max_iterations " + std::to_string(o.max_iterations) +
                       ", expected >= 0");
  if (!(o.tolerance > 0) || !(o.sigma_floor >= 0))
    throw InvalidInput("circle fit: tolerance and sigma_floor must be positive");
}

/// The warm start: a fit of every k-th point only (about kWarmPoints of them) brings the
/// circle and sigma to within a few standard errors of the full fit at a fraction of the
/// cost; the iteration on all points then needs only its last (Newton) steps. The estimator
/// is unchanged: the fixed point, sigma's self-consistency (eq. 8 on all points) and the
/// tolerance are those of the full data. Measured (bench/results/fit.md): 800-point arcs
/// with 5 % spikes, results within 1e-9 r of the cold start, 3 passes over all points
/// instead of ~7.
constexpr std::size_t kWarmPoints = 100;
constexpr double kWarmTolerance = 1e-4;  // ~ the subset's own statistical error, relative

double warmTolerance(const CircleFitOptions& o) { return std::max(o.tolerance, kWarmTolerance); }

bool warmFit(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& o,
             CircleFit& warm) {
  const std::size_t n = points.size();
  if (!o.robust || !o.geometric || o.max_iterations == 0 || n < 4 * kWarmPoints) return false;
  const std::size_t stride = n / kWarmPoints;
  thread_local std::vector<Eigen::Vector2d> sub;
  sub.clear();
  for (std::size_t i = stride / 2; i < n; i += stride) sub.push_back(points[i]);
  CircleFitOptions wo = o;
  wo.tolerance = warmTolerance(o);
  try {
    warm = fitFrom(sub.data(), sub.size(), algebraicFit(sub.data(), sub.size(), o.start, nullptr),
                   wo);
  } catch (const DegenerateData&) {
    return false;  // the subset is degenerate: start from all points
  }
  return warm.converged && 2 * warm.inliers >= sub.size();
}

}  // namespace

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  CircleFit warm;
  if (warmFit(points, options, warm))
    return fitFrom(points.data(), points.size(), warm.circle, options, &warm);
  return fitFrom(points.data(), points.size(),
                 algebraicFit(points.data(), points.size(), options.start, nullptr), options);
}

CircleFit CircleFitSeries::fit(double tolerance) {
  // fitCircle's steps; the warm start depends on the options only through warmTolerance, so
  // one made at the same warm tolerance is the one fitCircle would make now.
  CircleFitOptions o = options_;
  o.tolerance = tolerance;
  checkPoints(points_);
  checkOptions(o);
  if (warm_tolerance_ != warmTolerance(o)) {
    warm_ = CircleFit();
    warm_ok_ = warmFit(points_, o, warm_);
    warm_tolerance_ = warmTolerance(o);
  }
  if (warm_ok_) return fitFrom(points_.data(), points_.size(), warm_.circle, o, &warm_);
  return fitFrom(points_.data(), points_.size(), algebraicFit(points_.data(), points_.size(), o.start, nullptr), o);
}

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const Circle& initial,
                    const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  if (!std::isfinite(initial.x) || !std::isfinite(initial.z) || !(initial.r > 0) ||
      !std::isfinite(initial.r))
    throw InvalidInput("circle fit: initial circle (" + std::to_string(initial.x) + ", " +
                       std::to_string(initial.z) + ", r " + std::to_string(initial.r) +
                       ") is not a finite circle with r > 0");
  return fitFrom(points.data(), points.size(), initial, options);
}

}  // namespace spherecal
