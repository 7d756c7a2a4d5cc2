// SPDX-License-Identifier: BSD-3-Clause
// Best's arc-end tests: the region-mean drift trimming and the end-ramp matched filter. The
// arc's order they share (its direction, the inliers' angles, the correlation factor that
// widens both) is arc_order.cpp's.
#include "spherecal/geometry/arc_ends.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "arc_ends_internal.h"
#include "spherecal/error.h"

namespace spherecal {

using arc_detail::AngleResidual;
using arc_detail::angleResiduals;
using arc_detail::arcDirection;
using arc_detail::correlationFactor;
using arc_detail::keepAngleRange;

namespace {

/// Sorts [first, last) ascending by `.t` with std::sort's result: input already ascending is
/// left as it is; strictly descending input is reversed (its keys are distinct, so there is
/// exactly one ascending order, the one std::sort makes too); anything else (ties, NaN, a
/// mixed order) goes to std::sort. Profiles come ordered along the line, so their inliers'
/// angles run one way or the other: the reversal replaces an n log n sort by n steps (measured,
/// callgrind, `batch` of 20 x 30 paper profiles: the two end tests' sorts were 40 M of the
/// fit's 943 M instructions).
template <typename It>
void sortByAngle(It first, It last, bool ascending) {
  if (ascending || first == last) return;
  bool descending = true;
  for (It k = first; descending && k + 1 != last; ++k) descending = k->t > (k + 1)->t;
  if (descending)
    std::reverse(first, last);
  else
    std::sort(first, last, [](const auto& a, const auto& b) { return a.t < b.t; });
}

/// trimEndRamp's view of an inlier: angle, residual and d(residual)/d(x_c, z_c, r).
struct RampItem {
  double t, d;
  Eigen::Vector3d J;
};

/// A_ldlt.solve(b) for a 3x3 LDLT, written out operation for operation as Eigen 3.4 does it
/// (LDLT::_solve_impl_transposed: the permutation, the unit-lower solve unrolled as
/// triangular_solver_unroller sums a row (x_2 -= l20 x_0 + l21 x_1), D's pseudo-inverse with
/// tolerance DBL_MIN, the transposed solve, the permutation back), so the same bits (checked
/// against Eigen's solve on 10^7 random, singular and indefinite matrices, 2026-12-24). Inline
/// where it runs once per template length: the library call spilled the scan's sums around
/// every call (callgrind, `batch` of 20 x 30 paper profiles: scanRampEnd 64.6 M -> 54.7 M).
class Ldlt3 {
public:
  explicit Ldlt3(const Eigen::LDLT<Eigen::Matrix3d>& f) {
    const Eigen::Matrix3d& m = f.matrixLDLT();
    l10_ = m(1, 0), l20_ = m(2, 0), l21_ = m(2, 1);
    for (int k = 0; k < 3; ++k) d_[k] = m(k, k), t_[k] = static_cast<int>(f.transpositionsP().indices()(k));
  }
  Eigen::Vector3d solve(const Eigen::Vector3d& b) const {
    double x[3] = {b(0), b(1), b(2)};
    for (int k = 0; k < 3; ++k) std::swap(x[k], x[t_[k]]);
    x[1] -= l10_ * x[0];
    x[2] -= l20_ * x[0] + l21_ * x[1];
    for (int k = 0; k < 3; ++k) x[k] = std::abs(d_[k]) > std::numeric_limits<double>::min() ? x[k] / d_[k] : 0.0;
    x[1] -= l21_ * x[2];
    x[0] -= l10_ * x[1] + l20_ * x[2];
    for (int k = 2; k >= 0; --k) std::swap(x[k], x[t_[k]]);
    return Eigen::Vector3d(x[0], x[1], x[2]);
  }

private:
  double l10_, l20_, l21_, d_[3];
  int t_[3];
};

/// The template's scan over one end of `items` (sorted by angle; `upper`: the end at larger
/// angle): the largest |z| with its length L, and the longest L scanned. `A_ldlt`, `Aib`: the
/// circle's normal equations and A^-1 b; `scale`: the widened sigma.
struct RampScan {
  double best_z = 0, best_l = 0, last_l = 0;
};
RampScan scanRampEnd(const RampItem* items, std::size_t n, bool upper, const Ldlt3& A_ldlt, const Eigen::Vector3d& Aib,
                     double scale) {
  RampScan out;
  const double span = items[n - 1].t - items[0].t;
  const double t_end = upper ? items[n - 1].t : items[0].t;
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

/// trimDriftingEnds' decision: nothing dropped, every point kept (a test at margin < 1 with
/// too few inliers: "may drift"), or the points at angles [tlo, thi] about (ux, uz) kept.
struct DriftCut {
  enum Kind { kNone, kAll, kRange } kind = kNone;
  double ux = 0, uz = 0, tlo = 0, thi = 0;
};

/// trimDriftingEnds (below) up to gathering the kept points.
DriftCut driftCut(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double margin, bool correlated) {
  DriftCut cut;
  double& ux = cut.ux;  // the arc's middle direction
  double& uz = cut.uz;
  if (!arcDirection(pts, fit, ux, uz)) return cut;
  static thread_local std::vector<AngleResidual> items;  // no allocation per call once warm
  if (items.size() < pts.size()) items.resize(pts.size());
  bool sorted = true;
  const std::size_t n = angleResiduals(pts, fit, ux, uz, items.data(), sorted);
  if (!(fit.sigma > 0)) return cut;
  if (double(n) < 60.0 / margin) {
    if (margin < 1) cut.kind = DriftCut::kAll;
    return cut;
  }
  sortByAngle(items.begin(), items.begin() + n, sorted);  // profiles usually come ordered along the line
  const std::size_t seg = std::max<std::size_t>(10, n / 40);
  double corr = 1.0;  // white-noise thresholds when !correlated
  if (correlated) {
    static thread_local std::vector<double> dv;
    dv.resize(n);
    for (std::size_t k = 0; k < n; ++k) dv[k] = items[k].d;
    corr = correlationFactor(dv.data(), n);
  }
  // Whether the residuals summing to `sum` over `count` points have a significant mean.
  auto significant = [&](double sum, std::size_t count) {
    const double m = sum / static_cast<double>(count);
    return std::abs(m) > margin * 3.5 * corr * fit.sigma / std::sqrt(double(count)) &&
           std::abs(m) > margin * 0.15 * fit.sigma;
  };
  // The widest outer region (up to a third of the arc) whose mean residual is significant:
  // a ramp's gentle start is invisible per segment but not over the whole region. Each sum
  // runs from the region's first point up; the lower regions share their start, so one
  // running sum serves them all (the same additions in the same order).
  std::size_t lo = 0, hi = n, summed = 0;
  double low_sum = 0;
  for (std::size_t j = seg; j <= n / 3; j += seg) {
    for (; summed < j; ++summed) low_sum += items[summed].d;
    if (significant(low_sum, j)) lo = j;
  }
  for (std::size_t j = seg; j <= n / 3; j += seg) {
    double sum = 0;
    for (std::size_t k = n - j; k < n; ++k) sum += items[k].d;
    if (significant(sum, j)) hi = n - j;
  }
  if (lo == 0 && hi == n) return cut;
  // Keep the points (inliers and outliers) inside the retained angular range.
  cut.kind = DriftCut::kRange;
  cut.tlo = items[lo].t;
  cut.thi = items[hi - 1].t;
  return cut;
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
  const DriftCut cut = driftCut(pts, fit, margin, correlated);
  if (cut.kind == DriftCut::kNone) return {};
  if (cut.kind == DriftCut::kRange) return keepAngleRange(pts, fit.circle, cut.ux, cut.uz, cut.tlo, cut.thi);
  PointPositions all(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) all[k] = static_cast<std::int32_t>(k);
  return all;
}

/// trimDriftingEnds' result is not empty: kAll keeps every point (pts is not empty: it gave an
/// arc direction), kRange at least the inliers at items[lo] and items[hi - 1] (keepAngleRange
/// computes their angles bit for bit as angleResiduals did, and lo < hi).
bool driftsAtEnds(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit, double margin, bool correlated) {
  return driftCut(pts, fit, margin, correlated).kind != DriftCut::kNone;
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
  static thread_local std::vector<RampItem> item_store;  // grows only: no allocation per call once warm
  static thread_local std::vector<double> angle_store;
  if (item_store.size() < pts.size()) item_store.resize(pts.size()), angle_store.resize(pts.size());
  RampItem* const items = item_store.data();
  // Each point's angle as computed here (NaN: not computed), for the cut at the end: the same
  // call on the same point, so the same value, and no second atan2 per inlier.
  double* const angle_of = angle_store.data();
  std::size_t n = 0;
  bool ascending = true;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    angle_of[i] = std::numeric_limits<double>::quiet_NaN();
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z;
    const double rho = std::sqrt(dx * dx + dz * dz);
    if (!(rho > 0)) continue;
    const double t = angle(pts[i]);
    ascending &= n == 0 || !(t < items[n - 1].t);  // std::is_sorted's test
    items[n++] = RampItem{t, rho - c.r, Eigen::Vector3d(-dx / rho, -dz / rho, -1.0)};
    angle_of[i] = t;
  }
  if (n < 60) return {};  // as trimDriftingEnds: < 20 inliers per third of the arc
  // The normal equations A = sum J J^T and b = sum d J of the inliers in input order, as
  // scalars and in a loop of their own (the atan2 call above would spill them per point): the
  // same products summed in the same order as Eigen's A += J J^T, b += d J (A symmetric:
  // J_k J_l = J_l J_k; J_2 = -1 exactly).
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double j0 = items[k].J.x(), j1 = items[k].J.y(), d = items[k].d;
    a00 += j0 * j0, a01 += j0 * j1, a02 += j0 * -1.0, a11 += j1 * j1, a12 += j1 * -1.0, a22 += -1.0 * -1.0;
    b0 += d * j0, b1 += d * j1, b2 += d * -1.0;
  }
  sortByAngle(items, items + n, ascending);
  Eigen::Matrix3d A;
  A << a00, a01, a02, a01, a11, a12, a02, a12, a22;
  const Eigen::Vector3d b(b0, b1, b2);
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
  const Ldlt3 A_solve(A_ldlt);
  const RampScan ends[2] = {scanRampEnd(items, n, true, A_solve, Aib, corr * fit.sigma),
                            scanRampEnd(items, n, false, A_solve, Aib, corr * fit.sigma)};
  const double best_z[2] = {ends[0].best_z, ends[1].best_z}, best_l[2] = {ends[0].best_l, ends[1].best_l};
  const double last_l[2] = {ends[0].last_l, ends[1].last_l};
  const int e = std::abs(best_z[0]) >= std::abs(best_z[1]) ? 0 : 1;
  if (!(std::abs(best_z[e]) > kRampZ)) return {};
  if (best_l[e] >= last_l[e] && std::abs(best_z[1 - e]) > kRampZ) return {};
  const double cut = kRampTrimFraction * best_l[e];
  const double tlo = items[0].t + (e == 1 ? cut : 0);
  const double thi = items[n - 1].t - (e == 0 ? cut : 0);
  // Keep the points (inliers and outliers) inside the retained angular range.
  PointPositions kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double t = angle_of[i];
    if (std::isnan(t)) t = angle(pts[i]);
    if (t >= tlo && t <= thi) kept.push_back(static_cast<std::int32_t>(i));
  }
  return kept;
}


}  // namespace spherecal
