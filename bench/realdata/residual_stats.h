// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Statistics of a fitted arc's residuals for the real-data benches:
// the neighbour correlation, and the two end tests of fitProfile's Best pipeline recomputed
// from their definitions in lib/src/profile/profile_fit.cpp (not called: they are internal):
// the end-ramp matched filter (trimEndRamp: max |z| over both ends and every template length)
// and the region-mean drift test (trimDriftingEnds at margin 1). Written directly (O(n L)
// sums instead of the library's prefix sums): an independent reading of the same definitions.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal::bench {

struct ArcResidual {
  double t = 0;  ///< angle about the centre from the apex direction (centre -> sensor), rad
  double d = 0;  ///< signed radial residual, mm
  Eigen::Vector3d J = Eigen::Vector3d::Zero();  ///< d(residual)/d(x_c, z_c, r)
};

/// Residuals of the inliers of `fit` (weight > 0), sorted by angle.
inline std::vector<ArcResidual> arcResiduals(const std::vector<Eigen::Vector2d>& pts, const CircleFit& fit) {
  const Circle& c = fit.circle;
  const double an = std::hypot(c.x, c.z);
  const double ux = an > 0 ? -c.x / an : 0, uz = an > 0 ? -c.z / an : 1;
  std::vector<ArcResidual> out;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (fit.weights[i] == 0) continue;
    const double dx = pts[i].x() - c.x, dz = pts[i].y() - c.z, rho = std::hypot(dx, dz);
    if (!(rho > 0)) continue;
    out.push_back({std::atan2(ux * dz - uz * dx, dx * ux + dz * uz), rho - c.r,
                   Eigen::Vector3d(-dx / rho, -dz / rho, -1.0)});
  }
  std::sort(out.begin(), out.end(), [](const ArcResidual& a, const ArcResidual& b) { return a.t < b.t; });
  return out;
}

/// Pearson correlation of residuals `lag` apart along the arc (NaN for too few).
inline double lagCorrelation(const std::vector<ArcResidual>& r, std::size_t lag) {
  if (r.size() < lag + 3) return std::nan("");
  double mean = 0;
  for (const ArcResidual& q : r) mean += q.d;
  mean /= static_cast<double>(r.size());
  double num = 0, den = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    den += (r[i].d - mean) * (r[i].d - mean);
    if (i + lag < r.size()) num += (r[i].d - mean) * (r[i + lag].d - mean);
  }
  return den > 0 ? num / den : std::nan("");
}

/// trimEndRamp's statistic: for each end and each length L (from that end to an inlier at
/// least 10 inliers in, at most a third of the angular span), the t statistic of the template
/// g(s) = (1 - s/L)^2 (s < L, s: angle from the end) added to the circle's linearised model,
/// z = g^T P d / (sigma sqrt(g^T P g)), P projecting out J. Returns max |z| (0 when fewer than
/// 60 inliers, where the library does not test).
inline double rampMaxAbsZ(const std::vector<ArcResidual>& r, double sigma) {
  const std::size_t n = r.size();
  if (n < 60 || !(sigma > 0)) return 0;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const ArcResidual& q : r) {
    A += q.J * q.J.transpose();
    b += q.d * q.J;
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  const double span = r.back().t - r.front().t;
  double best = 0;
  for (int e = 0; e < 2; ++e) {
    auto at = [&](std::size_t j) -> const ArcResidual& { return r[e == 0 ? n - 1 - j : j]; };
    const double t_end = at(0).t;
    for (std::size_t j = 10; j < n; ++j) {
      const double L = std::abs(at(j).t - t_end);
      if (L > span / 3) break;
      if (!(L > 0)) continue;
      double gd = 0, gg = 0;
      Eigen::Vector3d cg = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < j; ++k) {  // the j inliers nearer the end
        const double s = std::abs(at(k).t - t_end), g = (1 - s / L) * (1 - s / L);
        gd += g * at(k).d;
        gg += g * g;
        cg += g * at(k).J;
      }
      const double var = gg - cg.dot(ldlt.solve(cg));
      if (var > 0) best = std::max(best, std::abs(gd - cg.dot(ldlt.solve(b))) / (sigma * std::sqrt(var)));
    }
  }
  return best;
}

/// trimDriftingEnds' test at margin 1: some outer region of whole segments (segment =
/// max(10, n/40) inliers, up to a third of the arc) from either end has a mean residual above
/// 3.5 standard errors and above 0.15 sigma. False with fewer than 60 inliers.
inline bool driftFires(const std::vector<ArcResidual>& r, double sigma) {
  const std::size_t n = r.size();
  if (n < 60 || !(sigma > 0)) return false;
  const std::size_t seg = std::max<std::size_t>(10, n / 40);
  auto significant = [&](std::size_t begin, std::size_t end) {
    double m = 0;
    for (std::size_t k = begin; k < end; ++k) m += r[k].d;
    m /= static_cast<double>(end - begin);
    return std::abs(m) > 3.5 * sigma / std::sqrt(double(end - begin)) && std::abs(m) > 0.15 * sigma;
  };
  for (std::size_t j = seg; j <= n / 3; j += seg)
    if (significant(0, j) || significant(n - j, n)) return true;
  return false;
}

}  // namespace spherecal::bench
