// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The per-arc noise measurement of realdata_noise_model (noise_model.cpp): residual sd and
// correlation, spectrum, undulation, end ramps and bumps, cut ends and background of one
// profile's sphere-labelled arc.
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "plain_fit.h"
#include "residual_stats.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/cell_io/import.h"
#include "spherecal/cell_io/profile_text.h"


namespace spherecal::bench::noise {

using namespace spherecal;  // NOLINT(google-build-using-namespace): bench code
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
constexpr int kMaxLag = 50;
/// Continuation of an arc beyond its labelled end: unlabelled points within this of the circle.
constexpr double kNearCircle = 3.0;
/// Wavelength bands of the residual spectrum, mm along the arc.
inline const double kBands[] = {0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 1e9};
constexpr int kNumBands = 8;
/// The undulation band: wavelengths between these (mm).
constexpr double kUndulationMin = 1.0, kUndulationMax = 16.0;
/// Simulated arcs enter the noise statistics if their section radius is at least this x R:
/// the real set's 10th percentile (its sections are r / R = 0.70-0.92, p10-p90).
constexpr double kMinSection = 0.7;

struct Point {
  double x = 0, z = 0;
  bool sphere = false;
};

struct EndStats {
  double angle_deg = NAN;     ///< signed end angle from the arc's middle direction
  double ramp_h = NAN;        ///< fitted ramp height, mm (+: outside the circle)
  double ramp_deg = NAN;      ///< its length
  double ramp_z = NAN;        ///< |h| / its standard error with the measured correlation
  double cont_deg = 0;        ///< unlabelled continuation within kNearCircle: extent, deg
  double cont_dev = NAN;      ///< its median residual, mm
  int cont_points = 0;
  bool at_profile_edge = false;  ///< the arc (and continuation) reaches the profile's first/last point
  bool gap_after = false;        ///< the next point beyond is > 2 mm away in x (nothing measured)
};

struct ArcStats {
  int n = 0;
  double r = 0, span_deg = 0, spacing = 0, sd = 0, sigma = 0, diff_sigma = 0;
  double acf[kMaxLag + 1] = {};
  double corr_len_pts = NAN, corr_len_mm = NAN;
  double band[kNumBands] = {};  ///< share of residual variance per wavelength band
  double und_amp = 0, und_wavelength = NAN;
  double outlier_frac = 0;  ///< label-1 points with |d| > max(0.1 mm, 6 sigma)
  EndStats end[2];
  // The issue's end tests as the lead's residual_stats.h recomputes them (white-noise sigma,
  // Best's robust circle fit): ramp matched filter max |z| > 4, region-mean drift test.
  bool issue_ramp4 = false, issue_drift = false;
  int points = 0, background = 0;   ///< profile points, of which far from the circle
  double background_depth = NAN;    ///< median (apex height - background height) / R
};

inline double median(std::vector<double> v) { return bench::percentile(std::move(v), 0.5); }

/// Residual component with wavelengths in [lo, hi] mm (DFT over the index, converted with
/// the median spacing), and the per-band variance shares.
inline void spectrum(const std::vector<double>& d, double spacing, ArcStats& a) {
  const std::size_t n = d.size();
  std::vector<double> power(n / 2 + 1, 0.0);
  double total = 0;
  for (std::size_t k = 1; k <= n / 2; ++k) {
    std::complex<double> s = 0;
    for (std::size_t j = 0; j < n; ++j) s += d[j] * std::polar(1.0, -2 * kPi * double(k * j) / double(n));
    power[k] = std::norm(s) * (k == n / 2 && n % 2 == 0 ? 1.0 : 2.0);
    total += power[k];
  }
  if (!(total > 0)) return;
  double und_power = 0, best = 0;
  for (std::size_t k = 1; k <= n / 2; ++k) {
    const double wl = double(n) * spacing / double(k);
    for (int b = 0; b < kNumBands; ++b)
      if (wl >= kBands[b] && wl < kBands[b + 1]) a.band[b] += power[k] / total;
    if (wl >= kUndulationMin && wl <= kUndulationMax) {
      und_power += power[k];
      if (power[k] > best) {
        best = power[k];
        a.und_wavelength = wl;
      }
    }
  }
  // Parseval: variance of the band-passed part = und_power / n^2; a sinusoid's amplitude is
  // sqrt(2) x its rms.
  a.und_amp = std::sqrt(2.0 * und_power) / double(n);
}

/// Fit h g(s), g = (1 - s/L)^2 for s < L (s: angle from the end), after projecting out the
/// circle's Jacobian; best L over a grid by |z|; z uses the AR(1) variance inflation
/// (1 + rho) / (1 - rho) of the measured lag-1 correlation.
inline void endRamps(const std::vector<double>& t, const std::vector<double>& d,
              const std::vector<Eigen::Vector3d>& J, double sigma, double rho, ArcStats& a) {
  const std::size_t n = d.size();
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    A += J[i] * J[i].transpose();
    b += d[i] * J[i];
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  const double span = (t.back() - t.front()) * kDeg;
  const double inflate = std::sqrt((1 + std::max(0.0, rho)) / (1 - std::min(0.95, std::max(0.0, rho))));
  for (int e = 0; e < 2; ++e) {
    double best_z = -1;
    for (double L : {2.0, 3.0, 5.0, 8.0, 12.0, 16.0, 20.0, 25.0, 30.0}) {
      if (L > span / 3) break;
      double gd = 0, gg = 0;
      Eigen::Vector3d cg = Eigen::Vector3d::Zero();
      int used = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = e == 0 ? k : n - 1 - k;
        const double s = std::abs(t[i] - (e == 0 ? t.front() : t.back())) * kDeg;
        if (s >= L) break;
        const double g = (1 - s / L) * (1 - s / L);
        gd += g * d[i];
        gg += g * g;
        cg += g * J[i];
        ++used;
      }
      if (used < 5) continue;
      const double var = gg - cg.dot(ldlt.solve(cg));
      if (!(var > 0)) continue;
      const double h = (gd - cg.dot(ldlt.solve(b))) / var;
      const double z = std::abs(h) * std::sqrt(var) / (sigma * inflate);
      if (z > best_z) {
        best_z = z;
        a.end[e].ramp_h = h;
        a.end[e].ramp_deg = L;
        a.end[e].ramp_z = z;
      }
    }
  }
}

