// SPDX-License-Identifier: BSD-3-Clause
// The noise of real laser-profile arcs, measured the same way on the labelled real profiles
// and on simulated ones, to fit the simulator's noise model to real scans.
//
//   realdata_noise_model DATASET_ROOT [--radius 19.05]          real labelled profiles
//   realdata_noise_model --sim PRESET [--seeds 10]              simulated (label = truth)
//   realdata_noise_model --decided-rho DATASET.yaml...           the profiles of datasets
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
// All three modes: the lag-1 residual correlation of best's decided circle on the whole
// profile, which decides its final wider fit (profile_fit.cpp, finalWiderFit).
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

#include "arc_noise.h"
#include "plain_fit.h"
#include "residual_stats.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/cell_io/import.h"
#include "spherecal/cell_io/profile_text.h"

namespace {

using namespace spherecal;
using namespace spherecal::bench::noise;  // NOLINT(google-build-using-namespace)
namespace fs = std::filesystem;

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

/// The lag-1 residual correlation of best's decided circle on the whole profile, as
/// fitProfile reports it (ProfileFitResult::residual_correlation: what its final wider fit
/// read). NaN when best refuses the profile.
template <typename PointT>
double decidedRho(const pcl::PointCloud<PointT>& cloud, double radius) {
  ProfileFitOptions o;
  o.sphere_radius = radius;
  try {
    return fitProfile(cloud, o).residual_correlation;
  } catch (const DegenerateData&) {
    return NAN;
  }
}

void rhoReport(const std::string& what, const std::vector<double>& rho, std::size_t refused) {
  std::printf("Lag-1 residual correlation of best's decided circle, %s: %zu fits, %zu refused\n\n",
              what.c_str(), rho.size(), refused);
  std::printf("| min | p1 | p10 | median | p90 | p99 | max | < 0.2 (none) | < 0.35 (not in full) |\n"
              "|---|---|---|---|---|---|---|---|---|\n");
  auto below = [&](double t) {
    return rho.empty() ? NAN : 100.0 * double(std::count_if(rho.begin(), rho.end(), [t](double r) { return r < t; })) / double(rho.size());
  };
  const double lo = rho.empty() ? NAN : *std::min_element(rho.begin(), rho.end());
  const double hi = rho.empty() ? NAN : *std::max_element(rho.begin(), rho.end());
  std::printf("| %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.1f %% | %.1f %% |\n\n", lo, bench::percentile(rho, 0.01),
              bench::percentile(rho, 0.1), bench::percentile(rho, 0.5), bench::percentile(rho, 0.9), bench::percentile(rho, 0.99), hi,
              below(0.2), below(0.35));
}

/// --decided-rho: the same on the profiles of datasets (e.g. HandEyeSync, imported).
int runDatasets(const std::vector<std::string>& manifests) {
  for (const std::string& m : manifests) {
    const Dataset ds = loadDataset(m);
    std::vector<double> rho;
    std::size_t refused = 0;
    for (const auto& s : ds.samples) {
      const double r = decidedRho(*loadProfile(s.scan_path, ds.unit_scale).cloud, ds.sphere_radius);
      if (std::isfinite(r)) rho.push_back(r);
      else ++refused;
    }
    rhoReport(m, rho, refused);
  }
  return 0;
}

int runReal(const fs::path& root, double radius) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return cell_io::naturalLess(a.string(), b.string()); });
  cell_io::ProfileTextOptions read;
  read.format = cell_io::ProfileTextFormat::Columns;
  read.columns.columns = {"x", "z", "label"};
  std::vector<ArcStats> arcs;
  std::vector<double> rho;
  std::size_t skipped = 0, refused = 0;
  for (const fs::path& f : files) {
    cell_io::ProfileText t;
    try {
      t = cell_io::readProfileText(f, read);
    } catch (const Error& e) {
      ++skipped;
      continue;
    }
    std::vector<Point> prof;
    pcl::PointCloud<pcl::PointXYZ> whole;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (std::isfinite(t.x[i]) && std::isfinite(t.z[i])) {
        prof.push_back({t.x[i], t.z[i], t.label[i] == 1});
        whole.push_back(pcl::PointXYZ(float(t.x[i]), 0.f, float(t.z[i])));
      }
    const double r = decidedRho(whole, radius);
    if (std::isfinite(r)) rho.push_back(r);
    else ++refused;
    ArcStats a;
    if (measure(prof, radius, a)) arcs.push_back(a);
    else ++skipped;
  }
  std::printf("%zu CSV files, %zu not measured (unreadable or < 30 sphere points)\n\n", files.size(), skipped);
  report(arcs, "real labelled profiles (" + root.filename().string() + ")");
  rhoReport("whole real profiles", rho, refused);
  return 0;
}

int runSim(const std::string& preset, int seeds) {
  const SimConfig cfg = simPreset(preset);
  std::vector<ArcStats> arcs;
  std::vector<double> err_best, err_plain, kept_best, rho;
  std::size_t rho_refused = 0;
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
        rho.push_back(b.residual_correlation);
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
        ++rho_refused;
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
  std::printf("\n");
  rhoReport("simulated profiles, preset " + preset, rho, rho_refused);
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
    if (argc >= 3 && std::strcmp(argv[1], "--decided-rho") == 0)
      return runDatasets(std::vector<std::string>(argv + 2, argv + argc));
    if (argc < 2 || argv[1][0] == '-') {
      std::cerr << "usage: realdata_noise_model DATASET_ROOT [--radius R]\n"
                   "       realdata_noise_model --sim PRESET [--seeds N]\n"
                   "       realdata_noise_model --decided-rho DATASET.yaml...\n";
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
