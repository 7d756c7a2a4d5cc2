// SPDX-License-Identifier: BSD-3-Clause
// The noise model estimated from the data against the assumed one, on every
// simulator preset, seed by seed.
//
//   build/bin/accuracy_noise_model [--seeds N] [--fresh M] [--presets a,b,...] [--robot-sigmas s1,s2,...]
//                                  [--eye-in-hand] [--variants estimated]
//
// Variants of method best (calibrate() with leave-one-out, i.e. the default with its model
// choice): `estimated` (the default: robot sigma and the circle-fit covariance scale from the
// residuals), `sigma-only` (robot sigma estimated, fit covariances as the fits say), `given`
// (--robot-sigma 0.05: the noise stated, not estimated), `+ orientation` (the default with the
// robot's orientation noise as a third component, HandEyeOptions::estimate_robot_rotation).
// Per preset: mean true error over fresh
// poses (the distance between the sphere centre predicted with the estimated and with the
// true transform), each variant paired against `given` (mean ratio, t of the seed-wise
// differences), the estimated robot sigma against the simulator's, and the uncertainty's
// honesty: z-rms of (estimate - truth) / reported sigma per axis of translation and rotation
// (1 when the reported sigmas are right), over the seeds.
// --robot-sigmas overrides the presets' robot position noise (each value a separate row).
// --eye-in-hand moves each preset's head, noise and robot errors onto the eye-in-hand preset's
// cell (its setup, bracket, sphere and range convention): `paper-cell` eye-in-hand, etc.
// --variants estimated skips `sigma-only` and `+ orientation` (the default and `given` alone).
// --rotation-sigma D sets the robot's orientation noise, deg per axis (the presets': 0.003).
// --ablate bow|spikes|linearity|ends switches one of the head's error sources off (which one
// makes paper-cell's sigmas low: the bow, bench/README.md "Honest sigmas over the presets").
// --unstated-bow keeps the bow but drops the manifest's `scanner` key (the head's stated bow,
// the floor of the uncertainty's bow term): the sigmas then rest on what the residuals show.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/sim/simulator.h"
#include "held_out.h"
#include "preset_args.h"
#include "support/sim_profiles.h"

using namespace spherecal;

