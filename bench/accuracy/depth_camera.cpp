// SPDX-License-Identifier: BSD-3-Clause
// True error of calibrate() on the simulator's depth-camera presets (docs/simulator.md,
// "Depth camera (sensor cloud)") over seeds, against two references on the same poses:
//   - the floor: the exact sphere centres (truth.yaml's c_i, no sensor noise) with the
//     reported robot poses, solved by plain SE(3) least squares: what any solver gets when the
//     camera is perfect and only the robot's repeatability remains;
//   - the plain pipeline: fitCloud's centre at the certified radius per cloud, then plain
//     unweighted SE(3) least squares with the sphere centre estimated
//     (bench/accuracy/plain_pipeline.h): no covariance weighting, gate or model choice.
// Also how many clouds the segmentation keeps per seed and each refusal's reason.
//
//   build/bin/accuracy_depth_camera [--seeds 10] [--presets depth-camera,depth-camera-in-hand]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "plain_pipeline.h"
#include "preset_args.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/profile/cloud_fit.h"
#include "spherecal/registration/observation.h"
#include "spherecal/sim/simulator.h"

using namespace spherecal;

namespace {

struct TrueError {
  double rotation_deg = 0, translation_mm = 0;
};

TrueError trueError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& truth) {
  TrueError e;
  e.rotation_deg = Eigen::AngleAxisd(est.linear() * truth.linear().transpose()).angle() * 180.0 / kPi;
  e.translation_mm = (est.translation() - truth.translation()).norm();
  return e;
}

struct Column {
  std::vector<double> rot, trans;
  void add(const TrueError& e) {
    rot.push_back(e.rotation_deg);
    trans.push_back(e.translation_mm);
  }
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? NAN : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}
double maxOf(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

void printRow(const char* name, const Column& c) {
  std::printf("| %s | %.4f | %.4f | %.4f | %.3f | %.3f | %.3f |\n", name, mean(c.rot), median(c.rot), maxOf(c.rot),
              mean(c.trans), median(c.trans), maxOf(c.trans));
}

void runPreset(const std::string& preset, int seeds) {
  const SimConfig cfg = simPreset(preset);
  Column best, plain, floor_col;
  std::map<std::string, int> refusals;
  std::printf("\n### %s (%d seeds, %d + %d clouds of %d x %d pixels each)\n\n", preset.c_str(), seeds, cfg.n_calibrate,
              cfg.n_verify, cfg.camera.width, cfg.camera.height);
  std::printf("| seed | clouds kept | points on the sphere (median) | best rot deg | best trans mm | plain rot deg | "
              "plain trans mm | floor rot deg | floor trans mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (int seed = 1; seed <= seeds; ++seed) {
    const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
    const Dataset& ds = sim.dataset;
    CalibrationOptions options;  // the default: method best, model by leave-one-out
    const CalibrationResult r = calibrate(ds, [&sim](std::size_t i) { return sim.profiles[i]; }, options);
    const TrueError e_best = trueError(r.transform.rigidPart(), sim.truth.T_true);
    best.add(e_best);

    AlignedVector<HandEyeObservation> measured, exact;
    std::vector<double> inliers;
    int kept = 0;
    CloudFitOptions fit;
    fit.sphere_radius = ds.sphere_radius;
    for (std::size_t i = 0; i < ds.samples.size(); ++i) {
      const DatasetSample& s = ds.samples[i];
      try {
        const CloudFitResult c = fitCloud(*sim.profiles[i], fit);
        ++kept;
        inliers.push_back(static_cast<double>(c.inliers.size()));
        if (s.role == Role::Calibrate)
          measured.push_back(makeCentreObservation(c.fit.sphere.center, Eigen::Matrix3d::Identity(), s.T_BE));
      } catch (const DegenerateData& ex) {
        ++refusals[ex.what()];
      }
      if (s.role == Role::Calibrate)
        exact.push_back(makeCentreObservation(sim.truth.samples[i].center_scanner, Eigen::Matrix3d::Identity(), s.T_BE));
    }
    const TrueError e_plain = trueError(bench::plainSolve(ds.setup, measured).transform, sim.truth.T_true);
    const TrueError e_floor = trueError(bench::plainSolve(ds.setup, exact).transform, sim.truth.T_true);
    plain.add(e_plain);
    floor_col.add(e_floor);
    std::printf("| %d | %d / %zu | %.0f | %.4f | %.3f | %.4f | %.3f | %.4f | %.3f |\n", seed, kept, ds.samples.size(),
                median(inliers), e_best.rotation_deg, e_best.translation_mm, e_plain.rotation_deg,
                e_plain.translation_mm, e_floor.rotation_deg, e_floor.translation_mm);
    std::fflush(stdout);
  }
  std::printf("\n| solve | rot mean deg | rot median | rot max | trans mean mm | trans median | trans max |\n"
              "|---|---|---|---|---|---|---|\n");
  printRow("calibrate (best)", best);
  printRow("plain: fitCloud + SE(3) LS", plain);
  printRow("floor: exact centres + SE(3) LS", floor_col);
  std::printf("\nrefused clouds: %s\n", refusals.empty() ? "none" : "");
  for (const auto& [why, n] : refusals) std::printf("- %d x %s\n", n, why.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const auto args = bench::parsePresetArgs(argc, argv, {10, {"depth-camera"}}, "accuracy_depth_camera");
  if (!args) return 2;
  for (const std::string& p : args->presets) runPreset(p, args->seeds);
  return 0;
}
