// SPDX-License-Identifier: BSD-3-Clause
// The model choice with known error rates. Simulations whose truth is rigid, and
// whose truth has the errors real heads show (an effective sphere radius off its certificate,
// a scanner scale in the laser plane), calibrated with the default choice and with every model
// fixed; then the choice measured by nested leave-one-out (the whole calibration, choice
// included, rerun without each sample, that sample predicted), and how often it flips.
// True error: at the dataset's verify poses (simulated scans, so each centre is what the
// pipeline reports under the model), mapped with the TRUE pose, against the true sphere.
//
//   build/bin/accuracy_model_choice [--seeds N] [--nested M] [--verify K] [--preset NAME]
//   build/bin/accuracy_model_choice --manifests A.yaml B.yaml ...   (real sets: nested LOO only)
//
// Scenarios (on --preset, default `paper`): `rigid` (as simulated), `radius -1.3 %` (true
// radius 1.3 % below the certificate: HandEyeSync's R_eff reads 39.45-39.95 mm for 40), and
// `scale s_z 0.993` (every profile's z multiplied by 0.993 about the scanner origin:
// HandEyeSync's rigid+scale reads s_z 0.991-0.995).
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "held_out.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/text.h"
#include "spherecal/sim/simulator.h"
#include "support/sim_profiles.h"

using namespace spherecal;

namespace {

using Clouds = std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr>;

struct Scenario {
  std::string name;
  double radius_error_rel = 0, scale_z = 1;
  HandEyeModel truth = HandEyeModel::Rigid;
};

const char* kModels[] = {"rigid", "rigid+radius", "rigid+scale", "affine"};

/// True error at the verify poses: each verify sample's centre as the calibration's model
/// reports it (the result row: d from R_eff under rigid+radius, the scanner's own scale in
/// the scale scenario), mapped with the estimate and the TRUE pose, against the true sphere.
double trueError(const CalibrationResult& r, const SimTruth& truth) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    if (s.role != Role::Verify || !s.center_scanner.allFinite()) continue;
    const Eigen::Isometry3d& T_BE = truth.samples[i].T_BE_true;
    const Eigen::Vector3d m = r.transform.apply(s.center_scanner);
    const Eigen::Vector3d e = truth.setup == Setup::EyeToHand ? Eigen::Vector3d(m - T_BE * truth.sphere_center)
                                                              : Eigen::Vector3d(T_BE * m - truth.sphere_center);
    sum += e.norm();
    ++n;
  }
  return n ? sum / n : std::nan("");
}

CalibrationResult run(const Dataset& ds, const Clouds& clouds, std::optional<HandEyeModel> model) {
  CalibrationOptions o;
  o.model = model;
  return calibrate(ds, [&](std::size_t i) { return clouds[i]; }, o);
}

/// Nested leave-one-out (held_out.h): the mean held-out residual and the models the folds chose.
struct Nested {
  double mean = 0;
  std::map<std::string, int> chosen;
  int folds = 0;
};

Nested nested(const Dataset& ds, const ProfileSource& src) {
  Nested out;
  double sum = 0;
  for (const bench::HeldOut& f : bench::nestedLeaveOneOut(ds, src, CalibrationOptions{})) {
    if (!std::isfinite(f.residual)) continue;
    sum += f.residual;
    ++out.chosen[f.model];
    ++out.folds;
  }
  out.mean = out.folds ? sum / out.folds : std::nan("");
  return out;
}

