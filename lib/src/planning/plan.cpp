// SPDX-License-Identifier: BSD-3-Clause
// `spherecal plan`: candidates, selection, simulation at given poses (docs/planning.md,
// "The optimisation"); the output folder is plan_output.cpp's.
#include "spherecal/planning/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/dataset.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

using Rng = std::mt19937;

/// The generator of a 64-bit seed: seeded with the seed itself below 2^32 (as every plan so
/// far), from both halves above, where folding them (seed ^ seed >> 32) gave seeds 1 and
/// 2^32 + ... the same plan. `salt` makes another stream of the same seed.
Rng rngOf(std::uint64_t seed, std::uint32_t salt = 0) {
  const auto lo = static_cast<std::uint32_t>(seed), hi = static_cast<std::uint32_t>(seed >> 32);
  if (hi == 0) return Rng(lo ^ salt);
  std::seed_seq seq{lo ^ salt, hi};
  return Rng(seq);
}
double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

Eigen::Matrix3d expSo3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

/// One random pose: orientation uniform in the tilt box, sphere centre uniform over the
/// field of view with the section radius uniform over the band; the position follows.
Eigen::Isometry3d drawPose(const CellDescription& cell, Rng& rng) {
  Eigen::Vector3d w;
  for (int k = 0; k < 3; ++k) w[k] = degToRad(uniform(rng, -cell.tilt_max_deg[k], cell.tilt_max_deg[k] + 1e-12));
  const Eigen::Matrix3d R_BE = cell.reference_rotation * expSo3(w);
  const double R = cell.sphere_radius;
  const double r = R * uniform(rng, cell.band_min, cell.band_max);
  const double y = (uniform(rng, 0, 1) < 0.5 ? -1 : 1) * std::sqrt(std::max(0.0, R * R - r * r));
  const FieldOfView& f = cell.scanner.fov;
  const double z = uniform(rng, std::min(f.z_near, f.z_far), std::max(f.z_near, f.z_far));
  double x0, x1;
  f.xRange(z, x0, x1);
  const Eigen::Vector3d c(uniform(rng, x0, x1), y, z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_BE;
  if (cell.setup == Setup::EyeToHand)
    T.translation() = cell.T_nominal * c - R_BE * cell.sphere_center;
  else
    T.translation() = cell.sphere_center - R_BE * (cell.T_nominal * c);
  return T;
}

AlignedVector<PoseGeometry> feasibleCandidates(const CellDescription& cell, int count, Rng& rng, int& drawn) {
  AlignedVector<PoseGeometry> out;
  drawn = 0;
  const long max_draws = 200L * count + 10000;
  while (static_cast<int>(out.size()) < count && drawn < max_draws) {
    ++drawn;
    PoseGeometry g = poseGeometry(cell, drawPose(cell, rng));
    if (poseFeasible(cell, g)) out.push_back(g);
  }
  return out;
}

/// trace(M cov_66), cov = A^-1 B A^-1 (with a tiny ridge so that partial sets compare).
double objective(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& M, double ridge) {
  const int k = static_cast<int>(A.rows());
  Eigen::MatrixXd Ar = A;
  Ar.diagonal().array() += ridge;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(Ar);
  const Eigen::MatrixXd X = ldlt.solve(Eigen::MatrixXd::Identity(k, k));
  const Eigen::MatrixXd cov = X * B * X;
  return (M * cov.topLeftCorner(6, 6)).trace();
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& pose, double pos_sigma, double rot_sigma_rad, Rng& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d dp, w;
  for (int k = 0; k < 3; ++k) dp[k] = pos_sigma * n(rng);
  for (int k = 0; k < 3; ++k) w[k] = rot_sigma_rad * n(rng);
  Eigen::Isometry3d out = pose;
  out.linear() = expSo3(w) * pose.linear();
  out.translation() += dp;
  return out;
}

}  // namespace

double sortedQuantile(const std::vector<double>& v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double at = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(at);
  const double t = at - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] + t * (v[i + 1] - v[i]) : v[i];
}

AlignedVector<PoseGeometry> randomFeasiblePoses(const CellDescription& cell, int count, std::uint64_t seed) {
  validateCell(cell, "cell");
  Rng rng = rngOf(seed);
  int drawn = 0;
  AlignedVector<PoseGeometry> out = feasibleCandidates(cell, count, rng, drawn);
  if (static_cast<int>(out.size()) < count)
    throw DegenerateData("cell: only " + std::to_string(out.size()) + " feasible poses in " + std::to_string(drawn) +
                         " draws; widen the reach, tilt limits or section band");
  return out;
}

