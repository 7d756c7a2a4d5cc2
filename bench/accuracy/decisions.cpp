// SPDX-License-Identifier: BSD-3-Clause
// The leave-one-source-out table. Each default decision of method best switched off
// on its own, paired against the default on every source:
//   simulator presets: true error over fresh poses, paired seed by seed;
//   real datasets (--manifests): nested leave-one-out (every calibrate sample held out in
//   turn, the whole calibration with its decisions rerun on the rest), paired sample by sample.
//
//   build/bin/accuracy_decisions [--seeds N] [--fresh M] [--presets a,b] [--manifests A.yaml ...]
//
// A cell is the mean of (error with the decision on - error with it off) over the pairs, in %
// of the off mean, with the t of the paired differences: negative = the decision helps.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "held_out.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "preset_args.h"
#include "support/sim_profiles.h"

using namespace spherecal;

namespace {

struct Decision {
  const char* name;
  void (*off)(CalibrationOptions&);
};

const Decision kDecisions[] = {
    {"noise model estimated (off: --robot-sigma 0.05)",
     [](CalibrationOptions& o) {
       o.hand_eye.estimate_robot_sigma = false;
       o.hand_eye.robot_sigma = 0.05;
     }},
    {"circle-fit covariance scale estimated (off: robot sigma only)",
     [](CalibrationOptions& o) { o.hand_eye.estimate_profile_scale = false; }},
    {"outlier gate 4.03 (off: no gate)", [](CalibrationOptions& o) { o.hand_eye.outlier_gate = 1e9; }},
    {"model choice by guarded LOO (off: rigid)", [](CalibrationOptions& o) { o.model = HandEyeModel::Rigid; }},
    {"final wider fit (off: final_tuning 0)", [](CalibrationOptions& o) { o.profile_fit.final_tuning = 0; }},
    // Every sample weighted alike: a robot sigma so large that C_i + sigma^2 I is isotropic
    // and equal for all (the gate works on the robust scale, so it still gates).
    {"covariance weighting (off: isotropic, robot sigma 1000 mm)",
     [](CalibrationOptions& o) {
       o.hand_eye.estimate_robot_sigma = false;
       o.hand_eye.robot_sigma = 1000;
     }},
};
constexpr int kD = sizeof(kDecisions) / sizeof(kDecisions[0]);

struct Cell {
  std::vector<double> on, off;
};

std::string cell(const Cell& c) {
  std::vector<double> d;
  double base = 0;
  for (std::size_t i = 0; i < c.on.size(); ++i)
    if (std::isfinite(c.on[i]) && std::isfinite(c.off[i])) {
      d.push_back(c.on[i] - c.off[i]);
      base += c.off[i];
    }
  if (d.size() < 3) return "-";
  const double n = static_cast<double>(d.size());
  double m = 0, var = 0;
  for (double v : d) m += v / n;
  for (double v : d) var += (v - m) * (v - m) / (n - 1);
  const double se = std::sqrt(var / n);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.1f %% (t %+.1f)", 100 * m / (base / n), se > 0 ? m / se : 0.0);
  return buf;
}


}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  std::size_t fresh = 300;
  std::vector<std::string> presets = simPresetNames(), manifests;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) seeds = std::stoi(argv[++i]);
    else if (a == "--fresh" && i + 1 < argc) fresh = std::stoul(argv[++i]);
    else if (a == "--presets" && i + 1 < argc) presets = bench::splitList(argv[++i]);
    else if (a == "--manifests") {
      while (i + 1 < argc) manifests.push_back(argv[++i]);
    } else {
      std::cerr << "usage: accuracy_decisions [--seeds N] [--fresh M] [--presets a,b] [--manifests A.yaml ...]\n";
      return 2;
    }
  }
  std::vector<std::string> sources;
  std::vector<std::vector<Cell>> cells;  // [source][decision]
  for (const std::string& preset : presets) {
    std::vector<Cell> row(kD);
    for (int seed = 1; seed <= seeds; ++seed) {
      const SimConfig cfg = simPreset(preset);
      const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
      const auto clouds = test::finiteProfiles(sim);
      const ProfileSource src = [&](std::size_t i) { return clouds[i]; };
      const auto centres = bench::freshCentres(cfg, fresh, 1000000 + static_cast<std::uint64_t>(seed));
      const auto error = [&](const CalibrationOptions& o) {
        try {
          return bench::freshTrueError(calibrate(sim.dataset, src, o), sim.truth, centres);
        } catch (const std::exception&) {
          return std::nan("");
        }
      };
      const double def = error(CalibrationOptions{});
      for (int d = 0; d < kD; ++d) {
        CalibrationOptions o;
        kDecisions[d].off(o);
        row[static_cast<std::size_t>(d)].on.push_back(def);
        row[static_cast<std::size_t>(d)].off.push_back(error(o));
      }
    }
    sources.push_back(preset + " (sim, " + std::to_string(seeds) + " seeds)");
    cells.push_back(row);
  }
  for (const std::string& m : manifests) {
    const Dataset ds = loadDataset(m);
    const ProfileSource src = [&](std::size_t i) {
      return pcl::PointCloud<pcl::PointXYZI>::ConstPtr(loadProfile(ds.samples[i].scan_path, ds.unit_scale).cloud);
    };
    std::vector<Cell> row(kD);
    const std::vector<double> def = bench::heldOutResiduals(bench::nestedLeaveOneOut(ds, src, CalibrationOptions{}));
    for (int d = 0; d < kD; ++d) {
      CalibrationOptions o;
      kDecisions[d].off(o);
      row[static_cast<std::size_t>(d)].on = def;
      row[static_cast<std::size_t>(d)].off = bench::heldOutResiduals(bench::nestedLeaveOneOut(ds, src, o));
    }
    sources.push_back(m + " (real, nested LOO)");
    cells.push_back(row);
  }
  // Transposed for reading: one row per source, one column per decision.
  std::printf("| source |");
  for (const Decision& d : kDecisions) std::printf(" %s |", d.name);
  std::printf("\n|---|");
  for (int d = 0; d < kD; ++d) std::printf("---|");
  std::printf("\n");
  for (std::size_t s = 0; s < sources.size(); ++s) {
    std::printf("| %s |", sources[s].c_str());
    for (int d = 0; d < kD; ++d) std::printf(" %s |", cell(cells[s][static_cast<std::size_t>(d)]).c_str());
    std::printf("\n");
  }
  return 0;
}
