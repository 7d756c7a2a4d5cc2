// SPDX-License-Identifier: BSD-3-Clause
// Best's arc-end tests: the region-mean drift trimming and the end-ramp matched
// filter, with the residual-correlation factor that widens both and the arc's direction that
// orders the points.
#include "spherecal/geometry/arc_ends.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "spherecal/error.h"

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
  // Sums in one pass each, no buffers (finalWiderFit calls this on every profile).
  double ss1 = 0, ss2 = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double d1 = d[i + 1] - d[i];
    ss1 += d1 * d1;
  }
  for (std::size_t i = 0; i + 2 < n; ++i) {
    const double d2 = d[i + 2] - 2 * d[i + 1] + d[i];
    ss2 += d2 * d2;
  }
  const double s1 = std::sqrt(ss1 / static_cast<double>(n - 1)), s2 = std::sqrt(ss2 / static_cast<double>(n - 2));
  if (!(s1 > 0)) return 0.0;
  return std::clamp(3.0 - (s2 * s2) / (s1 * s1), 0.0, 0.95);
}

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

/// An inlier's angle (pseudoAngle about the arc's middle direction) and residual.
struct AngleResidual {
  double t, d;
};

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

/// trimEndRamp's view of an inlier: angle, residual and d(residual)/d(x_c, z_c, r).
struct RampItem {
  double t, d;
  Eigen::Vector3d J;
};

/// The template's scan over one end of `items` (sorted by angle; `upper`: the end at larger
/// angle): the largest |z| with its length L, and the longest L scanned. `A_ldlt`, `Aib`: the
/// circle's normal equations and A^-1 b; `scale`: the widened sigma.
struct RampScan {
  double best_z = 0, best_l = 0, last_l = 0;
};
RampScan scanRampEnd(const std::vector<RampItem>& items, bool upper, const Eigen::LDLT<Eigen::Matrix3d>& A_ldlt,
                     const Eigen::Vector3d& Aib, double scale) {
  RampScan out;
  const std::size_t n = items.size();
  const double span = items.back().t - items.front().t;
  const double t_end = upper ? items.back().t : items.front().t;
  double S[5] = {0, 0, 0, 0, 0}, D[3] = {0, 0, 0};
  Eigen::Vector3d C[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  for (std::size_t j = 0; j < n; ++j) {
    const RampItem& q = items[upper ? n - 1 - j : j];
    const double s = std::abs(q.t - t_end);
    if (s > span / 3) break;
    if (j >= 10 && s > 0) {  // template over the j points nearer the end, L = s
      const double l1 = 1 / s, l2 = l1 * l1;
      const double gd = D[0] - 2 * l1 * D[1] + l2 * D[2];
      const double gg = S[0] - 4 * l1 * S[1] + 6 * l2 * S[2] - 4 * l2 * l1 * S[3] + l2 * l2 * S[4];
      const Eigen::Vector3d cg = C[0] - 2 * l1 * C[1] + l2 * C[2];
      const double var = gg - cg.dot(A_ldlt.solve(cg));
      if (var > 0) {
        const double z = (gd - cg.dot(Aib)) / (scale * std::sqrt(var));
        if (std::abs(z) > std::abs(out.best_z)) out.best_z = z, out.best_l = s;
        out.last_l = s;
      }
    }
    double sk = 1;
    for (int k = 0; k < 5; ++k) {
      S[k] += sk;
      if (k < 3) D[k] += q.d * sk, C[k] += sk * q.J;
      sk *= s;
    }
  }
  return out;
}

}  // namespace