namespace {

/// What the selection scores: each candidate's information (A, B of its pose), the
/// working-volume metric and the ridge, over the first k unknowns.
struct PlanScoring {
  const AlignedVector<PoseInformation>& contrib;
  Eigen::MatrixXd M;
  double ridge = 0;
  int k = 6;

  double operator()(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) const { return objective(A, B, M, ridge); }
  Eigen::MatrixXd a(int c) const { return contrib[c].a.topLeftCorner(k, k); }
  Eigen::MatrixXd b(int c) const { return contrib[c].b.topLeftCorner(k, k); }
};

/// The chosen candidates and their summed information.
struct PlanSelection {
  std::vector<int> chosen;
  std::vector<char> used;
  Eigen::MatrixXd A, B;
};

/// Greedy: add the candidate that lowers the predicted working-volume error most, n times.
PlanSelection greedySelection(const PlanScoring& score, int n) {
  const std::size_t count = score.contrib.size();
  PlanSelection s;
  s.used.assign(count, 0);
  s.A = Eigen::MatrixXd::Zero(score.k, score.k);
  s.B = Eigen::MatrixXd::Zero(score.k, score.k);
  for (int j = 0; j < n; ++j) {
    int best = -1;
    double best_f = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < count; ++c) {
      if (s.used[c]) continue;
      const double f = score(s.A + score.a(static_cast<int>(c)), s.B + score.b(static_cast<int>(c)));
      if (f < best_f) best_f = f, best = static_cast<int>(c);
    }
    s.chosen.push_back(best);
    s.used[best] = 1;
    s.A += score.a(best);
    s.B += score.b(best);
  }
  return s;
}

/// Exchange (Fedorov): swap a chosen pose for a candidate while that lowers the error, at
/// most `passes` times over the set.
void exchangeSelection(const PlanScoring& score, int passes, PlanSelection& s) {
  const std::size_t count = score.contrib.size();
  double f_now = score(s.A, s.B);
  for (int pass = 0; pass < passes; ++pass) {
    bool improved = false;
    for (std::size_t i = 0; i < s.chosen.size(); ++i) {
      const int out_c = s.chosen[i];
      const Eigen::MatrixXd A0 = s.A - score.a(out_c);
      const Eigen::MatrixXd B0 = s.B - score.b(out_c);
      int best = -1;
      double best_f = f_now * (1 - 1e-9);
      for (std::size_t c = 0; c < count; ++c) {
        if (s.used[c]) continue;
        const double f = score(A0 + score.a(static_cast<int>(c)), B0 + score.b(static_cast<int>(c)));
        if (f < best_f) best_f = f, best = static_cast<int>(c);
      }
      if (best >= 0) {
        s.used[out_c] = 0;
        s.used[best] = 1;
        s.chosen[i] = best;
        s.A = A0 + score.a(best);
        s.B = B0 + score.b(best);
        f_now = best_f;
        improved = true;
      }
    }
    if (!improved) break;
  }
}

/// Random sets of n from the same feasible candidates, their predicted RMS sorted: the
/// baseline the user sees next to the plan (its own stream, so the plan does not depend on it).
std::vector<double> randomSetRms(const PlanScoring& score, int n, int sets, std::uint64_t seed) {
  const std::size_t count = score.contrib.size();
  std::vector<double> rms;
  Rng pick = rngOf(seed, 0x9e3779b9u);
  std::vector<int> order(count);
  for (std::size_t c = 0; c < count; ++c) order[c] = static_cast<int>(c);
  for (int set = 0; set < sets; ++set) {
    Eigen::MatrixXd Ar = Eigen::MatrixXd::Zero(score.k, score.k), Br = Eigen::MatrixXd::Zero(score.k, score.k);
    for (int j = 0; j < n; ++j) {  // partial Fisher-Yates: n distinct candidates
      std::swap(order[j], order[j + std::uniform_int_distribution<int>(0, static_cast<int>(count) - 1 - j)(pick)]);
      Ar += score.a(order[j]);
      Br += score.b(order[j]);
    }
    const double f = score(Ar, Br);
    if (std::isfinite(f) && f >= 0) rms.push_back(std::sqrt(f));
  }
  std::sort(rms.begin(), rms.end());
  return rms;
}

}  // namespace

