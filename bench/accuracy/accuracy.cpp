// SPDX-License-Identifier: BSD-3-Clause
// Accuracy benchmark on the simulator: for each preset, over N seeds, each method
// calibrates in memory (no files) and is scored against the ground truth.
//
//   accuracy_accuracy [--seeds N] [--fresh M] [--presets a,b,...] [--methods a,b,...] [--systematic MM]
//                     [--sigmas] [--loo] [--per-seed FILE.csv] [--final-tuning T]
//
// --presets defaults to every preset (simPresetNames(): the five older ones, then the
// described cells small-ball, clutter, robot-error, paper-cell); --methods to every method: the library's
// paper-baseline, paper and best (through calibrate()), and the plain floor (plain_pipeline.h):
// `plain` (plain circles, plain solve) and the two crossed ones, `best-circles+plain-solve`
// (best's profile fits, measureProfile, in the plain solve) and `plain-circles+best-solve`
// (the plain circles in best's solve, solveHandEyeModels as calibrate() calls it). So
// `--presets paper,clean,hard,eye-in-hand,real-noise --methods paper-baseline,paper,best`
// prints the table of the older build. With `plain` among the methods, a second table gives
// every other method against it, paired seed by seed (ratio of the true error means, the mean
// per-seed difference, its standard error and t).
//
// --loo calibrates as `spherecal calibrate` does by default: with the leave-one-out, so that
// `best` chooses its model (the table then ends with how often each model was chosen).
// --per-seed FILE.csv also writes every (preset, method, seed) row of the table's metrics, so
// that two builds can be compared seed by seed (paired differences; bench/README.md).
// --final-tuning T sets ProfileFitOptions::final_tuning (0: best's tuning-4 fit, no final
// wider fit) for the table's runs.
//
// --systematic MM switches the robot's systematic error on (robot.systematic_mm, see
// docs/simulator.md) in every preset. --sigmas prints, instead of the table, the honesty of
// `best`'s standard deviations: per preset, the rms over seeds of the normalised errors
// (estimate - truth) / sigma per axis (translation x, y, z in the parent frame; rotation
// about its x, y, z: the rotation vector of R_est R_true^T), which should be ~1.
//
// Prints a markdown table (bench/results/accuracy.md has the figures and the error budget).
// Metrics, per seed, then mean over seeds (and max over seeds of the per-seed max):
// - verify mean / max: the paper's Table 2 metric, e_i on the dataset's verify samples;
// - true error mean / max: over M fresh poses across the working volume, |M_est c - T c|,
//   c the true sphere centre in the scanner frame: the distance between the sphere centre
//   predicted with the estimated and with the true transform (the affine 3x4 of the paper
//   methods is applied as estimated);
// - dt, dR: translation (mm) and rotation (deg) of the rigid part versus truth;
// - floor: the same solver fed with the TRUE sphere centres (no scanner error, robot noise
//   only), true error mean.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "held_out.h"
#include "plain_pipeline.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/geometry/section.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/observation.h"
#include "spherecal/sim/simulator.h"
#include "support/sim_profiles.h"

namespace {

using namespace spherecal;

struct Normalised {
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), rot = Eigen::Vector3d::Zero();
  bool ok = false;
};

using test::finiteProfiles;

/// (estimate - truth) / sigma of method best's rigid solve (no leave-one-out: model rigid).
Normalised normalisedError(const SimConfig& cfg, std::uint64_t seed) {
  Normalised out;
  const SimulatedDataset sim = simulate(cfg, seed);
  const std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finite = finiteProfiles(sim);
  CalibrationOptions options;
  options.leave_one_out = false;
  try {
    const CalibrationResult res = calibrate(sim.dataset, [&](std::size_t i) { return finite[i]; }, options);
    if (!res.sigma_translation_mm || !res.sigma_rotation_deg) return out;
    const Eigen::Isometry3d est = res.transform.rigidPart();
    out.t = (est.translation() - sim.truth.T_true.translation()).cwiseQuotient(*res.sigma_translation_mm);
    const Eigen::AngleAxisd aa(est.linear() * sim.truth.T_true.linear().transpose());
    out.rot = (aa.angle() * aa.axis() * 180 / M_PI).cwiseQuotient(*res.sigma_rotation_deg);
    out.ok = out.t.allFinite() && out.rot.allFinite();
  } catch (const std::exception& e) {
    std::cerr << cfg.preset << " seed " << seed << " sigmas: " << e.what() << '\n';
  }
  return out;
}

