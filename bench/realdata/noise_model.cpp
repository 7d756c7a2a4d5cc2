// SPDX-License-Identifier: BSD-3-Clause
// The noise of real laser-profile arcs, measured the same way on the labelled real profiles
// and on simulated ones (issue 10, part 2: fit the simulator's noise model to real scans).
//
//   realdata_noise_model DATASET_ROOT [--radius 19.05]          real labelled profiles
//   realdata_noise_model --sim PRESET [--seeds 10]              simulated (label = truth)
//
// DATASET_ROOT: the extracted data/Standard_sphere_seg_dataset_v1 (bench/realdata/noise_model.sh).
// Per arc (label-1 points, ordered by angle about a geometric least-squares circle fit of
// them): residual sd and robust sigma, neighbour correlation at lags 1..50 and the correlation
// length (first lag below 1/e), the residual power per wavelength band, the undulation (the
// band-passed residual's amplitude and dominant wavelength), the end ramp of each end (the
// template h (1 - s/L)^2 fitted after the circle's own freedom is projected out), the
// unlabelled continuation of the arc beyond its labelled ends (end bumps), the arc's span and
// end angles, cut ends (arc at the profile's first/last point: FOV; followed by a gap: clip),
// point spacing and the background. With --sim, the same on simulated profiles, plus the
// centre error of `best` and of the plain MSAC + geometric baseline against the true centre.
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
#include "spherecal/calibration/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/vendor/import.h"
#include "spherecal/vendor/profile_text.h"