/// Trims arc ends whose residuals drift one-sidedly (the smooth ramps of real profiles):
/// the inliers, ordered by angle, are cut into segments; from each end, segments whose mean
/// residual is significant (> 3.5 standard errors and > sigma/6 over the widest such outer
/// region) are dropped. Returns the positions (into `pts`) of the kept points, or empty when nothing was dropped.
/// `margin` <= 1 scales both significance thresholds (and the 60-inlier minimum up): with
/// margin < 1 a non-empty result means "a drift is or may be there", used to decide whether
/// a fit at a coarser tolerance is clearly free of drift.
PointPositions trimDriftingEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit,
                              double margin, bool correlated) {
  const Circle& c = fit.circle;
  double ux = 0, uz = 0;  // the arc's middle direction
  if (!arcDirection(pts, fit, ux, uz)) return {};
  static thread_local std::vector<AngleResidual> items;  // no allocation per call once warm
  if (items.size() < pts.size()) items.resize(pts.size());
  bool sorted = true;
  const std::size_t n = angleResiduals(pts, fit, ux, uz, items.data(), sorted);
  if (!(fit.sigma > 0)) return {};
  if (double(n) < 60.0 / margin) {
    PointPositions all;
    if (margin < 1) {
      all.resize(pts.size());
      for (std::size_t k = 0; k < pts.size(); ++k) all[k] = static_cast<std::int32_t>(k);
    }
    return all;
  }
  if (!sorted)  // profiles usually come ordered along the line
    std::sort(items.begin(), items.begin() + n,
              [](const AngleResidual& a, const AngleResidual& b) { return a.t < b.t; });
  const std::size_t seg = std::max<std::size_t>(10, n / 40);
  double corr = 1.0;  // white-noise thresholds when !correlated
  if (correlated) {
    static thread_local std::vector<double> dv;
    dv.resize(n);
    for (std::size_t k = 0; k < n; ++k) dv[k] = items[k].d;
    corr = correlationFactor(dv.data(), n);
  }
  auto significant = [&](std::size_t begin, std::size_t end) {
    double m = 0;
    for (std::size_t k = begin; k < end; ++k) m += items[k].d;
    m /= static_cast<double>(end - begin);
    return std::abs(m) > margin * 3.5 * corr * fit.sigma / std::sqrt(double(end - begin)) &&
           std::abs(m) > margin * 0.15 * fit.sigma;
  };
  // The widest outer region (up to a third of the arc) whose mean residual is significant:
  // a ramp's gentle start is invisible per segment but not over the whole region.
  std::size_t lo = 0, hi = n;
  for (std::size_t j = seg; j <= n / 3; j += seg)
    if (significant(0, j)) lo = j;
  for (std::size_t j = seg; j <= n / 3; j += seg)
    if (significant(n - j, n)) hi = n - j;
  if (lo == 0 && hi == n) return {};
  // Keep the points (inliers and outliers) inside the retained angular range.
  return keepAngleRange(pts, c, ux, uz, items[lo].t, items[hi - 1].t);
}

