// SPDX-License-Identifier: BSD-3-Clause
// The arc's order for the arc-end tests (arc_ends.cpp): the direction of the arc's middle,
// the inliers' angles about it, the angle window kept, and the residuals' lag correlation
// that widens both tests (residualCorrelation, arc_ends.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "arc_ends_internal.h"
#include "spherecal/error.h"
#include "spherecal/geometry/arc_ends.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace spherecal {
namespace {

/// A monotone stand-in for the angle of (x, y) = (along the apex direction, across it) in
/// (-2, 2], 0 at the apex: cheaper than atan2 and orders points the same way.
double pseudoAngle(double x, double y) {
  const double ay = std::abs(y);
  const double s = ay + std::abs(x);
  if (!(s > 0)) return 0.0;
  const double t = x >= 0 ? ay / s : 1.0 + (-x) / s;
  return y < 0 ? -t : t;
}  // biweight, Gaussian efficiency ~0.9 (bench: fit.md)

/// Real profiles' residuals are not white (on the labelled real set neighbouring
/// residuals correlate at ~0.75 along the arc, 0.19 still at lag 5, about what AR(1) with
/// rho = 0.75 gives), and a test that takes them as independent overstates its evidence:
/// with AR(1) residuals the variance of a mean of m of them is (1 + rho) / (1 - rho)
/// sigma^2 / m for m >> 1. lagCorrelation estimates rho; correlationFactor returns the square
/// root of that factor (>= 1), by which both end tests widen their standard errors, and
/// finalWiderFit (profile_fit.cpp) reads rho itself. rho comes from differences only, so that neither
/// a smooth misfit (the circle tilted by a ramp or end clusters: what the tests look for)
/// nor sigma inflated by contamination moves it: for AR(1), var(d_i+1 - d_i) =
/// 2 sigma^2 (1 - rho) and var of the second difference 2 sigma^2 (1 - rho)(3 - rho), so
/// rho = 3 - (s2 / s1)^2 with s1, s2 their rms. Moments, not medians: for independent
/// residuals of ANY distribution (spikes included) the ratio of the variances is exactly 3,
/// while the ratio of MAD-based sigmas is not (the simulator's `hard` apex spikes, 45 % of a
/// band, read rho ~ 0.8 with medians and left end clusters untrimmed). White noise gives
/// ~0; clamped to [0, 0.95]; 0 below kMinCorrelationResiduals residuals.
/// `d`: residuals in arc order.
constexpr std::size_t kMinCorrelationResiduals = 40;
double lagCorrelation(const double* d, std::size_t n) {
  if (n < kMinCorrelationResiduals) return 0.0;
  // Both sums in one pass, no buffers (finalWiderFit calls this on every profile); each is
  // accumulated in index order, as by a loop of its own.
  double ss1 = 0, ss2 = 0;
  std::size_t i = 0;
  for (; i + 2 < n; ++i) {
    const double d1 = d[i + 1] - d[i];
    ss1 += d1 * d1;
    const double d2 = d[i + 2] - 2 * d[i + 1] + d[i];
    ss2 += d2 * d2;
  }
  for (; i + 1 < n; ++i) {
    const double d1 = d[i + 1] - d[i];
    ss1 += d1 * d1;
  }
  const double s1 = std::sqrt(ss1 / static_cast<double>(n - 1)), s2 = std::sqrt(ss2 / static_cast<double>(n - 2));
  if (!(s1 > 0)) return 0.0;
  return std::clamp(3.0 - (s2 * s2) / (s1 * s1), 0.0, 0.95);
}

}  // namespace

namespace arc_detail {

/// sqrt((1 + rho) / (1 - rho)) with rho = lagCorrelation(d, n): the end tests' widening.
/// Measured (bench/results/realdata.md): with it, Best given the sphere-labelled real arcs
/// alone cuts 0.0-0.1 % of them (66.6 % of the train split without it).
double correlationFactor(const double* d, std::size_t n) {
  const double rho = lagCorrelation(d, n);
  return std::sqrt((1.0 + rho) / (1.0 - rho));
}

/// The direction angles are measured from: from the circle's centre to the middle of the arc
/// its inliers cover (the mean of their unit directions), so that angles never wrap inside
/// the arc and "the ends" of the angle order are the arc's ends. Before, this was the
/// centre-to-origin direction -c, which points at the arc only when the scanner frame's
/// origin lies well outside the sphere on the sensor's side. Neither data set we measure has
/// that: in the labelled real set z grows towards the sensor (the arcs face away from the
/// origin: the cut fell in the middle of every arc, and both end tests looked at the apex),
/// and in our simulator the origin is within a few mm of the section centre (957 of the
/// accuracy bench's fits had their arc on the far side of -c). False when the inliers give
/// no direction.
bool arcDirection(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double& ux, double& uz) {
  const Circle& c = fit.circle;
  double sx = 0, sz = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z, rho = std::sqrt(dx * dx + dz * dz);
    if (rho > 0) sx += dx / rho, sz += dz / rho;
  }
  const double an = std::sqrt(sx * sx + sz * sz);
  if (!(an > 0) || !std::isfinite(an)) return false;
  ux = sx / an;
  uz = sz / an;
  return true;
}

