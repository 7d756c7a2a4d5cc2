// SPDX-License-Identifier: BSD-3-Clause
// Evidence for pose planning (bench/results/planning.md): planned vs random feasible vs the
// bundled sample's pose set, each calibrated through the whole pipeline (simulated profiles,
// profile fits, best solver) at many noise seeds and scored against the truth; and the
// predicted standard deviations against the spread over seeds.
//
//   planning_evidence [--cells 5] [--noise 10] [--spread 100] [--randoms 3] [--preset paper|eye-in-hand]
//                     [--sample samples/paper-eye-to-hand]      (--spread 0: no spread tables)
//   planning_evidence --write-cell PRESET FILE    (the cell file of a simulator preset)
//   planning_evidence --dump DIR                  (one planned set, simulated, as a dataset)
//   planning_evidence [--cells 3] [--noise 10] [--randoms 3] --grid MM,DEG[,DECLARED_MM,DECLARED_DEG]
//                     (the grid: planned vs random over bands, tilt limits and noise, the nominal
//                     MM / DEG off the truth, its uncertainty declared as such or as given)
//
// Deterministic: every seed is derived from the loop indices.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/planning/plan.h"
#include "spherecal/sim/simulator.h"

using namespace spherecal;

namespace {

constexpr double kPi = 3.14159265358979323846;

using Poses = AlignedVector<Eigen::Isometry3d>;

Poses posesOf(const AlignedVector<PoseGeometry>& g) {
  Poses p;
  for (const PoseGeometry& x : g) p.push_back(x.T_BE);
  return p;
}

/// The nominal transform a user would give: truth off by `mm` and `deg` in random directions.
Eigen::Isometry3d nominalOf(const Eigen::Isometry3d& truth, double mm, double deg, std::uint64_t seed) {
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d a(n(rng), n(rng), n(rng)), d(n(rng), n(rng), n(rng));
  Eigen::Isometry3d T = truth;
  T.linear() = Eigen::AngleAxisd(deg * kPi / 180, a.normalized()).toRotationMatrix() * truth.linear();
  T.translation() += mm * d.normalized();
  return T;
}

struct Run {
  double error = NAN;          ///< working-volume RMS error of the estimate, mm
  Eigen::Vector3d rot = Eigen::Vector3d::Constant(NAN), trans = Eigen::Vector3d::Constant(NAN);
  int used = 0;
};

Run calibrateAt(const SimConfig& cfg, const CellDescription& cell, const Poses& poses, std::uint64_t seed) {
  const SimulatedDataset sim = simulateAtPoses(cfg, poses, seed);
  const auto finite = finiteProfiles(sim);
  CalibrationOptions options;
  options.leave_one_out = false;
  Run r;
  try {
    const CalibrationResult res = calibrate(sim.dataset, [&](std::size_t i) { return finite[i]; }, options);
    const Eigen::Isometry3d T = res.transform.rigidPart();
    r.error = workingVolumeError(cell, T, cfg.transform);
    const Eigen::AngleAxisd aa(T.linear() * cfg.transform.linear().transpose());  // left, parent axes
    r.rot = aa.angle() * aa.axis() * 180 / kPi;
    r.trans = T.translation() - cfg.transform.translation();
    for (const SampleResult& s : res.samples) r.used += s.used;
  } catch (const Error& e) {
    std::fprintf(stderr, "calibration failed (seed %llu): %s\n", static_cast<unsigned long long>(seed), e.what());
  }
  return r;
}

/// The true working-volume error at each of n noise seeds (NaN where the calibration failed).
std::vector<double> errorsAt(const SimConfig& cfg, const CellDescription& cell, const Poses& poses, int n,
                             std::uint64_t base) {
  std::vector<double> e;
  for (int m = 0; m < n; ++m) e.push_back(calibrateAt(cfg, cell, poses, base + m).error);
  return e;
}

double meanOf(const std::vector<double>& e) {
  double s = 0;
  int k = 0;
  for (double v : e)
    if (std::isfinite(v)) s += v, ++k;
  return k ? s / k : NAN;
}

double meanError(const SimConfig& cfg, const CellDescription& cell, const Poses& poses, int n, std::uint64_t base) {
  return meanOf(errorsAt(cfg, cell, poses, n, base));
}

/// Poses of a dataset's calibrate samples, TRUE (from the truth file) when given.
Poses samplePoses(const std::string& dir) {
  const SimTruth truth = readTruth(dir + "/truth.yaml");
  Poses p;
  for (const SimTruth::Sample& s : truth.samples)
    if (s.role == Role::Calibrate) p.push_back(s.T_BE_true);
  return p;
}

void spread(const char* what, const SimConfig& cfg, const CellDescription& cell, const Poses& poses, int n,
            std::uint64_t base) {
  const AlignedVector<PoseGeometry> geo = [&] {
    AlignedVector<PoseGeometry> g;
    for (const Eigen::Isometry3d& T : poses) g.push_back(poseGeometry(cell, T));
    return g;
  }();
  const AccuracyPrediction p = predictAccuracy(cell, geo, cell.estimate_center);
  Eigen::Vector3d s_rot = Eigen::Vector3d::Zero(), s_tr = Eigen::Vector3d::Zero(), m_rot = s_rot, m_tr = s_tr;
  std::vector<Run> runs;
  for (int m = 0; m < n; ++m) {
    Run r = calibrateAt(cfg, cell, poses, base + m);
    if (!std::isfinite(r.error)) continue;
    runs.push_back(r);
    m_rot += r.rot, m_tr += r.trans;
  }
  const double k = runs.size();
  m_rot /= k, m_tr /= k;
  double err2 = 0;
  for (const Run& r : runs) {
    s_rot += (r.rot - m_rot).cwiseAbs2();
    s_tr += (r.trans - m_tr).cwiseAbs2();
    err2 += r.error * r.error;
  }
  s_rot = (s_rot / (k - 1)).cwiseSqrt();
  s_tr = (s_tr / (k - 1)).cwiseSqrt();
  std::printf("| %s | %d | rotation (deg) | %.4f %.4f %.4f | %.4f %.4f %.4f | %.2f %.2f %.2f |\n", what, static_cast<int>(k),
              p.sigma_rotation_deg.x(), p.sigma_rotation_deg.y(), p.sigma_rotation_deg.z(), s_rot.x(), s_rot.y(),
              s_rot.z(), s_rot.x() / p.sigma_rotation_deg.x(), s_rot.y() / p.sigma_rotation_deg.y(),
              s_rot.z() / p.sigma_rotation_deg.z());
  std::printf("| %s | %d | translation (mm) | %.4f %.4f %.4f | %.4f %.4f %.4f | %.2f %.2f %.2f |\n", what,
              static_cast<int>(k), p.sigma_translation_mm.x(), p.sigma_translation_mm.y(), p.sigma_translation_mm.z(),
              s_tr.x(), s_tr.y(), s_tr.z(), s_tr.x() / p.sigma_translation_mm.x(), s_tr.y() / p.sigma_translation_mm.y(),
              s_tr.z() / p.sigma_translation_mm.z());
  const double rms = std::sqrt(err2 / k);
  std::printf("| %s | %d | working-volume RMS error (mm) | %.4f | %.4f (RMS of the errors) | %.2f |\n", what,
              static_cast<int>(k), p.working_volume_rms_mm, rms, rms / p.working_volume_rms_mm);
  std::fflush(stdout);
}

/// The grid: planned against random feasible sets over section bands, tilt limits and
/// noise (clean or paper-like), a nominal transform good to `nominal_mm` / `nominal_deg`
/// (declared as such), the simulator's receiver in the cell. One markdown row per grid cell.
void grid(int cells, int noise, int randoms, double nominal_mm, double nominal_deg, double declared_mm,
          double declared_deg) {
  std::printf("\n### Planned vs random, nominal %.3g mm / %.3g deg off (declared %.3g mm / %.3g deg), %d cells x %d "
              "noise seeds, %d random sets per cell\n\n",
              nominal_mm, nominal_deg, declared_mm, declared_deg, cells, noise, randoms);
  std::printf("| noise | band (R) | tilt (deg) | planned 20 | random feasible 20 | planned / random | cells planned worse "
              "| simulator's sampler 20 | planned / sampler | cells planned worse | planned r/R | predicted planned / "
              "random median | single calibrations planned worse (worst ratio) |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const char* preset : {"clean", "paper"})
    for (const auto& band : {std::pair<double, double>(0.30, 0.95), std::pair<double, double>(0.60, 0.99)})
      for (const double tilt : {15.0, 45.0}) {
        const SimConfig cfg = simPreset(preset);
        double sum_p = 0, sum_r = 0, sum_s = 0, pred_p = 0, pred_r = 0, r_lo = 1, r_hi = 0;
        int worse = 0, worse_s = 0, done = 0, single_pairs = 0, single_worse = 0;
        double single_worst = 0;
        // The simulator's own random sampler with the cell's band and tilt (the issue's
        // baseline): its poses know nothing of the margin, the receiver or the incidence.
        SimConfig sampler = cfg;
        sampler.robot.orientation_spread_deg = tilt;
        sampler.offset_min_fraction = std::sqrt(1 - band.second * band.second);
        sampler.offset_max_fraction = std::sqrt(1 - band.first * band.first);
        sampler.near_equator = 0;
        for (int c = 1; c <= cells; ++c) {
          CellDescription cell = cellFromSimConfig(cfg);
          cell.T_nominal = nominalOf(cfg.transform, nominal_mm, nominal_deg, 7919u * c);
          cell.nominal_translation_mm = declared_mm, cell.nominal_rotation_deg = declared_deg;
          cell.band_min = band.first, cell.band_max = band.second;
          cell.tilt_max_deg = Eigen::Vector3d(tilt, tilt, 60);
          cell.poses = 20;
          const std::uint64_t base = 100000ull * c;
          PosePlan plan;
          try {
            plan = planPoses(cell, c);
          } catch (const Error& e) {
            std::fprintf(stderr, "%s band %.2f-%.2f tilt %.0f cell %d: %s\n", preset, band.first, band.second, tilt, c,
                         e.what());
            continue;
          }
          for (const PoseGeometry& g : plan.poses) {
            r_lo = std::min(r_lo, g.section_radius / cell.sphere_radius);
            r_hi = std::max(r_hi, g.section_radius / cell.sphere_radius);
          }
          const std::vector<double> eps = errorsAt(cfg, cell, posesOf(plan.poses), noise, base + 1000);
          const double ep = meanOf(eps);
          double er = 0;
          for (int j = 0; j < randoms; ++j) {
            const std::vector<double> ers =
                errorsAt(cfg, cell, posesOf(randomFeasiblePoses(cell, 20, base + 50 + j)), noise, base + 3000 + 100 * j);
            er += meanOf(ers);
            // Single acquisitions paired by seed index: how often one planned calibration
            // comes out worse than one random one (the issue compared seed by seed).
            for (int m = 0; m < noise; ++m)
              if (std::isfinite(eps[m]) && std::isfinite(ers[m])) {
                ++single_pairs;
                single_worse += eps[m] > ers[m];
                single_worst = std::max(single_worst, eps[m] / ers[m]);
              }
          }
          er /= randoms;
          Poses drawn;
          for (const SimTruth::Sample& t : simulate(sampler, base + 77).truth.samples)
            if (t.role == Role::Calibrate) drawn.push_back(t.T_BE_true);
          const double es = meanError(cfg, cell, drawn, noise, base + 6000);
          sum_p += ep, sum_r += er, sum_s += es, worse += ep > er, worse_s += ep > es, ++done;
          pred_p += plan.prediction.working_volume_rms_mm;
          pred_r += sortedQuantile(plan.random_rms_mm, 0.5);
        }
        std::printf("| %s | %.2f-%.2f | %.0f | %.4f | %.4f | %.2f | %d of %d | %.4f | %.2f | %d of %d | %.2f-%.2f | "
                    "%.4f / %.4f | %d of %d (%.1fx) |\n",
                    preset, band.first, band.second, tilt, sum_p / done, sum_r / done, sum_p / sum_r, worse, done,
                    sum_s / done, sum_p / sum_s, worse_s, done, r_lo, r_hi, pred_p / done, pred_r / done, single_worse,
                    single_pairs, single_worst);
        std::fflush(stdout);
      }
}

}  // namespace

int main(int argc, char** argv) {
  int cells = 5, noise = 10, n_spread = 100, randoms = 3;
  std::string sample = "samples/paper-eye-to-hand", only;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--cells") cells = std::atoi(argv[i + 1]);
    else if (a == "--noise") noise = std::atoi(argv[i + 1]);
    else if (a == "--spread") n_spread = std::atoi(argv[i + 1]);
    else if (a == "--randoms") randoms = std::atoi(argv[i + 1]);
    else if (a == "--sample") sample = argv[i + 1];
    else if (a == "--preset") only = argv[i + 1];
    else if (a == "--grid") {
      // --grid NOMINAL_MM,NOMINAL_DEG (after --cells/--noise/--randoms): the grid only.
      // MM,DEG[,DECLARED_MM,DECLARED_DEG]: the nominal's true error and the uncertainty the
      // cell declares (default: the same).
      double mm = 1, deg = 0.3, dmm = -1, ddeg = -1;
      const int got = std::sscanf(argv[i + 1], "%lf,%lf,%lf,%lf", &mm, &deg, &dmm, &ddeg);
      if (got != 2 && got != 4) {
        std::fprintf(stderr, "--grid expects MM,DEG or MM,DEG,DECLARED_MM,DECLARED_DEG\n");
        return 2;
      }
      if (got == 2) dmm = mm, ddeg = deg;
      grid(cells, noise, randoms, mm, deg, dmm, ddeg);
      return 0;
    } else if (a == "--write-cell" && i + 2 < argc) {
      // The cell of a simulator preset as a cell file (samples/cells/).
      std::ofstream(argv[i + 2]) << formatCell(cellFromSimConfig(simPreset(argv[i + 1])));
      return 0;
    } else if (a == "--dump") {
      // Write the planned 20-pose set of cell seed 1 (eye-to-hand), simulated at noise seed 1.
      const SimConfig cfg = simPreset("paper");
      CellDescription cell = cellFromSimConfig(cfg);
      cell.T_nominal = nominalOf(cfg.transform, 3.0, 1.0, 7919u);
      const SimulatedDataset sim = simulateAtPoses(cfg, posesOf(planPoses(cell, 1).poses), 1);
      writeSimulatedDataset(sim, argv[i + 1], PoseConvention::Quaternion, PcdEncoding::Binary);
      return 0;
    }
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  for (const char* preset : {"paper", "eye-in-hand"}) {
    if (!only.empty() && only != preset) continue;
    const SimConfig cfg = simPreset(preset);
    const Poses hand = std::string(preset) == "paper" ? samplePoses(sample)
                                                      : [&] {
                                                          Poses p;
                                                          const SimulatedDataset s = simulate(cfg, 2021);
                                                          for (const auto& t : s.truth.samples)
                                                            if (t.role == Role::Calibrate) p.push_back(t.T_BE_true);
                                                          return p;
                                                        }();
    std::printf("\n### %s (%s), mean true working-volume RMS error over %d noise seeds, mm\n\n", preset,
                toString(cfg.setup).c_str(), noise);
    std::printf("| cell seed | planned 20 | planned 12 | random 20 (mean of %d sets) | %s | planned20 / random20 | "
                "planned12 / random20 | planned20 / hand |\n|---|---|---|---|---|---|---|---|\n",
                randoms, std::string(preset) == "paper" ? "sample's pattern (20)" : "simulate's pattern (20)");
    double sum_p20 = 0, sum_p12 = 0, sum_r = 0, sum_h = 0;
    for (int c = 1; c <= cells; ++c) {
      CellDescription cell = cellFromSimConfig(cfg);
      cell.T_nominal = nominalOf(cfg.transform, 3.0, 1.0, 7919u * c);
      cell.nominal_translation_mm = 3.0, cell.nominal_rotation_deg = 1.0;
      const std::uint64_t base = 100000ull * c;
      cell.poses = 20;
      const Poses p20 = posesOf(planPoses(cell, c).poses);
      CellDescription cell12 = cell;
      cell12.poses = 12;
      const Poses p12 = posesOf(planPoses(cell12, c).poses);
      const double e20 = meanError(cfg, cell, p20, noise, base + 1000);
      const double e12 = meanError(cfg, cell, p12, noise, base + 2000);
      double er = 0;
      for (int j = 0; j < randoms; ++j)
        er += meanError(cfg, cell, posesOf(randomFeasiblePoses(cell, 20, base + 50 + j)), noise, base + 3000 + 100 * j);
      er /= randoms;
      const double eh = meanError(cfg, cell, hand, noise, base + 9000);
      std::printf("| %d | %.4f | %.4f | %.4f | %.4f | %.2f | %.2f | %.2f |\n", c, e20, e12, er, eh, e20 / er, e12 / er,
                  e20 / eh);
      std::fflush(stdout);
      sum_p20 += e20, sum_p12 += e12, sum_r += er, sum_h += eh;
    }
    std::printf("| mean | %.4f | %.4f | %.4f | %.4f | %.2f | %.2f | %.2f |\n", sum_p20 / cells, sum_p12 / cells,
                sum_r / cells, sum_h / cells, sum_p20 / sum_r, sum_p12 / sum_r, sum_p20 / sum_h);

    if (n_spread < 2) continue;
    std::printf("\n### %s: predicted sigma vs spread over %d noise seeds (one pose set each; parent-frame axes)\n\n",
                preset, n_spread);
    std::printf("| pose set | seeds | quantity | predicted x y z | measured x y z | measured / predicted |\n"
                "|---|---|---|---|---|---|\n");
    CellDescription cell = cellFromSimConfig(cfg);
    cell.T_nominal = nominalOf(cfg.transform, 3.0, 1.0, 7919u);
    const Poses p20 = posesOf(planPoses(cell, 1).poses);
    spread("planned 20", cfg, cell, p20, n_spread, 7000000);
    spread("random 20", cfg, cell, posesOf(randomFeasiblePoses(cell, 20, 77)), n_spread, 8000000);
    spread("hand-made 20", cfg, cell, hand, n_spread, 9000000);
  }
  return 0;
}