/// One-sided end ramps (real profiles drift smoothly away from the circle over the last
/// 20-30 degrees of an end): a matched filter on the inliers of `fit`. For each end and
/// each candidate length L (from that end's last inlier to another inlier, at least 10
/// inliers, at most a third of the inliers' angular span), the template
/// g(s) = (1 - s/L)^2 for s < L (s: angle from the end; zero slope where the ramp starts) is
/// added as a fourth regressor to the circle's linearized model d ~ J delta; its t statistic
/// is z(L) = g^T P d / (sigma sqrt(g^T P g)), P projecting out J (x_c, z_c, r), computed for
/// every L from prefix sums of s^k, d s^k and J s^k in one pass per end. For the true shape,
/// E z(L) is largest at the ramp's length (Cauchy-Schwarz), so argmax |z| estimates where the
/// ramp starts, which the region-mean test (trimDriftingEnds) cannot: the mean over any
/// region containing a ramp stays significant, so that test trimmed ~13 degrees too much.
/// The end with the larger |z| above kRampZ is trimmed (one end per call: the circle absorbs
/// part of a ramp, which tilts the residuals of the other end); the caller refits and calls
/// again. Returns the positions of the kept points, or empty when no ramp is significant.
///
/// Not a ramp, so nothing is trimmed: the stronger end's |z| peaks at the longest admissible
/// L (the misfit grows beyond a third of the arc: the template does not fit, and its "length"
/// is only the search limit) while the other end is significant too. That is a circle pulled
/// by contamination at both ends (the simulator's end clusters, ~15 % of a short arc each,
/// scatter inflating sigma ~6x so that all are inliers): trimming one end then left the other
/// end's cluster to the refit, which absorbed it (paper seed 17, verify profile 23: the
/// section circle 0.88 mm off, verify residual 0.96 mm). The region-mean trimming below
/// removes both ends together, as before the ramp step. On one-sided ramps the ramp end's
/// peak is inside the range and the pinned end is the tilted other end (80 of 160 calls on
/// the ramp test), so those trims still happen.
PointPositions trimEndRamp(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit) {
  // Measured null distribution of max |z| over both ends and all L, on arcs without ramps
  // (+-75 deg, noise 0.01 mm, 5 % spikes; 2000 arcs of 800 points, 1000 of 200, 300 of
  // 3200): 99 % quantile 3.0-3.4, above 4 in 0.1-0.3 % of the profiles (the scan over L acts
  // like ~4 independent tests per end: 2 x 4 x P(|N| > 4) = 5e-4). The tests' 8-sigma
  // ramps give z ~ 15, 2-sigma ramps over 35 deg ~ 4-5.
  constexpr double kRampZ = 4.0;
  // Fraction of the detected length that is trimmed. Within the first 20 % of the template
  // the offset is <= 4 % of the ramp's amplitude; those points carry more information than
  // bias. Measured (seeds disjoint from the tests', ramps of 15/25/35 deg and 2-20 sigma,
  // and the everything-at-once arc), RMS error over clean-data error: 0.94-0.99 at 0.8,
  // 0.93-1.07 over 0.75-0.9, up to 1.06 at 1.0 (the whole template) and 1.13 at 0.7.
  constexpr double kRampTrimFraction = 0.8;
  const Circle& c = fit.circle;
  double ux = 0, uz = 0;  // the arc's middle direction
  if (!(fit.sigma > 0) || !arcDirection(pts, fit, ux, uz)) return {};
  auto angle = [&](const Eigen::Vector2d& p) {
    const double dx = p.x() - c.x, dz = p.y() - c.z;
    return std::atan2(ux * dz - uz * dx, dx * ux + dz * uz);
  };
  static thread_local std::vector<RampItem> items;
  items.clear();
  items.reserve(pts.size());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    const double rho = std::sqrt(dx * dx + dz * dz);
    if (!(rho > 0)) continue;
    RampItem q{angle(pts[i]), rho - c.r, Eigen::Vector3d(-dx / rho, -dz / rho, -1.0)};
    A.noalias() += q.J * q.J.transpose();
    b += q.d * q.J;
    items.push_back(q);
  }
  const std::size_t n = items.size();
  if (n < 60) return {};  // as trimDriftingEnds: < 20 inliers per third of the arc
  if (!std::is_sorted(items.begin(), items.end(),
                      [](const RampItem& x, const RampItem& y) { return x.t < y.t; }))
    std::sort(items.begin(), items.end(), [](const RampItem& x, const RampItem& y) { return x.t < y.t; });
  double corr;  // correlated residuals: the standard error widened (correlationFactor)
  {
    static thread_local std::vector<double> dv;
    dv.resize(n);
    for (std::size_t k = 0; k < n; ++k) dv[k] = items[k].d;
    corr = correlationFactor(dv.data(), n);
  }
  const Eigen::LDLT<Eigen::Matrix3d> A_ldlt(A);
  if (A_ldlt.info() != Eigen::Success) return {};
  const Eigen::Vector3d Aib = A_ldlt.solve(b);
  // [0]: the end at larger angle, [1]: the other.
  const RampScan ends[2] = {scanRampEnd(items, true, A_ldlt, Aib, corr * fit.sigma),
                            scanRampEnd(items, false, A_ldlt, Aib, corr * fit.sigma)};
  const double best_z[2] = {ends[0].best_z, ends[1].best_z}, best_l[2] = {ends[0].best_l, ends[1].best_l};
  const double last_l[2] = {ends[0].last_l, ends[1].last_l};
  const int e = std::abs(best_z[0]) >= std::abs(best_z[1]) ? 0 : 1;
  if (!(std::abs(best_z[e]) > kRampZ)) return {};
  if (best_l[e] >= last_l[e] && std::abs(best_z[1 - e]) > kRampZ) return {};
  const double cut = kRampTrimFraction * best_l[e];
  const double tlo = items.front().t + (e == 1 ? cut : 0);
  const double thi = items.back().t - (e == 0 ? cut : 0);
  // Keep the points (inliers and outliers) inside the retained angular range.
  PointPositions kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (const double t = angle(pts[i]); t >= tlo && t <= thi) kept.push_back(static_cast<std::int32_t>(i));
  return kept;
}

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