/// The inliers of `fit` (weight != 0) as (angle, residual) in input order, into `items`
/// (room for every point); their count, and in `sorted` whether the angles come ascending.
std::size_t angleResiduals(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double ux, double uz,
                           AngleResidual* items, bool& sorted) {
  const Circle& c = fit.circle;
  // The inliers in input order, compacted branch-free (outliers are scattered at random:
  // a branch per point mispredicts), and whether their angles already come sorted.
  sorted = true;
  double last_t = -std::numeric_limits<double>::infinity();
  std::size_t m = 0;
  auto keep = [&](double t, double d, double w) {
    const bool in = w != 0;
    items[m] = {t, d};
    sorted &= !in | (t >= last_t);
    last_t = in ? t : last_t;
    m += static_cast<std::size_t>(in);
  };
  std::size_t i = 0;
#if defined(__SSE2__)
  // Two points per instruction, bit-identical to pseudoAngle and the scalar residual (same
  // operations, correctly rounded division and sqrt); selections by mask instead of
  // branches.
  {
    const __m128d cx = _mm_set1_pd(c.x), cz = _mm_set1_pd(c.z), cr = _mm_set1_pd(c.r);
    const __m128d vux = _mm_set1_pd(ux), vuz = _mm_set1_pd(uz);
    const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0), sign = _mm_set1_pd(-0.0);
    const double* q = pts.data()->data();
    alignas(16) double tt[2], dd[2];
    for (; i + 2 <= pts.size(); i += 2) {
      const __m128d a = _mm_loadu_pd(q + 2 * i), b = _mm_loadu_pd(q + 2 * i + 2);
      const __m128d dx = _mm_sub_pd(_mm_unpacklo_pd(a, b), cx);
      const __m128d dz = _mm_sub_pd(_mm_unpackhi_pd(a, b), cz);
      const __m128d x = _mm_add_pd(_mm_mul_pd(dx, vux), _mm_mul_pd(dz, vuz));
      const __m128d y = _mm_sub_pd(_mm_mul_pd(vux, dz), _mm_mul_pd(vuz, dx));
      const __m128d ay = _mm_andnot_pd(sign, y);
      const __m128d s = _mm_add_pd(ay, _mm_andnot_pd(sign, x));
      const __m128d xpos = _mm_cmpge_pd(x, zero);
      const __m128d num = _mm_or_pd(_mm_and_pd(xpos, ay), _mm_andnot_pd(xpos, _mm_xor_pd(sign, x)));
      const __m128d qv = _mm_div_pd(num, s);
      __m128d t = _mm_or_pd(_mm_and_pd(xpos, qv), _mm_andnot_pd(xpos, _mm_add_pd(one, qv)));
      t = _mm_xor_pd(t, _mm_and_pd(_mm_cmplt_pd(y, zero), sign));
      t = _mm_and_pd(t, _mm_cmpgt_pd(s, zero));
      _mm_store_pd(tt, t);
      _mm_store_pd(dd, _mm_sub_pd(_mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dz, dz))), cr));
      keep(tt[0], dd[0], fit.weights[i]);
      keep(tt[1], dd[1], fit.weights[i + 1]);
    }
  }
#endif
  for (; i < pts.size(); ++i) {
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    keep(pseudoAngle(dx * ux + dz * uz, ux * dz - uz * dx), std::sqrt(dx * dx + dz * dz) - c.r,
         fit.weights[i]);
  }
  return m;
}

/// The positions of the points (inliers and outliers) whose angle about `c` from (ux, uz)
/// lies in [tlo, thi].
PointPositions keepAngleRange(const std::vector<Eigen::Vector2d>& pts, const Circle& c, double ux, double uz,
                              double tlo, double thi) {
  PointPositions kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    const double t = pseudoAngle(dx * ux + dz * uz, ux * dz - uz * dx);
    if (t >= tlo && t <= thi) kept.push_back(static_cast<std::int32_t>(i));
  }
  return kept;
}

}  // namespace arc_detail

using arc_detail::arcDirection;

double residualCorrelation(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit) {
  SPHERECAL_ASSERT(fit.weights.size() == pts.size());
  const Circle& c = fit.circle;
  static thread_local std::vector<double> dv;  // no allocation per call once warm
  dv.resize(pts.size());
  // The inliers' residuals in input order, and whether that order runs along the arc: the
  // direction from the centre turns the same way from each inlier to the next (which proves
  // the order for arcs under 180 degrees, what a sensor sees of a sphere). Profiles come
  // ordered along the laser line, so the common path needs no angle and no sort.
  std::size_t m = 0;
  double px = 0, pz = 0;
  int turn = 0;
  bool ordered = true;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    dv[m] = std::sqrt(dx * dx + dz * dz) - c.r;
    if (m > 0) {
      const double cross = px * dz - pz * dx;
      const int s = (cross > 0) - (cross < 0);
      if (turn == 0) turn = s;
      ordered &= s == 0 || s == turn;
    }
    px = dx;
    pz = dz;
    ++m;
  }
  if (m < kMinCorrelationResiduals) return 0.0;
  if (!ordered) {  // shuffled input: the residuals above, reordered by angle about the arc's middle
    double ux = 0, uz = 0;
    if (!arcDirection(pts, fit, ux, uz)) return 0.0;
    static thread_local std::vector<std::pair<double, double>> items;  // (angle, residual)
    items.clear();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (fit.weights[i] == 0) continue;
      const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
      items.emplace_back(pseudoAngle(dx * ux + dz * uz, ux * dz - uz * dx), dv[items.size()]);
    }
    std::sort(items.begin(), items.end(),
              [](const std::pair<double, double>& a, const std::pair<double, double>& b) { return a.first < b.first; });
    for (std::size_t k = 0; k < items.size(); ++k) dv[k] = items[k].second;
  }
  return lagCorrelation(dv.data(), m);
}

}  // namespace spherecal
