// SPDX-License-Identifier: BSD-3-Clause
// The circle half of the comparison with the plain pipeline: per simulated profile, best's profile fit
// (measureProfile, as calibrate runs it) and the plain circle (plain_pipeline.h) against the
// true section, over seeds 1..N.
//
//   accuracy_circles [--seeds N] [--presets a,b,...]
//
// Per preset: profiles; refused by best (no centre) and by plain (no arc); on the profiles both
// fitted, the median in-plane centre error and |r - r_true| of each, the median per-profile
// ratio best / plain of the centre errors, and the share of the points best kept for its final
// fit and called inliers (medians). Then, on the profiles with clutter (SimLabel::Clutter), how
// many each method got right (centre within kWrongMm of the truth), wrong or refused.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "plain_pipeline.h"
#include "preset_args.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/sim/simulator.h"

namespace {

using namespace spherecal;

/// A centre farther than this from the truth is a wrong circle, not an imprecise one (the
/// centre errors of fitted arcs are 0.0004-0.04 mm on every preset).
constexpr double kWrongMm = 0.5;

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Tally {
  int ok = 0, wrong = 0, refused = 0;
};

void count(Tally& t, bool fitted, double centre_error) {
  if (!fitted) ++t.refused;
  else if (centre_error > kWrongMm) ++t.wrong;
  else ++t.ok;
}

void compare(const std::string& preset, int n_seeds) {
  const SimConfig cfg = simPreset(preset);
  std::vector<double> cb, cp, ratio, rb, rp, kept, inliers;
  int profiles = 0, best_refused = 0, plain_refused = 0, cluttered = 0;
  Tally best_clutter, plain_clutter;
  for (int seed = 1; seed <= n_seeds; ++seed) {
    const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      ++profiles;
      auto finite = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
      for (const pcl::PointXYZI& p : *sim.profiles[i])
        if (std::isfinite(p.x) && std::isfinite(p.z)) finite->push_back(p);
      const SimTruth::Sample& t = sim.truth.samples[i];
      ProfileFitOptions options;
      options.method = ProfileFitMethod::Best;
      options.sphere_radius = cfg.sphere_radius;
      const ProfileMeasurement best = measureProfile(*finite, options);
      const std::optional<CircleFit> plain = bench::plainCircle(finite, cfg.sphere_radius);
      auto centreError = [&t](const Circle& c) {
        return std::hypot(c.x - t.center_scanner.x(), c.z - t.center_scanner.z());
      };
      const double eb = best.ok ? centreError(best.fit.fit.circle) : std::nan("");
      const double ep = plain ? centreError(plain->circle) : std::nan("");
      best_refused += !best.ok;
      plain_refused += !plain;
      if (std::count(sim.labels[i].begin(), sim.labels[i].end(), SimLabel::Clutter) > 0) {
        ++cluttered;
        count(best_clutter, best.ok, eb);
        count(plain_clutter, plain.has_value(), ep);
      }
      if (!best.ok || !plain) continue;
      cb.push_back(eb);
      cp.push_back(ep);
      ratio.push_back(eb / ep);
      rb.push_back(std::abs(best.fit.fit.circle.r - t.section_radius));
      rp.push_back(std::abs(plain->circle.r - t.section_radius));
      kept.push_back(static_cast<double>(best.fit.used_points) / static_cast<double>(best.fit.points));
      inliers.push_back(static_cast<double>(best.fit.inliers.size()) / static_cast<double>(best.fit.points));
    }
  }
  std::printf("| %s | %d | %d / %d | %.4f / %.4f | %.2f | %.4f / %.4f | %.0f %% / %.0f %% | ", preset.c_str(), profiles,
              best_refused, plain_refused, median(cb), median(cp), median(ratio), median(rb), median(rp),
              100 * median(kept), 100 * median(inliers));
  if (cluttered > 0)
    std::printf("%d: %d / %d / %d | %d / %d / %d |\n", cluttered, best_clutter.ok, best_clutter.wrong,
                best_clutter.refused, plain_clutter.ok, plain_clutter.wrong, plain_clutter.refused);
  else
    std::printf("0 | | |\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<spherecal::bench::PresetArgs> args =
      spherecal::bench::parsePresetArgs(argc, argv, {20, spherecal::simPresetNames()}, "accuracy_circles");
  if (!args) return 2;
  const int n_seeds = args->seeds;
  std::printf("Seeds 1..%d per preset; every profile (calibrate and verify). Lengths mm.\n\n", n_seeds);
  std::printf("| preset | profiles | refused best / plain | centre error median best / plain | median ratio best / plain "
              "| abs(r - r_true) median best / plain | best kept / inliers | cluttered | best ok / wrong / refused "
              "| plain ok / wrong / refused |\n|---|---|---|---|---|---|---|---|---|---|\n");
  try {
    for (const std::string& p : args->presets) compare(p, n_seeds);
  } catch (const std::exception& e) {
    std::cerr << "accuracy_circles: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
