// SPDX-License-Identifier: BSD-3-Clause
// What each simulator preset produces, measured against its description
// (docs/simulator.md, "Presets from descriptions"): over seeds 1..N, every profile and pose.
//
//   accuracy_presets [--seeds N] [--presets a,b,...]
//
// Per preset: points of the arc per profile (5 / 50 / 95 %, min, max); the residual sd about the
// true circle per arc (Sphere-labelled points; p10 / p50 / p90); section radius / R (min, max);
// cluttered profiles and their scattered points over the arc's (min, max); the robot's position
// error |reported - true| per pose that is not gross (p10 / p50 / p90 / max), and of its
// configuration-dependent part alone (the white noise scaled to 1e-12: same draws, same true
// poses); the least-squares circle (Liu 2021 eq. 4, Kasa, unweighted) per profile: mean and
// max |deviation| (p50, max) and |r - r_true| (mean, max), as the paper's Fig. 3 and Table 1.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "preset_args.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sim/simulator.h"

namespace {

using namespace spherecal;

/// The q-quantile (0..1) by the nearest rank; NaN if empty.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}

bool onArc(SimLabel l) {
  return l == SimLabel::Sphere || l == SimLabel::Spike || l == SimLabel::EndCluster || l == SimLabel::EndBump;
}

void measure(const std::string& preset, int n_seeds) {
  const SimConfig cfg = simPreset(preset);
  SimConfig systematic_only = cfg;
  systematic_only.robot.position_sigma = 1e-12;
  systematic_only.robot.rotation_sigma_deg = 1e-12;
  std::vector<double> arc, sd, r_rel, clutter_ratio, dt, dt_sys, ls_mean, ls_max, ls_r;
  std::size_t profiles = 0;
  for (int seed = 1; seed <= n_seeds; ++seed) {
    const auto u = static_cast<std::uint64_t>(seed);
    const SimulatedDataset sim = simulate(cfg, u), sys = simulate(systematic_only, u);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      ++profiles;
      const SimTruth::Sample& t = sim.truth.samples[i];
      std::size_t on_arc = 0, clutter = 0, sphere = 0;
      double ss = 0;
      std::vector<Eigen::Vector2d> pts;
      for (std::size_t k = 0; k < sim.labels[i].size(); ++k) {
        const SimLabel l = sim.labels[i][k];
        const pcl::PointXYZI& p = (*sim.profiles[i])[k];
        if (std::isfinite(p.x)) pts.emplace_back(p.x, p.z);
        on_arc += onArc(l);
        clutter += l == SimLabel::Clutter;
        if (l != SimLabel::Sphere) continue;
        const double d = std::hypot(p.x - t.center_scanner.x(), p.z - t.center_scanner.z()) - t.section_radius;
        ss += d * d;
        ++sphere;
      }
      arc.push_back(static_cast<double>(on_arc));
      if (sphere > 0) sd.push_back(std::sqrt(ss / static_cast<double>(sphere)));
      if (clutter > 0) clutter_ratio.push_back(static_cast<double>(clutter) / static_cast<double>(on_arc));
      r_rel.push_back(t.section_radius / sim.truth.sphere_radius_true);
      if (!t.gross_pose_error) {
        dt.push_back((sim.dataset.samples[i].T_BE.translation() - t.T_BE_true.translation()).norm());
        dt_sys.push_back((sys.dataset.samples[i].T_BE.translation() - sys.truth.samples[i].T_BE_true.translation()).norm());
      }
      CircleFitOptions ls;
      ls.start = AlgebraicFit::Kasa;
      ls.robust = false;
      ls.geometric = false;
      try {
        const CircleFit fit = fitCircle(pts, ls);
        double sum = 0, mx = 0;
        for (double d : circleResiduals(pts, fit.circle)) {
          sum += std::abs(d);
          mx = std::max(mx, std::abs(d));
        }
        ls_mean.push_back(sum / static_cast<double>(pts.size()));
        ls_max.push_back(mx);
        ls_r.push_back(std::abs(fit.circle.r - t.section_radius));
      } catch (const std::exception& e) {
        std::cerr << preset << " seed " << seed << " profile " << i << ": " << e.what() << '\n';
      }
    }
  }
  std::printf("| %s | %zu | %.0f / %.0f / %.0f (%.0f-%.0f) | %.4f / %.4f / %.4f | %.3f-%.3f | %zu (%.2f-%.2f) | "
              "%.3f / %.3f / %.3f / %.3f | %.3f / %.3f / %.3f / %.3f | %.4f / %.4f | %.3f / %.3f | %.4f / %.4f |\n",
              preset.c_str(), profiles, quantile(arc, 0.05), quantile(arc, 0.5), quantile(arc, 0.95), quantile(arc, 0),
              quantile(arc, 1), quantile(sd, 0.1), quantile(sd, 0.5), quantile(sd, 0.9), quantile(r_rel, 0),
              quantile(r_rel, 1), clutter_ratio.size(), quantile(clutter_ratio, 0), quantile(clutter_ratio, 1),
              quantile(dt, 0.1), quantile(dt, 0.5), quantile(dt, 0.9), quantile(dt, 1), quantile(dt_sys, 0.1),
              quantile(dt_sys, 0.5), quantile(dt_sys, 0.9), quantile(dt_sys, 1), quantile(ls_mean, 0.5),
              quantile(ls_mean, 1), quantile(ls_max, 0.5), quantile(ls_max, 1), mean(ls_r), quantile(ls_r, 1));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<spherecal::bench::PresetArgs> args =
      spherecal::bench::parsePresetArgs(argc, argv, {10, {"small-ball", "clutter", "robot-error", "paper-cell"}}, "accuracy_presets");
  if (!args) return 2;
  const int n_seeds = args->seeds;
  std::printf("Seeds 1..%d per preset. Lengths mm.\n\n", n_seeds);
  std::printf("| preset | profiles | arc points 5 / 50 / 95 %% (min-max) | residual sd p10 / p50 / p90 | r / R | "
              "cluttered (scattered / arc) | robot error p10 / p50 / p90 / max | its systematic part | "
              "LS mean deviation p50 / max | LS max deviation p50 / max | LS abs(r - r_true) mean / max |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  try {
    for (const std::string& p : args->presets) measure(p, n_seeds);
  } catch (const std::exception& e) {
    std::cerr << "accuracy_presets: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
