// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/profile_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <pcl/sample_consensus/ransac.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"

namespace spherecal {

namespace {

/// Noise scale independent of any model: a profile is a function z(x) along the line, so
/// second differences of z over x-sorted points are ~ sqrt(6) sigma where the arc is
/// smooth; their median ignores the steep ends and the jumps to the background.
double localNoise(const std::vector<Eigen::Vector2d>& pts) {
  std::vector<Eigen::Vector2d> s = pts;
  std::sort(s.begin(), s.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
  std::vector<double> dd;
  dd.reserve(s.size());
  for (std::size_t i = 1; i + 1 < s.size(); ++i)
    dd.push_back(s[i - 1].y() - 2 * s[i].y() + s[i + 1].y());
  return robustSigma(dd) / std::sqrt(6.0);
}

double spread(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d lo = pts.front(), hi = pts.front();
  for (const Eigen::Vector2d& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

/// Circle by our Tukey model inside PCL RANSAC, for profiles with heavy background.
/// Returns the points within the consensus band of the refined circle.
bool sacCircle(const std::vector<Eigen::Vector2d>& pts, double threshold, double R, Circle& out,
               std::vector<Eigen::Vector2d>& band_points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(pts.size());
  for (const Eigen::Vector2d& p : pts)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), 0.0f, static_cast<float>(p.y())));
  auto model = pcl::make_shared<SampleConsensusModelTukeyCircle<pcl::PointXYZ>>(cloud);
  if (R > 0) model->setRadiusLimits(0.02 * R, 1.2 * R);
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, threshold);
  ransac.setMaxIterations(2000);
  ransac.setProbability(0.999);
  if (!ransac.computeModel()) return false;
  Eigen::VectorXf coeffs, refined;
  ransac.getModelCoefficients(coeffs);
  pcl::Indices inliers;
  ransac.getInliers(inliers);
  model->optimizeModelCoefficients(inliers, coeffs, refined);
  out = Circle{refined[0], refined[1], refined[2]};
  // A generous band around the refined circle: the final Tukey fit decides.
  pcl::Indices band;
  model->selectWithinDistance(refined, 3.0 * threshold, band);
  band_points.clear();
  for (pcl::index_t i : band) band_points.push_back(pts[i]);
  return band_points.size() >= 3;
}

constexpr double kBestTuning = 4.0;
constexpr int kPaperIterations = 1000;

/// A monotone stand-in for the angle of (x, y) = (along the apex direction, across it) in
/// (-2, 2], 0 at the apex: cheaper than atan2 and orders points the same way.
double pseudoAngle(double x, double y) {
  const double ay = std::abs(y);
  const double s = ay + std::abs(x);
  if (!(s > 0)) return 0.0;
  const double t = x >= 0 ? ay / s : 1.0 + (-x) / s;
  return y < 0 ? -t : t;
}  // biweight, Gaussian efficiency ~0.9 (bench: fit.md)

/// Real profiles' residuals are not white (issue 10: on the labelled real set neighbouring
/// residuals correlate at ~0.75 along the arc, 0.19 still at lag 5, about what AR(1) with
/// rho = 0.75 gives), and a test that takes them as independent overstates its evidence:
/// with AR(1) residuals the variance of a mean of m of them is (1 + rho) / (1 - rho)
/// sigma^2 / m for m >> 1. This returns the square root of that factor (>= 1), by which both
/// end tests widen their standard errors. rho comes from differences only, so that neither
/// a smooth misfit (the circle tilted by a ramp or end clusters: what the tests look for)
/// nor sigma inflated by contamination moves it: for AR(1), var(d_i+1 - d_i) =
/// 2 sigma^2 (1 - rho) and var of the second difference 2 sigma^2 (1 - rho)(3 - rho), so
/// rho = 3 - (s2 / s1)^2 with s1, s2 their rms. Moments, not medians: for independent
/// residuals of ANY distribution (spikes included) the ratio of the variances is exactly 3,
/// while the ratio of MAD-based sigmas is not (the simulator's `hard` apex spikes, 45 % of a
/// band, read rho ~ 0.8 with medians and left end clusters untrimmed). White noise gives
/// ~0; clamped to [0, 0.95].
/// `d`: residuals in arc order. Measured (bench/results/realdata.md): with it, Best given the
/// sphere-labelled real arcs alone cuts 0.0-0.1 % of them (was 66.6 % on the train split).
double correlationFactor(const double* d, std::size_t n) {
  if (n < 40) return 1.0;
  static thread_local std::vector<double> d1, d2;
  d1.clear();
  d2.clear();
  for (std::size_t i = 0; i + 1 < n; ++i) d1.push_back(d[i + 1] - d[i]);
  for (std::size_t i = 0; i + 2 < n; ++i) d2.push_back(d[i + 2] - 2 * d[i + 1] + d[i]);
  auto rms = [](const std::vector<double>& v) {
    double ss = 0;
    for (double x : v) ss += x * x;
    return std::sqrt(ss / static_cast<double>(v.size()));
  };
  const double s1 = rms(d1), s2 = rms(d2);
  if (!(s1 > 0)) return 1.0;
  const double rho = std::clamp(3.0 - (s2 * s2) / (s1 * s1), 0.0, 0.95);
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

/// Trims arc ends whose residuals drift one-sidedly (the smooth ramps of real profiles):
/// the inliers, ordered by angle, are cut into segments; from each end, segments whose mean
/// residual is significant (> 3.5 standard errors and > sigma/6 over the widest such outer
/// region) are dropped. Returns the kept points, or empty when nothing was dropped.
/// `margin` <= 1 scales both significance thresholds (and the 60-inlier minimum up): with
/// margin < 1 a non-empty result means "a drift is or may be there", used to decide whether
/// a fit at a coarser tolerance is clearly free of drift.
std::vector<Eigen::Vector2d> trimDriftingEnds(const std::vector<Eigen::Vector2d>& pts,
                                              const CircleFit& fit, double margin = 1.0,
                                              bool correlated = true) {
  const Circle& c = fit.circle;
  double ux = 0, uz = 0;  // the arc's middle direction
  if (!arcDirection(pts, fit, ux, uz)) return {};
  struct Item {
    double t, d;
  };
  static thread_local std::vector<Item> items;  // no allocation per call once warm
  if (items.size() < pts.size()) items.resize(pts.size());
  // The inliers in input order, compacted branch-free (outliers are scattered at random:
  // a branch per point mispredicts), and whether their angles already come sorted.
  bool sorted = true;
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
  const std::size_t n = m;
  if (!(fit.sigma > 0)) return {};
  if (double(n) < 60.0 / margin) return margin < 1 ? pts : std::vector<Eigen::Vector2d>{};
  if (!sorted)  // profiles usually come ordered along the line
    std::sort(items.begin(), items.begin() + n,
              [](const Item& a, const Item& b) { return a.t < b.t; });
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
  const double tlo = items[lo].t, thi = items[hi - 1].t;
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    const double t = pseudoAngle(dx * ux + dz * uz, ux * dz - uz * dx);
    if (t >= tlo && t <= thi) kept.push_back(pts[i]);
  }
  return kept;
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
/// again. Returns the kept points, or empty when no ramp is significant.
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
std::vector<Eigen::Vector2d> trimEndRamp(const std::vector<Eigen::Vector2d>& pts,
                                         const CircleFit& fit) {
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
  struct Item {
    double t, d;
    Eigen::Vector3d J;  // d(residual)/d(x_c, z_c, r)
  };
  static thread_local std::vector<Item> items;
  items.clear();
  items.reserve(pts.size());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    const double rho = std::sqrt(dx * dx + dz * dz);
    if (!(rho > 0)) continue;
    Item q{angle(pts[i]), rho - c.r, Eigen::Vector3d(-dx / rho, -dz / rho, -1.0)};
    A.noalias() += q.J * q.J.transpose();
    b += q.d * q.J;
    items.push_back(q);
  }
  const std::size_t n = items.size();
  if (n < 60) return {};  // as trimDriftingEnds: < 20 inliers per third of the arc
  if (!std::is_sorted(items.begin(), items.end(),
                      [](const Item& x, const Item& y) { return x.t < y.t; }))
    std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) { return x.t < y.t; });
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
  const double span = items.back().t - items.front().t;
  double best_z[2] = {0, 0}, best_l[2] = {0, 0};  // [0]: the end at larger angle
  double last_l[2] = {0, 0};                         // the longest L scanned
  for (int e = 0; e < 2; ++e) {
    const double t_end = e == 0 ? items.back().t : items.front().t;
    double S[5] = {0, 0, 0, 0, 0}, D[3] = {0, 0, 0};
    Eigen::Vector3d C[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                            Eigen::Vector3d::Zero()};
    for (std::size_t j = 0; j < n; ++j) {
      const Item& q = items[e == 0 ? n - 1 - j : j];
      const double s = std::abs(q.t - t_end);
      if (s > span / 3) break;
      if (j >= 10 && s > 0) {  // template over the j points nearer the end, L = s
        const double l1 = 1 / s, l2 = l1 * l1;
        const double gd = D[0] - 2 * l1 * D[1] + l2 * D[2];
        const double gg = S[0] - 4 * l1 * S[1] + 6 * l2 * S[2] - 4 * l2 * l1 * S[3] + l2 * l2 * S[4];
        const Eigen::Vector3d cg = C[0] - 2 * l1 * C[1] + l2 * C[2];
        const double var = gg - cg.dot(A_ldlt.solve(cg));
        if (var > 0) {
          const double z = (gd - cg.dot(Aib)) / (corr * fit.sigma * std::sqrt(var));
          if (std::abs(z) > std::abs(best_z[e])) best_z[e] = z, best_l[e] = s;
          last_l[e] = s;
        }
      }
      double sk = 1;
      for (int k = 0; k < 5; ++k) {
        S[k] += sk;
        if (k < 3) D[k] += q.d * sk, C[k] += sk * q.J;
        sk *= s;
      }
    }
  }
  const int e = std::abs(best_z[0]) >= std::abs(best_z[1]) ? 0 : 1;
  if (!(std::abs(best_z[e]) > kRampZ)) return {};
  if (best_l[e] >= last_l[e] && std::abs(best_z[1 - e]) > kRampZ) return {};
  const double cut = kRampTrimFraction * best_l[e];
  const double tlo = items.front().t + (e == 1 ? cut : 0);
  const double thi = items.back().t - (e == 0 ? cut : 0);
  // Keep the points (inliers and outliers) inside the retained angular range.
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(pts.size());
  for (const Eigen::Vector2d& p : pts) {
    const double t = angle(p);
    if (t >= tlo && t <= thi) kept.push_back(p);
  }
  return kept;
}