struct Score {
  double verify_mean = 0, verify_max = 0, true_mean = 0, true_max = 0, dt = 0, drot = 0;
  double floor_mean = 0, floor_max = 0;
  bool ok = false;
};

double trueError(const ScannerTransform& transform, const Eigen::Isometry3d& truth,
                 const std::vector<Eigen::Vector3d>& centres, double* max_out) {
  double sum = 0, mx = 0;
  for (const Eigen::Vector3d& c : centres) {
    const Eigen::Vector3d est = transform.apply(c);
    const double e = (est - truth * c).norm();
    sum += e;
    mx = std::max(mx, e);
  }
  *max_out = mx;
  return sum / centres.size();
}

using bench::freshCentres;

/// The calibrate samples with their TRUE centres (exact x, d, z and side) and reported poses:
/// what the floor's solve is fed.
AlignedVector<HandEyeObservation> trueCentreObservations(const SimulatedDataset& sim) {
  AlignedVector<HandEyeObservation> obs;
  for (std::size_t i = 0; i < sim.truth.samples.size(); ++i) {
    if (sim.dataset.samples[i].role != Role::Calibrate) continue;
    const SimTruth::Sample& t = sim.truth.samples[i];
    HandEyeObservation o;
    o.x = t.center_scanner.x();
    o.z = t.center_scanner.z();
    o.d = std::abs(t.center_scanner.y());
    o.side = t.side;
    o.T_BE = sim.dataset.samples[i].T_BE;
    obs.push_back(o);
  }
  return obs;
}

/// dt and dR of the estimate's rigid part against the truth; marks the score solved.
void scoreRigidPart(const ScannerTransform& transform, const Eigen::Isometry3d& truth, Score& s) {
  const Eigen::Isometry3d rigid = transform.rigidPart();
  s.dt = (rigid.translation() - truth.translation()).norm();
  s.drot = Eigen::AngleAxisd(rigid.linear() * truth.linear().transpose()).angle() * 180 / M_PI;
  s.ok = true;
}

bool g_loo = false;                       // --loo: calibrate as the CLI's default (model choice)
double g_final_tuning = -1;               // --final-tuning: < 0 keeps the library's default
std::map<std::string, int> g_models;      // model chosen by best, per preset:model

Score run(const SimConfig& cfg, std::uint64_t seed, HandEyeMethod method, std::size_t n_fresh) {
  Score s;
  const SimulatedDataset sim = simulate(cfg, seed);
  const std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finite = finiteProfiles(sim);
  CalibrationOptions options;
  if (g_final_tuning >= 0) options.profile_fit.final_tuning = g_final_tuning;
  options.method = method;
  options.leave_one_out = g_loo;
  const std::vector<Eigen::Vector3d> centres = freshCentres(cfg, n_fresh, seed + 1000003);
  try {
    const CalibrationResult res =
        calibrate(sim.dataset, [&](std::size_t i) { return finite[i]; }, options);
    if (res.verify && res.verify->count > 0) {  // count 0: NaN figures, none to average
      s.verify_mean = res.verify->mean;
      s.verify_max = res.verify->max;
    }
    s.true_mean = trueError(res.transform, sim.truth.T_true, centres, &s.true_max);
    if (!res.model.empty()) ++g_models[cfg.preset + ": " + res.model];
    scoreRigidPart(res.transform, sim.truth.T_true, s);
  } catch (const std::exception& e) {
    std::cerr << cfg.preset << " seed " << seed << " " << toString(method) << ": " << e.what() << '\n';
    return s;
  }
  // Floor: true centres (exact x, d, z and side), reported poses, same solver.
  const AlignedVector<HandEyeObservation> obs = trueCentreObservations(sim);
  HandEyeOptions he;
  he.setup = cfg.setup;
  he.method = method;
  he.leave_one_out = false;
  try {
    const HandEyeSolution sol = solveHandEye(obs, he);
    s.floor_mean = trueError(sol.transform, sim.truth.T_true, centres, &s.floor_max);
  } catch (const std::exception& e) {
    std::cerr << cfg.preset << " seed " << seed << " floor " << toString(method) << ": " << e.what() << '\n';
  }
  return s;
}

/// A method of the table: one of the library's (through calibrate()), or a pairing of circles
/// (plain or best's) with a solve (plain or best's).
struct Method {
  std::string name;
  bool library = false;
  HandEyeMethod method = HandEyeMethod::Best;  ///< when library
  bool best_circles = false, best_solve = false;
};