namespace {

using namespace spherecal;
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
constexpr int kMaxLag = 50;
/// Continuation of an arc beyond its labelled end: unlabelled points within this of the circle.
constexpr double kNearCircle = 3.0;
/// Wavelength bands of the residual spectrum, mm along the arc.
const double kBands[] = {0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 1e9};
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

double median(std::vector<double> v) { return bench::percentile(std::move(v), 0.5); }

/// Residual component with wavelengths in [lo, hi] mm (DFT over the index, converted with
/// the median spacing), and the per-band variance shares.
void spectrum(const std::vector<double>& d, double spacing, ArcStats& a) {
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
void endRamps(const std::vector<double>& t, const std::vector<double>& d,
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
bool measure(const std::vector<Point>& prof, double radius, ArcStats& a) {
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

struct Dist {
  std::vector<double> v;
  void add(double x) {
    if (std::isfinite(x)) v.push_back(x);
  }
};

void row(const char* name, const Dist& d, const char* fmt = "%.4f") {
  std::printf("| %s | %zu | ", name, d.v.size());
  std::printf(fmt, bench::percentile(d.v, 0.5));
  std::printf(" | ");
  std::printf(fmt, bench::percentile(d.v, 0.1));
  std::printf(" | ");
  std::printf(fmt, bench::percentile(d.v, 0.9));
  std::printf(" |\n");
}

void report(const std::vector<ArcStats>& arcs, const std::string& title) {
  Dist n, r, span, spacing, sd, sigma, diff_sigma, lag[6], cl_pts, cl_mm, und_amp, und_wl, outl;
  Dist band[kNumBands], end_angle, ramp_h, ramp_deg, ramp_h_sig, ramp_deg_sig, cont_deg, cont_dev, bg_frac, bg_depth;
  const int lags[6] = {1, 2, 5, 10, 20, 50};
  std::size_t issue_ramp = 0, issue_drift = 0;
  std::size_t ends = 0, ramp4 = 0, ramp4_pos = 0, cont = 0, edge = 0, gap = 0, short_end = 0, with_bg = 0;
  for (const ArcStats& a : arcs) {
    n.add(a.n);
    r.add(a.r);
    span.add(a.span_deg);
    spacing.add(a.spacing);
    sd.add(a.sd);
    sigma.add(a.sigma);
    diff_sigma.add(a.diff_sigma);
    for (int k = 0; k < 6; ++k) lag[k].add(a.acf[lags[k]]);
    cl_pts.add(a.corr_len_pts);
    cl_mm.add(a.corr_len_mm);
    und_amp.add(a.und_amp);
    und_wl.add(a.und_wavelength);
    outl.add(a.outlier_frac);
    for (int b = 0; b < kNumBands; ++b) band[b].add(a.band[b]);
    bg_frac.add(double(a.background) / std::max(1, a.points));
    with_bg += a.background > 0;
    issue_ramp += a.issue_ramp4;
    issue_drift += a.issue_drift;
    bg_depth.add(a.background_depth);
    for (const EndStats& e : a.end) {
      ++ends;
      end_angle.add(std::abs(e.angle_deg));
      short_end += std::abs(e.angle_deg) < 45.0;
      ramp_h.add(e.ramp_h);
      ramp_deg.add(e.ramp_deg);
      if (e.ramp_z > 4) {
        ++ramp4;
        ramp4_pos += e.ramp_h > 0;
        ramp_h_sig.add(std::abs(e.ramp_h));
        ramp_deg_sig.add(e.ramp_deg);
      }
      if (e.cont_points > 0) {
        ++cont;
        cont_deg.add(e.cont_deg);
        cont_dev.add(e.cont_dev);
      }
      edge += e.at_profile_edge;
      gap += e.gap_after;
    }
  }
  const double ne = double(std::max<std::size_t>(1, ends));
  std::printf("### %s: %zu arcs\n\n| statistic (per arc or per end) | count | median | p10 | p90 |\n|---|---|---|---|---|\n",
              title.c_str(), arcs.size());
  row("sphere points", n, "%.0f");
  row("section radius, mm", r, "%.2f");
  row("arc span, deg", span, "%.1f");
  row("abs end angle from the arc middle, deg", end_angle, "%.1f");
  row("point spacing along the arc, mm", spacing);
  row("residual sd, mm", sd);
  row("robust sigma (1.4826 MAD), mm", sigma);
  row("difference sigma (MAD of d_k+1 - d_k / sqrt 2), mm", diff_sigma);
  for (int k = 0; k < 6; ++k) {
    char name[48];
    std::snprintf(name, sizeof name, "correlation at lag %d", lags[k]);
    row(name, lag[k], "%.3f");
  }
  row("correlation length (first lag < 1/e), points", cl_pts, "%.1f");
  row("correlation length, mm along the arc", cl_mm, "%.3f");
  for (int b = 0; b < kNumBands; ++b) {
    char name[64];
    std::snprintf(name, sizeof name, "variance share, wavelength %g-%g mm", kBands[b], kBands[b + 1] > 1e8 ? INFINITY : kBands[b + 1]);
    row(name, band[b], "%.3f");
  }
  row("undulation amplitude (1-16 mm band, sqrt 2 rms), mm", und_amp);
  row("undulation dominant wavelength, mm", und_wl, "%.2f");
  row("outlier share (abs d > max(0.1 mm, 6 sigma))", outl);
  row("end ramp: fitted height h (signed, + outward), mm", ramp_h);
  row("end ramp: best length, deg", ramp_deg, "%.0f");
  row("end ramp with z > 4 (AR(1)-inflated): abs h, mm", ramp_h_sig);
  row("end ramp with z > 4: length, deg", ramp_deg_sig, "%.0f");
  row("unlabelled continuation: extent, deg", cont_deg, "%.1f");
  row("unlabelled continuation: median residual, mm", cont_dev);
  row("background share of profile points", bg_frac, "%.3f");
  row("background depth below the apex, R", bg_depth, "%.2f");
  const double na = double(std::max<std::size_t>(1, arcs.size()));
  std::printf("\n| per arc or per end | share |\n|---|---|\n");
  std::printf("| arcs: issue's ramp filter max abs z > 4 (white sigma, residual_stats.h) | %.1f %% |\n", 100.0 * double(issue_ramp) / na);
  std::printf("| arcs: issue's region-mean drift test fires | %.1f %% |\n", 100.0 * double(issue_drift) / na);
  std::printf("| ramp z > 4 (AR(1)-inflated) | %.1f %% |\n", 100.0 * double(ramp4) / ne);
  std::printf("| of those, outward (h > 0) | %.1f %% |\n", ramp4 ? 100.0 * double(ramp4_pos) / double(ramp4) : NAN);
  std::printf("| arc continues unlabelled (end bump) | %.1f %% |\n", 100.0 * double(cont) / ne);
  std::printf("| nothing measured beyond the arc (FOV edge, or no background) | %.1f %% |\n", 100.0 * double(edge) / ne);
  std::printf("| arc followed by a gap > 2 mm in x (shadow, clip) | %.1f %% |\n", 100.0 * double(gap) / ne);
  std::printf("| end angle < 45 deg | %.1f %% |\n", 100.0 * double(short_end) / ne);
  std::printf("| arcs with background | %.1f %% |\n\n", 100.0 * double(with_bg) / double(std::max<std::size_t>(1, arcs.size())));
  // Mean correlation function, for the model fit.
  std::printf("Median correlation by lag (1..20): ");
  for (int lag = 1; lag <= 20; ++lag) {
    Dist l;
    for (const ArcStats& a : arcs) l.add(a.acf[lag]);
    std::printf("%s%.3f", lag > 1 ? " " : "", bench::percentile(l.v, 0.5));
  }
  std::printf("\n\n");
}

int runReal(const fs::path& root, double radius) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return vendor::naturalLess(a.string(), b.string()); });
  vendor::ProfileTextOptions read;
  read.format = vendor::ProfileTextFormat::Columns;
  read.columns.columns = {"x", "z", "label"};
  std::vector<ArcStats> arcs;
  std::size_t skipped = 0;
  for (const fs::path& f : files) {
    vendor::ProfileText t;
    try {
      t = vendor::readProfileText(f, read);
    } catch (const Error& e) {
      ++skipped;
      continue;
    }
    std::vector<Point> prof;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (std::isfinite(t.x[i]) && std::isfinite(t.z[i])) prof.push_back({t.x[i], t.z[i], t.label[i] == 1});
    ArcStats a;
    if (measure(prof, radius, a)) arcs.push_back(a);
    else ++skipped;
  }
  std::printf("%zu CSV files, %zu not measured (unreadable or < 30 sphere points)\n\n", files.size(), skipped);
  report(arcs, "real labelled profiles (" + root.filename().string() + ")");
  return 0;
}

int runSim(const std::string& preset, int seeds) {
  const SimConfig cfg = simPreset(preset);
  std::vector<ArcStats> arcs;
  std::vector<double> err_best, err_plain, kept_best;
  double worst = -1;
  std::string worst_at;
  std::size_t fail_best = 0, fail_plain = 0, profiles = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      ++profiles;
      const auto& cloud = *sim.profiles[i];
      std::vector<Point> prof;
      std::size_t sphere_points = 0;
      for (std::size_t k = 0; k < cloud.size(); ++k) {
        if (!std::isfinite(cloud[k].x)) continue;
        const SimLabel l = sim.labels[i][k];
        // The labellers' view: the sphere surface (spikes included); end clusters, end bumps
        // and background are label 0.
        const bool sphere = l == SimLabel::Sphere || l == SimLabel::Spike;
        sphere_points += sphere;
        prof.push_back({cloud[k].x, cloud[k].z, sphere});
      }
      // Noise statistics on the sections the real set covers (r / R >= 0.7: its p10); the
      // centre errors below on every profile.
      ArcStats a;
      if (sim.truth.samples[i].section_radius >= kMinSection * sim.truth.sphere_radius_true &&
          measure(prof, sim.truth.sphere_radius_true, a))
        arcs.push_back(a);
      const Eigen::Vector2d truth(sim.truth.samples[i].center_scanner.x(), sim.truth.samples[i].center_scanner.z());
      try {
        ProfileFitOptions o;
        o.sphere_radius = cfg.sphere_radius;
        const ProfileFitResult b = fitProfile(cloud, o);
        err_best.push_back((Eigen::Vector2d(b.fit.circle.x, b.fit.circle.z) - truth).norm());
        if (err_best.back() > worst) {
          worst = err_best.back();
          worst_at = "seed " + std::to_string(seed) + " " + sim.dataset.samples[i].scan + " (section r " +
                     std::to_string(sim.truth.samples[i].section_radius) + " mm, best used " + std::to_string(b.used_points) +
                     " of " + std::to_string(sphere_points) + " sphere points)";
        }
        if (sphere_points) kept_best.push_back(double(b.used_points) / double(sphere_points));
      } catch (const DegenerateData&) {
        ++fail_best;
      }
      try {
        const bench::PlainFit p = bench::plainFit(cloud, cfg.sphere_radius);
        err_plain.push_back((Eigen::Vector2d(p.fit.circle.x, p.fit.circle.z) - truth).norm());
      } catch (const DegenerateData&) {
        ++fail_plain;
      }
    }
  }
  std::printf("preset %s, seeds 1..%d: %zu profiles, %zu arcs with r >= %.1f R measured\n\n", preset.c_str(), seeds, profiles,
              arcs.size(), kMinSection);
  report(arcs, "simulated, preset " + preset);
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / double(v.size());
  };
  std::printf("In-plane centre error against the simulator's true centre, mm (preset %s, %zu profiles)\n\n", preset.c_str(), profiles);
  std::printf("| method | failed | mean | median | p90 | p99 | max | > 0.1 mm | > 1 mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, e, failed] : {std::make_tuple("best", &err_best, fail_best), std::make_tuple("plain (MSAC + geometric, no trimming)", &err_plain, fail_plain)})
    std::printf("| %s | %zu | %.4f | %.4f | %.4f | %.4f | %.4f | %ld | %ld |\n", name, failed, mean(*e), bench::percentile(*e, 0.5),
                bench::percentile(*e, 0.9), bench::percentile(*e, 0.99), e->empty() ? NAN : *std::max_element(e->begin(), e->end()),
                static_cast<long>(std::count_if(e->begin(), e->end(), [](double v) { return v > 0.1; })),
                static_cast<long>(std::count_if(e->begin(), e->end(), [](double v) { return v > 1.0; })));
  std::printf("\nbest: used points / sphere points median %.3f, p10 %.3f; worst best profile: %.3f mm at %s\n",
              bench::percentile(kept_best, 0.5), bench::percentile(kept_best, 0.1), worst, worst_at.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc >= 3 && std::strcmp(argv[1], "--sim") == 0) {
      int seeds = 10;
      for (int a = 3; a + 1 < argc; ++a)
        if (std::strcmp(argv[a], "--seeds") == 0) seeds = std::atoi(argv[a + 1]);
      return runSim(argv[2], seeds);
    }
    if (argc < 2 || argv[1][0] == '-') {
      std::cerr << "usage: realdata_noise_model DATASET_ROOT [--radius R]\n"
                   "       realdata_noise_model --sim PRESET [--seeds N]\n";
      return 2;
    }
    double radius = 19.05;
    for (int a = 2; a + 1 < argc; ++a)
      if (std::strcmp(argv[a], "--radius") == 0) radius = std::atof(argv[a + 1]);
    return runReal(argv[1], radius);
  } catch (const std::exception& e) {
    std::cerr << "realdata_noise_model: " << e.what() << '\n';
    return 1;
  }
}