std::string choices(const std::map<std::string, int>& m) {
  std::string s;
  for (const auto& [name, count] : m) s += (s.empty() ? "" : ", ") + name + " " + std::to_string(count);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20, nested_seeds = 5;
  int verify_count = 40;
  std::string preset = "paper";
  std::vector<std::string> manifests;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) seeds = std::stoi(argv[++i]);
    else if (a == "--nested" && i + 1 < argc) nested_seeds = std::stoi(argv[++i]);
    else if (a == "--verify" && i + 1 < argc) verify_count = std::stoi(argv[++i]);
    else if (a == "--preset" && i + 1 < argc) preset = argv[++i];
    else if (a == "--manifests") {
      while (i + 1 < argc) manifests.push_back(argv[++i]);
    } else {
      std::cerr << "usage: accuracy_model_choice [--seeds N] [--nested M] [--verify K] [--preset NAME] | --manifests A.yaml ...\n";
      return 2;
    }
  }
  if (!manifests.empty()) {
    std::printf("| dataset | nested LOO of the default (mm) | choices over the folds | full-set choice | fixed rigid / rigid+radius / rigid+scale / affine LOO (mm) |\n|---|---|---|---|---|\n");
    for (const std::string& m : manifests) {
      const Dataset ds = loadDataset(m);
      const auto src = [&](std::size_t i) {
        return pcl::PointCloud<pcl::PointXYZI>::ConstPtr(loadProfile(ds.samples[i].scan_path, ds.unit_scale).cloud);
      };
      const Nested n = nested(ds, src);
      const CalibrationResult full = calibrate(ds, src, CalibrationOptions{});
      std::string fixed;
      for (const ModelScore& s : full.models) fixed += (fixed.empty() ? "" : " / ") + formatSignificant(s.loo_mean, 3);
      std::printf("| %s | %.3f | %s | %s | %s |\n", m.c_str(), n.mean, choices(n.chosen).c_str(), full.model.c_str(),
                  fixed.c_str());
    }
    return 0;
  }
  const std::vector<Scenario> scenarios = {{"rigid", 0, 1, HandEyeModel::Rigid},
                                           {"radius -1.3 %", -0.013, 1, HandEyeModel::RigidRadius},
                                           {"scale s_z 0.993", 0, 0.993, HandEyeModel::RigidScale}};
  std::printf("preset %s, %d seeds, %d verify poses each; true error mean (mm)\n\n", preset.c_str(), seeds, verify_count);
  std::printf("| truth | default rule | chosen (of %d) | rigid | rigid+radius | rigid+scale | affine | richer picked wrongly | "
              "richer missed | cost of the mistakes (mm, mean over those seeds) |\n|---|---|---|---|---|---|---|---|---|---|\n",
              seeds);
  for (const Scenario& sc : scenarios) {
    double sum_default = 0, sum_fixed[4] = {0, 0, 0, 0}, cost = 0;
    std::map<std::string, int> chosen;
    int wrong = 0, missed = 0, n = 0, nested_folds = 0;
    double nested_sum = 0;
    std::map<std::string, int> nested_chosen;
    for (int seed = 1; seed <= seeds; ++seed) {
      SimConfig cfg = simPreset(preset);
      cfg.n_verify = verify_count;
      cfg.radius_certificate_error = sc.radius_error_rel * cfg.sphere_radius;
      const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
      Clouds clouds = test::finiteProfiles(sim);
      if (sc.scale_z != 1)
        for (auto& c : clouds) {
          auto s = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>(*c);
          for (pcl::PointXYZI& p : *s) p.z = static_cast<float>(sc.scale_z * p.z);
          c = s;
        }
      try {
        const CalibrationResult def = run(sim.dataset, clouds, std::nullopt);
        double fixed_err[4];
        for (int m = 0; m < 4; ++m)
          fixed_err[m] = trueError(run(sim.dataset, clouds, parseHandEyeModel(kModels[m])), sim.truth);
        const double e = trueError(def, sim.truth);
        ++n;
        sum_default += e;
        for (int m = 0; m < 4; ++m) sum_fixed[m] += fixed_err[m];
        ++chosen[def.model];
        const bool richer = def.model != "rigid";
        const std::string truth_name = toString(sc.truth);
        if (sc.truth == HandEyeModel::Rigid && richer) ++wrong, cost += e - fixed_err[0];
        if (sc.truth != HandEyeModel::Rigid && def.model == "rigid") {
          ++missed;
          cost += e - fixed_err[sc.truth == HandEyeModel::RigidRadius ? 1 : 2];
        }
        if (seed <= nested_seeds) {
          const Nested ns = nested(sim.dataset, [&](std::size_t i) { return clouds[i]; });
          nested_sum += ns.mean * ns.folds;
          nested_folds += ns.folds;
          for (const auto& [name, count] : ns.chosen) nested_chosen[name] += count;
        }
      } catch (const std::exception& ex) {
        std::cerr << sc.name << " seed " << seed << ": " << ex.what() << '\n';
      }
    }
    if (n == 0) continue;
    const int mistakes = wrong + missed;
    std::printf("| %s | %.4f | %s | %.4f | %.4f | %.4f | %.4f | %d | %d | %s |\n", sc.name.c_str(), sum_default / n,
                choices(chosen).c_str(), sum_fixed[0] / n, sum_fixed[1] / n, sum_fixed[2] / n, sum_fixed[3] / n, wrong,
                missed, mistakes ? formatSignificant(cost / mistakes, 3).c_str() : "-");
    std::printf("|   nested LOO, first %d seeds | %.4f (held-out residual) | folds chose: %s | | | | | | | |\n", nested_seeds,
                nested_folds ? nested_sum / nested_folds : std::nan(""), choices(nested_chosen).c_str());
  }
  return 0;
}