std::vector<Method> allMethods() {
  std::vector<Method> m;
  for (HandEyeMethod h : {HandEyeMethod::PaperBaseline, HandEyeMethod::Paper, HandEyeMethod::Best})
    m.push_back({toString(h), true, h, false, false});
  m.push_back({"plain", false, HandEyeMethod::Best, false, false});
  m.push_back({"best-circles+plain-solve", false, HandEyeMethod::Best, true, false});
  m.push_back({"plain-circles+best-solve", false, HandEyeMethod::Best, false, true});
  return m;
}

/// The observation of sample i with `m`'s circles, or none when the profile gave no centre.
std::optional<HandEyeObservation> observe(const Method& m, const SimulatedDataset& sim, std::size_t i,
                                          const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud) {
  const DatasetSample& sample = sim.dataset.samples[i];
  const double R = sim.dataset.sphere_radius;
  if (m.best_circles) {
    ProfileFitOptions fit;
    fit.method = ProfileFitMethod::Best;
    fit.sphere_radius = R;
    if (g_final_tuning >= 0) fit.final_tuning = g_final_tuning;
    const ProfileMeasurement pm = measureProfile(*cloud, fit, sample.T_BE, sample.side);
    if (!pm.ok) return std::nullopt;
    return pm.observation;
  }
  const std::optional<CircleFit> fit = bench::plainCircle(cloud, R);
  if (!fit) return std::nullopt;
  if (m.best_solve) {
    // Best's solve needs the centre's covariance: eq. 3 with its propagation.
    try {
      const HandEyeObservation o =
          makeObservation(*fit, sectionToSphereCenter(*fit, R, Side::Plus), R, sample.T_BE, sample.side);
      if (!observationDefect(o).empty()) return std::nullopt;
      return o;
    } catch (const DegenerateData&) {
      return std::nullopt;  // r above R beyond its noise: best's measure refuses it too
    }
  }
  HandEyeObservation o;
  o.x = fit->circle.x;
  o.z = fit->circle.z;
  o.d = std::sqrt(std::max(0.0, R * R - fit->circle.r * fit->circle.r));
  o.side = sample.side;
  o.T_BE = sample.T_BE;
  return o;
}

/// A solve of `m` (plain, or best's as calibrate() runs it): transform and sphere centre.
std::pair<ScannerTransform, Eigen::Vector3d> solveWith(const Method& m, Setup setup,
                                                        const AlignedVector<HandEyeObservation>& obs) {
  if (!m.best_solve) {
    const bench::PlainSolution p = bench::plainSolve(setup, obs);
    return {ScannerTransform::rigid(p.transform), p.sphere_center};
  }
  HandEyeOptions he;
  he.setup = setup;
  he.method = HandEyeMethod::Best;
  he.leave_one_out = g_loo;
  const HandEyeModelSolution sol = solveHandEyeModels(obs, he);
  return {sol.solution.transform, sol.solution.sphere_center};
}