std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return std::string(buf);
}

/// The final circle must be the sphere's: a refit after SAC or trimming can slide onto the
/// background plate (a straight profile: r grows without bound) or a small cluster, and an
/// unsegmented fit (the paper's) of a profile with background converges nowhere or onto a
/// circle several R wide. Such a profile is rejected with the reason, never reported.
/// `scale`: the extent of the given points; `used`: the points entering the final fit.
void requireSphereSection(const CircleFit& fit, std::size_t used, double scale, double R,
                          const char* method) {
  const std::string who = std::string("profile fit") + (method ? std::string(" (") + method + ")" : "");
  if (fit.inliers < 3)
    throw DegenerateData(who + ": " + std::to_string(fit.inliers) + " inliers left, need at least 3");
  const Circle& fc = fit.circle;
  if (!std::isfinite(fc.x) || !std::isfinite(fc.z) || !std::isfinite(fc.r))
    throw DegenerateData(who + ": the fitted circle is not finite");
  if (R > 0 && fc.r > 1.2 * R)
    throw DegenerateData(who + ": fitted section radius " + num(fc.r) +
                         " mm is implausible for sphere radius " + num(R) + " mm (" +
                         num(fc.r / R) + " R > 1.2 R: background plate or a straight profile?)");
  // Best: a section of a sphere cannot be wider than the sphere. 3 % of R leaves room for a
  // certificate that differs from what the scanner sees (a radius offset of size, or a
  // nominal radius when it is estimated) and 4 standard deviations for the noise. A RANSAC
  // circle through the background plate and a few sphere points otherwise passed with
  // r = 1.1-1.2 R (test MostlyBackgroundIsRejectedNotReported).
  const double sd_r = std::sqrt(std::max(0.0, fit.covariance(2, 2)));
  if (!method && R > 0 && fc.r > 1.03 * R + 4 * sd_r)
    throw DegenerateData(who + ": fitted section radius " + num(fc.r) + " mm +- " + num(sd_r) +
                         " exceeds the sphere radius " + num(R) +
                         " mm: not a section of the sphere (background plate?)");
  if (!(fc.r < 10 * scale))
    throw DegenerateData(who + ": fitted radius " + num(fc.r) + " mm is " + num(fc.r / scale) +
                         "x the profile's extent " + num(scale) +
                         " mm: an almost straight profile, not a sphere section");
  const double inlier_fraction = double(fit.inliers) / double(used);
  if (inlier_fraction < 0.5)
    throw DegenerateData(who + ": only " + std::to_string(fit.inliers) + " of " +
                         std::to_string(used) +
                         " points fit the circle (need half): no clear sphere section");
}

}  // namespace