/// \returns false when the arc cannot be measured (fewer than 30 sphere points, no fit).
inline bool measure(const std::vector<Point>& prof, double radius, ArcStats& a) {
  std::vector<Eigen::Vector2d> sph;
  std::vector<std::size_t> idx;  // profile index of each sphere point
  for (std::size_t i = 0; i < prof.size(); ++i)
    if (prof[i].sphere) {
      sph.emplace_back(prof[i].x, prof[i].z);
      idx.push_back(i);
    }
  if (sph.size() < 30) return false;
  CircleFitOptions geometric;
  geometric.robust = false;
  CircleFit f;
  try {
    f = fitCircle(sph, geometric);
  } catch (const Error&) {
    return false;
  }
  const Eigen::Vector2d c(f.circle.x, f.circle.z);
  Eigen::Vector2d mid = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : sph) mid += (p - c).normalized();
  if (!(mid.norm() > 0)) return false;
  mid.normalize();
  auto angle = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d u = p - c;
    return std::atan2(mid.x() * u.y() - mid.y() * u.x(), mid.dot(u));
  };
  struct Res {
    double t, d;
    std::size_t i;  // profile index
    Eigen::Vector3d J;
  };
  std::vector<Res> rs;
  for (std::size_t k = 0; k < sph.size(); ++k) {
    const Eigen::Vector2d u = sph[k] - c;
    const double rho = u.norm();
    rs.push_back({angle(sph[k]), rho - f.circle.r, idx[k], Eigen::Vector3d(-u.x() / rho, -u.y() / rho, -1.0)});
  }
  std::sort(rs.begin(), rs.end(), [](const Res& p, const Res& q) { return p.t < q.t; });
  const std::size_t n = rs.size();
  std::vector<double> t(n), d(n), gaps;
  std::vector<Eigen::Vector3d> J(n);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = rs[k].t;
    d[k] = rs[k].d;
    J[k] = rs[k].J;
    if (k) gaps.push_back(f.circle.r * (t[k] - t[k - 1]));
  }
  a.n = static_cast<int>(n);
  a.r = f.circle.r;
  a.span_deg = (t.back() - t.front()) * kDeg;
  a.spacing = median(gaps);
  double mean = 0, var = 0;
  for (double v : d) mean += v;
  mean /= double(n);
  for (double v : d) var += (v - mean) * (v - mean);
  a.sd = std::sqrt(var / double(n - 3));
  std::vector<double> absd;
  for (double v : d) absd.push_back(std::abs(v - mean));
  a.sigma = 1.4826 * median(absd);
  std::vector<double> diff;
  for (std::size_t k = 1; k < n; ++k) diff.push_back(d[k] - d[k - 1]);
  std::vector<double> absdiff;
  for (double v : diff) absdiff.push_back(std::abs(v));
  a.diff_sigma = 1.4826 * median(absdiff) / std::sqrt(2.0);
  for (int lag = 0; lag <= kMaxLag; ++lag) {
    double num = 0;
    for (std::size_t k = 0; k + lag < n; ++k) num += (d[k] - mean) * (d[k + lag] - mean);
    a.acf[lag] = var > 0 ? num / var : NAN;
  }
  for (int lag = 1; lag <= kMaxLag; ++lag)
    if (a.acf[lag] < std::exp(-1.0)) {
      const double f0 = a.acf[lag - 1], f1 = a.acf[lag];
      a.corr_len_pts = double(lag - 1) + (f0 - std::exp(-1.0)) / (f0 - f1);
      a.corr_len_mm = a.corr_len_pts * a.spacing;
      break;
    }
  spectrum(d, a.spacing, a);
  std::size_t out = 0;
  for (double v : d) out += std::abs(v - mean) > std::max(0.1, 6 * a.sigma);
  a.outlier_frac = double(out) / double(n);
  endRamps(t, d, J, a.sigma, a.acf[1], a);
  {
    CircleFitOptions o;  // Best's circle-fit settings, as in labelled.cpp
    o.start = AlgebraicFit::Hyper;
    o.weight = TukeyWeight::Biweight;
    o.tuning = 4.0;
    o.tolerance = 1e-9;
    try {
      const CircleFit b = fitCircle(sph, o);
      const std::vector<bench::ArcResidual> br = bench::arcResiduals(sph, b);
      a.issue_ramp4 = bench::rampMaxAbsZ(br, b.sigma) > 4;
      a.issue_drift = bench::driftFires(br, b.sigma);
    } catch (const Error&) {
    }
  }

  // Ends: angle, continuation beyond the labelled end in profile order, cut.
  for (int e = 0; e < 2; ++e) {
    EndStats& es = a.end[e];
    const Res& last = e == 0 ? rs.front() : rs.back();
    es.angle_deg = last.t * kDeg;
    // Direction in profile order that leaves the arc at this end: compare with the inner neighbour.
    const Res& inner = e == 0 ? rs[std::min<std::size_t>(5, n - 1)] : rs[n - 1 - std::min<std::size_t>(5, n - 1)];
    const long step = last.i > inner.i ? +1 : -1;
    long j = static_cast<long>(last.i);
    std::vector<double> dev;
    double far_t = last.t;
    while (true) {
      const long k = j + step;
      if (k < 0 || k >= static_cast<long>(prof.size())) break;
      const Eigen::Vector2d p(prof[k].x, prof[k].z);
      const double dd = (p - c).norm() - f.circle.r;
      const double tk = angle(p);
      const bool outward = e == 0 ? tk < far_t + 1e-9 : tk > far_t - 1e-9;
      if (prof[k].sphere || std::abs(dd) > kNearCircle || !outward) break;
      dev.push_back(dd);
      far_t = tk;
      j = k;
    }
    es.cont_points = static_cast<int>(dev.size());
    es.cont_deg = std::abs(far_t - last.t) * kDeg;
    es.cont_dev = dev.empty() ? NAN : median(dev);
    const long beyond = j + step;
    es.at_profile_edge = beyond < 0 || beyond >= static_cast<long>(prof.size());
    es.gap_after = !es.at_profile_edge && std::abs(prof[beyond].x - prof[j].x) > 2.0;
  }
  // Background: profile points farther than kNearCircle from the circle.
  a.points = static_cast<int>(prof.size());
  const Eigen::Vector2d apex = c + f.circle.r * mid;
  std::vector<double> depth;
  for (const Point& p : prof) {
    const double dd = (Eigen::Vector2d(p.x, p.z) - c).norm() - f.circle.r;
    if (!p.sphere && std::abs(dd) > kNearCircle) {
      ++a.background;
      depth.push_back((apex - Eigen::Vector2d(p.x, p.z)).dot(mid) / radius);
    }
  }
  if (!depth.empty()) a.background_depth = median(depth);
  return true;
}

}  // namespace spherecal::bench::noise
