// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The arc-end statistics of a circle fit (lib/src/geometry/arc_ends.cpp, arc_order.cpp): the
/// region-mean drift test, the end-ramp matched filter and the residuals' lag correlation
/// that widens both. fitProfile's trim stage runs them on its plane points; ArcEndTrim
/// (filters/arc_end_trim.h) is the same test as a pcl::FilterIndices.
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// Positions into a point vector (ascending); the same type as pcl::Indices.
using PointPositions = std::vector<std::int32_t>;

/// Trims arc ends whose residuals drift one-sidedly (region-mean test, widened by the
/// residuals' correlation when `correlated`). `fit.weights[i]` belongs to `pts[i]`. Returns
/// the positions in `pts` of the kept points (ascending), or empty when nothing was
/// dropped. `margin` < 1 lowers the thresholds (a non-empty result: "a drift may be there").
PointPositions trimDriftingEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit,
                                double margin = 1.0, bool correlated = true);

/// Whether trimDriftingEnds(pts, fit, margin, correlated) would return a non-empty result,
/// without gathering the kept positions: the same decision, bit for bit (fitProfile's test of
/// its coarse fit needs only that).
bool driftsAtEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double margin = 1.0,
                  bool correlated = true);

/// One-sided end ramps by a matched filter on the inliers of `fit`; trims one end per call.
/// The positions of the kept points (ascending), or empty when no ramp is significant.
PointPositions trimEndRamp(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit);

/// The lag-1 correlation of the residuals of `fit`'s inliers (weight != 0) in arc order,
/// from their first and second differences (robust to contamination and to a smooth misfit;
/// arc_order.cpp): ~0 for white noise, 0.74 +- 0.07 for AR(1) at 0.75 (800 points about a
/// tuning-4 fit), 0.95 on most labelled real arcs; in [0, 0.95]; 0 below 40 inliers. Points in
/// any order (a shuffled profile is ordered by angle first).
double residualCorrelation(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit);

/// An angle in radians wrapped to (-pi, pi].
inline double wrapAngle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

/// An angular window about a circle's centre (ArcTrim's cut, filters/arc_trim.h): a point's
/// angle is measured from the apex direction and wrapped to (-pi, pi]; it is kept when in
/// [lo, hi] and, with band > 0, not within band of the apex.
struct ArcCut {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double apex = 0;        ///< direction from the centre to the apex, radians
  double lo = 0, hi = 0;  ///< the kept angles, radians
  double band = 0;        ///< radians; 0: no band

  double angle(double x, double z) const { return wrapAngle(std::atan2(z - centre.y(), x - centre.x()) - apex); }
  bool keeps(double x, double z) const {
    const double t = angle(x, z);
    return t >= lo && t <= hi && !(band > 0 && std::abs(t) < band);
  }
};

/// The window within max_angle_deg of the apex, the direction from `circle`'s centre
/// towards `sensor` (the lit side), without the apex_band_deg about it. Degrees in, radians
/// kept.
inline ArcCut arcCutAboutApex(const Circle& circle, const Eigen::Vector2d& sensor, double max_angle_deg,
                              double apex_band_deg) {
  ArcCut cut;
  cut.centre = Eigen::Vector2d(circle.x, circle.z);
  cut.apex = std::atan2(sensor.y() - cut.centre.y(), sensor.x() - cut.centre.x());
  const double deg = M_PI / 180.0;
  cut.lo = -max_angle_deg * deg;
  cut.hi = max_angle_deg * deg;
  cut.band = apex_band_deg * deg;
  return cut;
}

}  // namespace spherecal