ProfileFitResult fitProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud,
                            const ProfileFitOptions& options) {
  if (options.sphere_radius < 0 || !std::isfinite(options.sphere_radius))
    throw InvalidInput("profile fit: sphere radius " + std::to_string(options.sphere_radius) +
                       ", expected >= 0");
  if (!(options.final_tuning == 0 || (options.final_tuning >= 2 && options.final_tuning <= 20)))
    throw InvalidInput("profile fit: final_tuning " + num(options.final_tuning) + ", expected 0 or 2..20");
  // Branch-free compaction of the finite points (most profiles have few NaN holes).
  std::vector<Eigen::Vector2d> pts(cloud.size());
  std::size_t m = 0;
  for (const pcl::PointXYZI& p : cloud) {
    pts[m] = Eigen::Vector2d(p.x, p.z);
    m += std::isfinite(p.x) && std::isfinite(p.z);
  }
  pts.resize(m);
  ProfileFitResult res;
  res.points = pts.size();
  if (pts.size() < 3)
    throw DegenerateData("profile fit: " + std::to_string(pts.size()) +
                         " finite points, need at least 3");
  const double R = options.sphere_radius;

  auto done = [&](CircleFit fit, std::size_t used) {
    res.fit = std::move(fit);
    res.used_points = used;
    res.outliers = res.points - res.fit.inliers;
    return res;
  };

  CircleFitOptions o;
  switch (options.method) {
    case ProfileFitMethod::LeastSquares:
      o.start = AlgebraicFit::Kasa;
      o.robust = false;
      o.geometric = false;
      return done(fitCircle(pts, o), pts.size());
    case ProfileFitMethod::PaperTukey:
      o.start = AlgebraicFit::Kasa;
      o.robust = true;
      o.weight = TukeyWeight::PaperCubic;
      o.tuning = 2.0;
      o.geometric = false;
      {
        // Issue 10: the paper's fit has no segmentation; on a profile with background it
        // can stop unconverged or on a circle of several R. Refused with the reason, as
        // Best's final checks (which it shares) refuse theirs.
        // The reweighted Kasa fit converges linearly (slowly on long real arcs): 50 passes
        // left 12 of HandEyeSync cam0's 18 plausible sections short of 1e-6; the paper
        // iterates to convergence, so we allow kPaperIterations before calling it a failure.
        o.max_iterations = kPaperIterations;
        CircleFit f = fitCircle(pts, o);
        if (!f.converged)
          throw DegenerateData("profile fit (paper): the Tukey iteration did not converge in " +
                               std::to_string(f.iterations) + " iterations (section radius " +
                               num(f.circle.r) + " mm" +
                               (R > 0 ? ", sphere radius " + num(R) + " mm" : std::string()) +
                               "): no clear sphere section");
        requireSphereSection(f, pts.size(), spread(pts), R, "paper");
        return done(std::move(f), pts.size());
      }
    case ProfileFitMethod::Best:
      break;
  }

  o.start = AlgebraicFit::Hyper;
  o.robust = true;
  o.weight = TukeyWeight::Biweight;
  o.tuning = kBestTuning;
  o.geometric = true;
  // The drift trimming below makes discrete decisions from the converged circle; at the
  // default 1e-6 its choices flip on a few of the ramp tests' seeds (measured: 1.39x ->
  // 1.56x of the clean error on the -y ramp): those decisions are made at 1e-9.
  o.tolerance = 1e-9;
  const double scale = spread(pts);
  // clearly: with room for the change between tolerances (a few inliers, ~1e-9 r).
  auto plausible = [&](const CircleFit& f, bool clearly) {
    const double inlier_fraction = double(f.inliers) / double(f.weights.size());
    const double m = clearly ? 0.99 : 1.0;
    if (inlier_fraction < (clearly ? 0.62 : 0.6)) return false;
    if (R > 0 && f.circle.r > 1.2 * m * R) return false;
    return f.circle.r < 10 * m * scale;  // an almost straight "arc": background dominated
  };

  std::vector<Eigen::Vector2d> used;
  CircleFit fit;
  // Most profiles need no trimming: fit at the default tolerance 1e-6 (already ~1e-9 r
  // after its last Newton step, the estimate within a few percent of its standard error of
  // the 1e-9 one; bench/results/fit.md) and keep that fit when it is clearly plausible and
  // clearly free of drift, i.e. the decisions hold with thresholds lowered by kMargin.
  // The trimming statistics scale with sigma, which the fit at tolerance tol leaves
  // self-consistent only to eps = max(1e-6, tol r sqrt(n) / sigma) relative (circle_fit.cpp;
  // 3.4 % for 800 points, r = 12 mm, sigma = 0.01 mm); the circle then moves by ~eps of
  // its standard error. Statistic / threshold moves by ~3 eps at most, so the shortcut is
  // taken only for 3 eps <= 1 - kMargin. Otherwise everything below runs at 1e-9 from the
  // start, exactly as without this shortcut.
  constexpr double kMargin = 0.75;
  try {
    CircleFitOptions coarse = o;
    coarse.tolerance = 1e-6;
    CircleFit quick = fitCircle(pts, coarse);
    const double eps = std::max(1e-6, coarse.tolerance * quick.circle.r *
                                          std::sqrt(double(pts.size())) /
                                          std::max(quick.sigma, 1e-300));
    if (quick.converged && 3 * eps <= 1 - kMargin && plausible(quick, true) &&
        trimDriftingEnds(pts, quick, kMargin).empty()) {
      used.swap(pts);  // pts is only read again on the !ok path below
      fit = std::move(quick);
    }
  } catch (const DegenerateData&) {
    // decided below at 1e-9, with the reason
  }
  const bool quick_ok = !used.empty();  // then trimming at margin 1 would cut nothing
  bool ok = quick_ok;
  std::string why;
  if (!ok) {
    used = pts;
    try {
      fit = fitCircle(used, o);
      ok = plausible(fit, false);
      if (!ok) why = "the direct fit left too few inliers";
    } catch (const DegenerateData& e) {
      why = e.what();
    }
  }
  const bool direct_ok = ok;
  // A refit from an intermediate circle: when that circle diverged (not finite), the profile
  // gives no centre (DegenerateData, a rejected sample) rather than an invalid-argument error
  // for the whole run (found by the planning evidence bench, one of 1,800 simulated fits).
  const auto refit = [&o](const std::vector<Eigen::Vector2d>& points, const Circle& from) {
    if (!std::isfinite(from.x) || !std::isfinite(from.z) || !std::isfinite(from.r) || !(from.r > 0))
      throw DegenerateData("profile fit: the fit diverged (circle not finite) on " + std::to_string(points.size()) +
                           " points");
    return fitCircle(points, from, o);
  };
  if (!ok) {
    // Heavy background or range clipping: consensus first, then the Tukey fit on the band.
    const double noise = localNoise(pts);
    const double threshold = std::max(4.0 * noise, 1e-6 * scale);
    Circle sac;
    std::vector<Eigen::Vector2d> band;
    if (!sacCircle(pts, threshold, R, sac, band))
      throw DegenerateData("profile fit: no circle found in " + std::to_string(pts.size()) +
                           " points (" + why + "; RANSAC found no consensus at " +
                           std::to_string(threshold) + ")");
    used = band;
    fit = refit(used, sac);
  }
  // One-sided end ramps: trim the detected ramp (one end per pass) and refit from the
  // untrimmed circle (measured: the same result as a fresh Hyper start, fewer iterations).
  // Two passes serve both ends; the further ones change nothing on the tests' arcs. A ramp
  // covers at most a third of the arc: trimming that would keep less than two thirds of the
  // points is not a ramp. Only for a direct fit that was plausible, i.e. a circle known to
  // be the sphere's: after RANSAC on a mostly-background profile the circle can be wrong, it
  // shows "ramps" at both ends, and trimming them left r = 1.1-1.2 R circles on 40-point
  // sphere sections that passed every check below (test MostlyBackgroundIsRejectedNotReported);
  // the region-mean trimming's refits then expose such a circle, as before.
  const std::size_t ramp_min_kept = (2 * used.size() + 2) / 3;
  for (int pass = 0; pass < 4 && !quick_ok && direct_ok; ++pass) {
    std::vector<Eigen::Vector2d> kept = trimEndRamp(used, fit);
    if (kept.size() < std::max<std::size_t>(10, ramp_min_kept)) break;
    used = std::move(kept);
    fit = refit(used, fit.circle);
  }
  // Other one-sided drifts at the arc ends: drop them and refit until none is left (each
  // refit absorbs less of the drift, so the next pass sees more of it). After the ramp
  // trimming this finds nothing on the tests' arcs (ramps, clipping, everything at once).
  // A floor on what the drift trimming keeps, half of the points it is given (issue 10: it
  // had none beyond 10 points, and six passes of up to a third per end can eat an arc whose
  // residuals bow, e.g. a wrong radius or a scanner scale error). Measured with the floor
  // (accuracy bench, 20 seeds): `hard` true mean 0.0244 -> 0.0246 mm, the other presets and
  // the labelled real set unchanged; a 2/3 floor cost `hard` 0.0244 -> 0.0266.
  const std::size_t drift_floor = (used.size() + 1) / 2;
  for (int pass = 0; pass < 6 && !quick_ok; ++pass) {
    std::vector<Eigen::Vector2d> kept = trimDriftingEnds(used, fit);
    if (kept.size() < std::max<std::size_t>(10, drift_floor)) break;
    used = std::move(kept);
    fit = refit(used, fit.circle);
  }
  // After RANSAC the circle can be a wrong one through the background plate and a few
  // sphere points (test MostlyBackgroundIsRejectedNotReported); the white-noise drift
  // trimming's refits used to expose it (they slide to an implausible circle). That probe
  // still runs, but only as a check: its cuts are not kept (on real arcs the white-noise
  // thresholds fire on ~69 % of good arcs), its failure rejects the profile.
  if (!direct_ok) {
    std::vector<Eigen::Vector2d> probe = used;
    CircleFit pf = fit;
    for (int pass = 0; pass < 6; ++pass) {
      std::vector<Eigen::Vector2d> kept = trimDriftingEnds(probe, pf, 1.0, false);
      if (kept.size() < 10) break;
      probe = std::move(kept);
      pf = refit(probe, pf.circle);
    }
    if (probe.size() != used.size()) requireSphereSection(pf, probe.size(), scale, R, nullptr);
  }
  // The final circle: the same Tukey fit with a wider tuning constant, from the decided
  // circle on the decided points. Real residuals correlate along the arc and undulate (issue
  // 10), so that good points near the arc ends sit at 2-3 sigma for stretches; tuning 4 gives
  // them weights 0.3-0.6 and the centre moves with them. Chosen on the labelled real set's
  // train split (centre error against the geometric fit of the labelled arc, tunings 4, 4.5,
  // 4.75, 5, 5.25, 5.5): 5 is the smallest with no train profile above 0.1 mm (4: 3 of them,
  // max 0.143 mm); on the test split p99 0.051 -> 0.022 mm, max 0.061 -> 0.050 mm, median
  // 0.0079 -> 0.0094 mm; repeat-capture spread p90 0.0068 -> 0.0067 mm; HandEyeSync honest
  // LOO unchanged within 0.004 mm; simulator true error no worse (bench/results/realdata.md,
  // accuracy.md). The decisions above stay at tuning 4: they need the sharper rejection.
  if (options.final_tuning > 0) {
    CircleFitOptions final_options = o;
    final_options.tuning = options.final_tuning;
    // No decision depends on this fit: the library's default tolerance (1e-6 relative, the
    // estimate within a few percent of its standard error of the 1e-9 one) instead of the
    // decisions' 1e-9. Measured (bench_fit, same run): the final fit at 1e-9 made `best`
    // 1.8x slower (800 points 21.7 -> 39.8 us).
    final_options.tolerance = 1e-6;
    // It may only re-weight what the decisions kept, not take up new structure: kept when its
    // inliers grow by at most 10 % (+5) and its centre moves by less than 5 sigma. On all of
    // a RANSAC band, 40 sphere points among 760 of a plate otherwise slid onto the plate (r 12
    // -> 17.7 mm, test MostlyBackgroundIsRejectedNotReported).
    const Circle& from = fit.circle;
    if (std::isfinite(from.x) && std::isfinite(from.z) && std::isfinite(from.r) && from.r > 0) {
      CircleFit wide = fitCircle(used, from, final_options);
      const double moved = std::hypot(wide.circle.x - from.x, wide.circle.z - from.z);
      if (wide.inliers <= fit.inliers + fit.inliers / 10 + 5 && moved < 5 * fit.sigma &&
          std::abs(wide.circle.r - from.r) < 5 * fit.sigma)
        fit = std::move(wide);
    }
  }
  requireSphereSection(fit, used.size(), scale, R, nullptr);
  ProfileFitResult out = done(std::move(fit), used.size());
  return out;
}

}  // namespace spherecal