namespace {

struct Variant {
  const char* name;
  bool estimate, scale, rotation;
};
const Variant kVariants[] = {{"estimated", true, true, false},
                             {"sigma-only", true, false, false},
                             {"+ orientation", true, true, true},
                             {"given 0.05", false, false, false}};
constexpr int kV = 4;

struct Run {
  bool ok = false;
  double true_mean = 0, sigma = 0, scale = 1, rotation = 0;
  Eigen::Vector3d zt = Eigen::Vector3d::Zero(), zr = Eigen::Vector3d::Zero();
  bool z_ok = false;
};

Run runOne(const SimulatedDataset& sim, const std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr>& finite,
           const std::vector<Eigen::Vector3d>& fresh, const Variant& v) {
  Run r;
  CalibrationOptions o;
  o.hand_eye.estimate_robot_sigma = v.estimate;
  o.hand_eye.estimate_profile_scale = v.scale;
  o.hand_eye.estimate_robot_rotation = v.rotation;
  o.hand_eye.robot_sigma = 0.05;
  try {
    const CalibrationResult res = calibrate(sim.dataset, [&](std::size_t i) { return finite[i]; }, o);
    r.true_mean = bench::freshTrueError(res, sim.truth, fresh);
    if (res.robot_noise) {
      r.sigma = res.robot_noise->sigma_mm;
      r.scale = res.robot_noise->profile_scale;
      r.rotation = res.robot_noise->rotation_sigma_deg.value_or(0.0);
    }
    if (res.sigma_translation_mm && res.sigma_rotation_deg) {
      const Eigen::Isometry3d est = res.transform.rigidPart();
      r.zt = (est.translation() - sim.truth.T_true.translation()).cwiseQuotient(*res.sigma_translation_mm);
      const Eigen::AngleAxisd aa(est.linear() * sim.truth.T_true.linear().transpose());
      r.zr = (aa.angle() * aa.axis() * 180 / M_PI).cwiseQuotient(*res.sigma_rotation_deg);
      r.z_ok = r.zt.allFinite() && r.zr.allFinite();
    }
    r.ok = std::isfinite(r.true_mean);
  } catch (const std::exception& e) {
    std::cerr << sim.truth.preset << " seed " << sim.truth.seed << " " << v.name << ": " << e.what() << '\n';
  }
  return r;
}


}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  std::size_t fresh_count = 300;
  std::vector<std::string> presets = simPresetNames();
  std::vector<double> robot_sigmas;  // empty: the presets' own
  bool eye_in_hand = false, default_only = false;
  std::string ablate;
  bool unstated_bow = false;
  double rotation_sigma = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) seeds = std::stoi(argv[++i]);
    else if (a == "--fresh" && i + 1 < argc) fresh_count = std::stoul(argv[++i]);
    else if (a == "--presets" && i + 1 < argc) presets = bench::splitList(argv[++i]);
    else if (a == "--eye-in-hand") eye_in_hand = true;
    else if (a == "--ablate" && i + 1 < argc) ablate = argv[++i];
    else if (a == "--unstated-bow") unstated_bow = true;
    else if (a == "--rotation-sigma" && i + 1 < argc) rotation_sigma = std::stod(argv[++i]);
    else if (a == "--variants" && i + 1 < argc && std::string(argv[i + 1]) == "estimated") {
      default_only = true;
      ++i;
    }
    else if (a == "--robot-sigmas" && i + 1 < argc)
      for (const std::string& s : bench::splitList(argv[++i])) robot_sigmas.push_back(std::stod(s));
    else {
      std::cerr << "usage: accuracy_noise_model [--seeds N] [--fresh M] [--presets a,b] [--robot-sigmas s1,s2] "
                   "[--eye-in-hand] [--variants estimated] [--ablate bow|spikes|linearity|ends] [--unstated-bow] [--rotation-sigma D]\n";
      return 2;
    }
  }
  if (!ablate.empty() && ablate != "bow" && ablate != "spikes" && ablate != "linearity" && ablate != "ends") {
    std::cerr << "accuracy_noise_model: --ablate " << ablate << ": expected bow, spikes, linearity or ends\n";
    return 2;
  }
  if (robot_sigmas.empty()) robot_sigmas.push_back(-1);
  std::printf("| preset | robot sigma (sim) | variant | true error mean (mm) | / given | t vs given | sigma_r estimated "
              "(mean) | fit-cov scale (median) | z-rms t x/y/z | z-rms rot x/y/z | mean z t x/y/z | orientation read (deg, mean) | seeds |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& preset : presets) {
    for (const double rs : robot_sigmas) {
      std::vector<Run> runs[kV];
      double sim_sigma = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        SimConfig cfg = simPreset(preset);
        if (eye_in_hand) {
          const SimConfig eih = simPreset("eye-in-hand");
          cfg.setup = eih.setup;
          cfg.transform = eih.transform;
          cfg.sphere_center = eih.sphere_center;
          cfg.scanner.height_convention = eih.scanner.height_convention;
          cfg.preset += " (eye-in-hand)";
        }
        if (rs >= 0) cfg.robot.position_sigma = rs;
        if (rotation_sigma >= 0) cfg.robot.rotation_sigma_deg = rotation_sigma;
        if (ablate == "bow") cfg.scanner.bow = 0;
        if (ablate == "spikes") cfg.scanner.spike_prob = 0;
        if (ablate == "linearity") cfg.scanner.linearity_z = cfg.scanner.linearity_x = 0;
        if (ablate == "ends") cfg.scanner.end_cluster_points = 0;
        sim_sigma = cfg.robot.position_sigma;
        SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
        if (unstated_bow) sim.dataset.scanner.reset();
        const auto finite = test::finiteProfiles(sim);
        const auto fresh = bench::freshCentres(cfg, fresh_count, 1000000 + static_cast<std::uint64_t>(seed));
        for (int v = 0; v < kV; ++v)
          runs[v].push_back(default_only && v != 0 && v != kV - 1 ? Run{} : runOne(sim, finite, fresh, kVariants[v]));
      }
      for (int v = 0; v < kV; ++v) {
        if (default_only && v != 0) continue;
        double sum = 0, base = 0, sig = 0, rot = 0;
        std::vector<double> diff, scales;
        Eigen::Vector3d zt2 = Eigen::Vector3d::Zero(), zr2 = Eigen::Vector3d::Zero(), zt1 = Eigen::Vector3d::Zero();
        int n = 0, nz = 0;
        for (int s = 0; s < seeds; ++s) {
          const Run& r = runs[v][static_cast<std::size_t>(s)];
          const Run& g = runs[kV - 1][static_cast<std::size_t>(s)];
          if (!r.ok || !g.ok) continue;
          ++n;
          sum += r.true_mean;
          base += g.true_mean;
          sig += r.sigma;
          rot += r.rotation;
          scales.push_back(r.scale);
          diff.push_back(r.true_mean - g.true_mean);
          if (r.z_ok) {
            zt2 += r.zt.cwiseAbs2();
            zt1 += r.zt;
            zr2 += r.zr.cwiseAbs2();
            ++nz;
          }
        }
        if (n == 0) continue;
        double md = 0, var = 0;
        for (double d : diff) md += d / n;
        for (double d : diff) var += (d - md) * (d - md) / std::max(n - 1, 1);
        const double se = std::sqrt(var / n);
        std::sort(scales.begin(), scales.end());
        const Eigen::Vector3d zt = (zt2 / std::max(nz, 1)).cwiseSqrt(), zr = (zr2 / std::max(nz, 1)).cwiseSqrt();
        const Eigen::Vector3d zm = zt1 / std::max(nz, 1);  // a bias common to the seeds shows here
        std::printf("| %s | %.3f | %s | %.4f | %.3f | %+.1f | %.3f | %.3g | %.2f / %.2f / %.2f | %.2f / %.2f / %.2f | "
                    "%+.2f / %+.2f / %+.2f | %.4f | %d |\n",
                    (eye_in_hand ? preset + " (eye-in-hand)" : preset).c_str(), sim_sigma, kVariants[v].name, sum / n, sum / base, se > 0 ? md / se : 0.0, sig / n,
                    scales[scales.size() / 2], zt(0), zt(1), zt(2), zr(0), zr(1), zr(2), zm(0), zm(1), zm(2), rot / n, n);
      }
    }
  }
  return 0;
}