/// The plain pipeline and the crossed pairings: scored as run() scores the library's methods.
Score runPairing(const Method& m, const SimConfig& cfg, std::uint64_t seed, std::size_t n_fresh) {
  Score s;
  const SimulatedDataset sim = simulate(cfg, seed);
  const std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finite = finiteProfiles(sim);
  const std::vector<Eigen::Vector3d> centres = freshCentres(cfg, n_fresh, seed + 1000003);
  AlignedVector<HandEyeObservation> calibrate_obs, verify_obs;
  for (std::size_t i = 0; i < sim.dataset.samples.size(); ++i) {
    const std::optional<HandEyeObservation> o = observe(m, sim, i, finite[i]);
    if (!o) continue;
    (sim.dataset.samples[i].role == Role::Calibrate ? calibrate_obs : verify_obs).push_back(*o);
  }
  try {
    const auto [transform, p] = solveWith(m, cfg.setup, calibrate_obs);
    double sum = 0;
    for (const HandEyeObservation& o : verify_obs) {
      const double e = handEyeResidual(cfg.setup, transform, p, o);
      sum += e;
      s.verify_max = std::max(s.verify_max, e);
    }
    if (!verify_obs.empty()) s.verify_mean = sum / static_cast<double>(verify_obs.size());
    s.true_mean = trueError(transform, sim.truth.T_true, centres, &s.true_max);
    scoreRigidPart(transform, sim.truth.T_true, s);
  } catch (const std::exception& e) {
    std::cerr << cfg.preset << " seed " << seed << " " << m.name << ": " << e.what() << '\n';
    return s;
  }
  // Floor: the same solve fed with the true centres.
  try {
    const auto [transform, p] = solveWith(m, cfg.setup, trueCentreObservations(sim));
    (void)p;
    s.floor_mean = trueError(transform, sim.truth.T_true, centres, &s.floor_max);
  } catch (const std::exception& e) {
    std::cerr << cfg.preset << " seed " << seed << " floor " << m.name << ": " << e.what() << '\n';
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int n_seeds = 20;
  std::size_t n_fresh = 300;
  std::vector<std::string> presets = spherecal::simPresetNames();
  std::vector<Method> methods = allMethods();
  double systematic = -1;
  bool sigmas = false;
  std::string per_seed_path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) {
      n_seeds = std::atoi(argv[++i]);
    } else if (a == "--fresh" && i + 1 < argc) {
      n_fresh = static_cast<std::size_t>(std::atoi(argv[++i]));
    } else if (a == "--systematic" && i + 1 < argc) {
      systematic = std::atof(argv[++i]);
    } else if (a == "--loo") {
      g_loo = true;
    } else if (a == "--sigmas") {
      sigmas = true;
    } else if (a == "--per-seed" && i + 1 < argc) {
      per_seed_path = argv[++i];
    } else if (a == "--final-tuning" && i + 1 < argc) {
      g_final_tuning = std::atof(argv[++i]);
    } else if (a == "--presets" && i + 1 < argc) {
      presets.clear();
      std::stringstream ss(argv[++i]);
      for (std::string p; std::getline(ss, p, ',');) presets.push_back(p);
    } else if (a == "--methods" && i + 1 < argc) {
      const std::vector<Method> all = allMethods();
      methods.clear();
      std::stringstream ss(argv[++i]);
      for (std::string name; std::getline(ss, name, ',');) {
        const auto it = std::find_if(all.begin(), all.end(), [&](const Method& m) { return m.name == name; });
        if (it == all.end()) {
          std::cerr << "accuracy_accuracy: unknown method '" << name << "'\n";
          return 2;
        }
        methods.push_back(*it);
      }
    } else {
      std::cerr << "usage: accuracy_accuracy [--seeds N] [--fresh M] [--presets a,b] [--methods a,b] [--systematic MM]"
                   " [--sigmas] [--loo] [--per-seed FILE.csv] [--final-tuning T]\n";
      return 2;
    }
  }
  auto configOf = [&](const std::string& preset) {
    spherecal::SimConfig cfg = spherecal::simPreset(preset);
    if (systematic >= 0) cfg.robot.systematic_mm = systematic;
    return cfg;
  };
  if (sigmas) {
    std::printf("Normalised errors (estimate - truth) / sigma of best (model rigid), rms over seeds 1..%d; "
                "robot.systematic_mm %s.\n\n",
                n_seeds, systematic >= 0 ? std::to_string(systematic).c_str() : "as the preset");
    std::printf("| preset | ok | t_x | t_y | t_z | rot_x | rot_y | rot_z |\n|---|---|---|---|---|---|---|---|\n");
    for (const std::string& preset : presets) {
      const spherecal::SimConfig cfg = configOf(preset);
      Eigen::Vector3d st = Eigen::Vector3d::Zero(), sr = Eigen::Vector3d::Zero();
      int ok = 0;
      for (int seed = 1; seed <= n_seeds; ++seed) {
        const Normalised e = normalisedError(cfg, static_cast<std::uint64_t>(seed));
        if (!e.ok) continue;
        ++ok;
        st += e.t.cwiseAbs2();
        sr += e.rot.cwiseAbs2();
      }
      st = (st / std::max(ok, 1)).cwiseSqrt();
      sr = (sr / std::max(ok, 1)).cwiseSqrt();
      std::printf("| %s | %d/%d | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", preset.c_str(), ok, n_seeds, st(0), st(1),
                  st(2), sr(0), sr(1), sr(2));
      std::fflush(stdout);
    }
    return 0;
  }
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> per_seed(nullptr, &std::fclose);
  if (!per_seed_path.empty()) {
    per_seed.reset(std::fopen(per_seed_path.c_str(), "w"));
    if (!per_seed) {
      std::cerr << "accuracy_accuracy: cannot write " << per_seed_path << '\n';
      return 2;
    }
    std::fprintf(per_seed.get(), "preset,method,seed,ok,verify_mean,verify_max,true_mean,true_max\n");
  }
  std::printf("Seeds 1..%d per preset, %zu fresh poses per seed. Lengths mm, angles deg.\n"
              "Means over seeds; `max` columns: mean over seeds of the per-seed max "
              "(worst seed in brackets).\n\n",
              n_seeds, n_fresh);
  std::printf("| preset | method | ok | verify mean | verify max | true mean | true max | dt | dR | floor mean | floor max |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  // Per preset and method, the per-seed true error means (NaN where the method failed): for
  // the closing best / plain table.
  std::map<std::string, std::map<std::string, std::vector<double>>> true_means;
  for (const std::string& preset : presets) {
    const spherecal::SimConfig cfg = configOf(preset);
    for (const Method& method : methods) {
      Score sum;
      double worst_true_max = 0, worst_verify_max = 0;
      int ok = 0;
      std::vector<double>& per_seed_true = true_means[preset][method.name];
      for (int seed = 1; seed <= n_seeds; ++seed) {
        const auto u = static_cast<std::uint64_t>(seed);
        const Score s = method.library ? run(cfg, u, method.method, n_fresh) : runPairing(method, cfg, u, n_fresh);
        if (per_seed)
          std::fprintf(per_seed.get(), "%s,%s,%d,%d,%.9g,%.9g,%.9g,%.9g\n", preset.c_str(), method.name.c_str(), seed,
                       s.ok ? 1 : 0, s.verify_mean, s.verify_max, s.true_mean, s.true_max);
        per_seed_true.push_back(s.ok ? s.true_mean : std::nan(""));
        if (!s.ok) continue;
        ++ok;
        sum.verify_mean += s.verify_mean;
        sum.verify_max += s.verify_max;
        sum.true_mean += s.true_mean;
        sum.true_max += s.true_max;
        sum.dt += s.dt;
        sum.drot += s.drot;
        sum.floor_mean += s.floor_mean;
        sum.floor_max += s.floor_max;
        worst_true_max = std::max(worst_true_max, s.true_max);
        worst_verify_max = std::max(worst_verify_max, s.verify_max);
      }
      const double k = ok > 0 ? 1.0 / ok : 0.0;
      std::printf("| %s | %s | %d/%d | %.4f | %.4f (%.3f) | %.4f | %.4f (%.3f) | %.4f | %.4f | %.4f | %.4f |\n",
                  preset.c_str(), method.name.c_str(), ok, n_seeds, sum.verify_mean * k,
                  sum.verify_max * k, worst_verify_max, sum.true_mean * k, sum.true_max * k, worst_true_max,
                  sum.dt * k, sum.drot * k, sum.floor_mean * k, sum.floor_max * k);
      std::fflush(stdout);
    }
  }
  // Each method against plain, seed by seed over the seeds both solved: ratio of the means,
  // mean per-seed difference (method - plain), its standard error and t.
  bool have_plain = false;
  for (const Method& m : methods) have_plain |= m.name == "plain";
  if (have_plain) {
    std::printf("\nTrue error mean against `plain`, paired over the seeds both solved (ratio of the means; "
                "difference method - plain, mm, with its standard error and t):\n\n");
    std::printf("| preset | method | seeds | method / plain | difference | SE | t |\n|---|---|---|---|---|---|---|\n");
    for (const std::string& preset : presets) {
      const std::vector<double>& plain = true_means[preset]["plain"];
      for (const Method& m : methods) {
        if (m.name == "plain") continue;
        const std::vector<double>& v = true_means[preset][m.name];
        double sa = 0, sb = 0, sd = 0, sdd = 0;
        int c = 0;
        for (std::size_t i = 0; i < v.size() && i < plain.size(); ++i) {
          if (!std::isfinite(v[i]) || !std::isfinite(plain[i])) continue;
          const double d = v[i] - plain[i];
          sa += v[i], sb += plain[i], sd += d, sdd += d * d, ++c;
        }
        if (c == 0) continue;
        const double mean = sd / c, var = c > 1 ? (sdd - c * mean * mean) / (c - 1) : 0.0;
        const double se = var > 0 ? std::sqrt(var / c) : 0.0;
        std::printf("| %s | %s | %d | %.3f | %+.5f | %.5f | %+.1f |\n", preset.c_str(), m.name.c_str(), c,
                    sb > 0 ? sa / sb : 0.0, mean, se, se > 0 ? mean / se : 0.0);
      }
    }
  }
  if (g_loo) {
    std::printf("\nModels chosen by best:");
    for (const auto& [key, count] : g_models) std::printf(" %s %d;", key.c_str(), count);
    std::printf("\n");
  }
  return 0;
}