PosePlan planPoses(const CellDescription& cell, std::uint64_t seed, const PlanOptions& options) {
  validateCell(cell, cell.path.empty() ? std::string("cell") : cell.path.string());
  PosePlan plan;
  plan.seed = seed;
  // The exchange picks among at least twice the poses it keeps.
  if (options.candidates < 2 * cell.poses)
    throw InvalidInput("--candidates " + std::to_string(options.candidates) + ": at least twice the poses planned (2 x " +
                       std::to_string(cell.poses) + " = " + std::to_string(2 * cell.poses) + ")");
  Rng rng = rngOf(seed);
  const AlignedVector<PoseGeometry> cand = feasibleCandidates(cell, options.candidates, rng, plan.candidates_drawn);
  plan.candidates_feasible = static_cast<int>(cand.size());
  const int n = cell.poses;
  if (static_cast<int>(cand.size()) < std::max(n, 2 * n))
    throw DegenerateData((cell.path.empty() ? std::string("cell") : cell.path.string()) + ": only " +
                         std::to_string(cand.size()) + " feasible poses in " + std::to_string(plan.candidates_drawn) +
                         " draws (need " + std::to_string(2 * n) +
                         "): widen robot.reach, robot.tilt_max_deg, section_band or max_incidence_deg, lower "
                         "nominal.uncertainty (every pose keeps the sphere that far inside the view), or check "
                         "scanner.receiver (a pose it cannot see is not feasible)");
  AlignedVector<PoseInformation> contrib;
  for (const PoseGeometry& g : cand) contrib.push_back(poseInformation(cell, g));
  double scale = 0;
  for (const PoseInformation& c : contrib) scale += c.a.trace();
  const PlanScoring score{contrib, workingVolumeMetric(cell), 1e-9 * scale / contrib.size(),
                          cell.estimate_center ? 9 : 6};
  PlanSelection selection = greedySelection(score, n);
  exchangeSelection(score, options.exchange_passes, selection);
  for (int c : selection.chosen) plan.poses.push_back(cand[c]);
  plan.prediction = predictAccuracy(cell, plan.poses, cell.estimate_center);
  plan.random_rms_mm = randomSetRms(score, n, options.random_sets, seed);
  if (!plan.prediction.valid)
    throw DegenerateData("cell: the planned poses do not determine the transform; widen the tilt limits");
  return plan;
}

SimulatedDataset simulateAtPoses(const SimConfig& cfg, const AlignedVector<Eigen::Isometry3d>& poses,
                                 std::uint64_t seed) {
  Rng rng = rngOf(seed);
  const double R = cfg.sphere_radius + cfg.radius_certificate_error;
  SimulatedDataset out;
  Dataset& ds = out.dataset;
  ds.setup = cfg.setup;
  ds.sphere_radius = cfg.sphere_radius;
  if (cfg.write_sphere_center) ds.sphere_center = cfg.sphere_center;
  ds.center_side = Side::Plus;
  ds.poses_path = "poses.csv";
  out.truth = simTruthHeader(cfg, seed);
  SimTruth& truth = out.truth;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Isometry3d& T_BE = poses[i];
    const Eigen::Vector3d c = cfg.setup == Setup::EyeToHand ? Eigen::Vector3d(cfg.transform.inverse() * (T_BE * cfg.sphere_center))
                                                            : Eigen::Vector3d((T_BE * cfg.transform).inverse() * cfg.sphere_center);
    const Side side = c.y() >= 0 ? Side::Plus : Side::Minus;
    char name[32];
    std::snprintf(name, sizeof name, "scans/%03zu.pcd", i);
    DatasetSample s;
    s.scan = name;
    s.scan_path = name;
    s.T_BE = perturb(T_BE, cfg.robot.position_sigma, degToRad(cfg.robot.rotation_sigma_deg), rng);
    s.side = cfg.write_sides ? side : kSideAuto;
    s.line = static_cast<int>(i) + 2;
    ds.samples.push_back(s);
    SimTruth::Sample ts;
    ts.scan = name;
    ts.T_BE_true = T_BE;
    ts.center_scanner = c;
    ts.section_radius = std::sqrt(std::max(0.0, R * R - c.y() * c.y()));
    ts.side = side;
    truth.samples.push_back(ts);
    const std::uint64_t profile_seed = (static_cast<std::uint64_t>(rng()) << 32) | rng();
    out.profiles.push_back(simulateProfile(cfg.scanner, c, R, profile_seed));
  }
  return out;
}

std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finiteProfiles(const SimulatedDataset& sim) {
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> out;
  for (const auto& cloud : sim.profiles) {
    auto f = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
    for (const pcl::PointXYZI& p : *cloud)
      if (std::isfinite(p.x) && std::isfinite(p.z)) f->push_back(p);
    out.push_back(f);
  }
  return out;
}

}  // namespace spherecal
