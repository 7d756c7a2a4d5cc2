// SPDX-License-Identifier: BSD-3-Clause
// Honest leave-one-out on real hand-eye datasets: for each method, hold out every
// sample in turn (gate-rejected ones included), calibrate on the others with the gate running
// inside the fold, and predict the held-out sample's sphere centre. The error is formats.md's
// residual of the held-out sample under the fold's calibration.
//
//   realdata_loo [--diagnostics] DATASET.yaml...
//
// Methods: paper-baseline, paper, best (the library's calibrate(), as `spherecal calibrate`),
// and plain: MSAC + direct robust circle fit (no trimming) into the rigid SE(3) solver.
// --diagnostics adds variants that say where best's figure comes from (addDiagnostics).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "end_margin.h"
#include "plain_fit.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/section.h"
#include "spherecal/io/profile.h"
#include "spherecal/registration/observation.h"

namespace {

using namespace spherecal;
using Cloud = pcl::PointCloud<pcl::PointXYZI>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// e_i of formats.md for an affine or rigid 4x4 `m` and sphere centre `p`.
double predictError(Setup setup, const ScannerTransform& transform, const Eigen::Vector3d& p,
                    const Eigen::Isometry3d& T_BE, const Eigen::Vector3d& c) {
  const Eigen::Vector3d mc = transform.apply(c);
  if (setup == Setup::EyeInHand) return (T_BE * mc - p).norm();
  return (mc - T_BE * p).norm();
}

struct Row {
  std::string method;
  std::size_t n = 0, fitted = 0, used_full = 0, folds_failed = 0;
  std::vector<double> errors;  // one per held-out sample with a centre and a fold solution
  std::optional<double> printed_mean, printed_max;
  double full_rms = kNaN;
  std::vector<ModelScore> models;  // method best: each model's honest LOO (the result's `models:`)
  std::string model;               // and the one chosen
  // Per sample (NaN where not computed): section radius, full-fit weight, honest LOO error.
  std::vector<double> radius, weight, held;
  // Per held-out sample with a fold covariance (best's solver): e^T S^-1 e with S the
  // prediction's covariance (the fold's 9x9 parameter covariance propagated, plus the
  // held-out centre's covariance and the robot noise), and sqrt(trace S) split in parts.
  std::vector<double> z2, sd_param, sd_noise, checked_error;
  std::vector<char> checked_rejected;  // the full fit's gate rejected that sample
  void resize(std::size_t count) {
    n = count;
    radius.assign(n, kNaN);
    weight.assign(n, kNaN);
    held.assign(n, kNaN);
  }
};

void print(const std::string& set, const Row& r) {
  double sum = 0, mx = 0;
  for (double e : r.errors) {
    sum += e;
    mx = std::max(mx, e);
  }
  const double mean = r.errors.empty() ? kNaN : sum / static_cast<double>(r.errors.size());
  std::printf("| %s | %s | %zu | %zu | %zu | %.3f | %.3f | %.3f | %zu | %s | %.3f |\n", set.c_str(),
              r.method.c_str(), r.n, r.fitted, r.used_full, mean, bench::percentile(r.errors, 0.5), mx,
              r.folds_failed,
              r.printed_mean ? (std::to_string(*r.printed_mean).substr(0, 5) + " / " +
                                std::to_string(*r.printed_max).substr(0, 5)).c_str()
                             : "-",
              r.full_rms);
}

Row viaCalibrate(const Dataset& ds, const std::vector<Cloud::ConstPtr>& clouds, HandEyeMethod method,
                 const std::string& label = {}) {
  Row row;
  row.method = label.empty() ? toString(method) : label;
  row.resize(ds.samples.size());
  CalibrationOptions opt;
  opt.method = method;
  opt.leave_one_out = true;
  CalibrationResult full;
  try {
    full = calibrate(ds, [&](std::size_t i) { return clouds[i]; }, opt);
  } catch (const DegenerateData& e) {
    // e.g. paper with too few sections in the paper's band: a refusal, reported as such.
    row.method += " (refused: " + std::string(e.what()).substr(std::string(e.what()).find(": ") + 2) + ")";
    return row;
  }
  row.printed_mean = full.loo_mean;
  row.printed_max = full.loo_max;
  row.full_rms = full.calibrate.rms;
  row.models = full.models;
  row.model = full.model;
  for (std::size_t i = 0; i < row.n; ++i) {
    const SampleResult& s = full.samples[i];
    row.fitted += std::isfinite(s.section_radius);
    row.used_full += s.used;
    row.radius[i] = s.section_radius;
    row.weight[i] = s.weight;
  }
  opt.leave_one_out = false;
  for (std::size_t i = 0; i < row.n; ++i) {
    const SampleResult& held = full.samples[i];
    if (!std::isfinite(held.center_scanner.x())) continue;  // its profile gave no centre
    Dataset fold = ds;
    fold.samples.erase(fold.samples.begin() + static_cast<std::ptrdiff_t>(i));
    std::vector<std::size_t> map;
    for (std::size_t j = 0; j < row.n; ++j)
      if (j != i) map.push_back(j);
    try {
      const CalibrationResult r = calibrate(fold, [&](std::size_t k) { return clouds[map[k]]; }, opt);
      row.errors.push_back(predictError(ds.setup, r.transform, r.sphere_center, ds.samples[i].T_BE, held.center_scanner));
      row.held[i] = row.errors.back();
    } catch (const DegenerateData&) {
      ++row.folds_failed;
    }
  }
  return row;
}

/// Are the fold's standard deviations honest on the held-out sample? The residual in the
/// solver's frame (eye-in-hand: flange, e = R c + t - T_BE^-1 p; eye-to-hand: base,
/// e = R c + t - T_BE p), its Jacobian in (rotation vector about the parent's axes,
/// translation, sphere centre), and S = J C J^T + kappa^2 R S_c R^T + sigma_r^2 I (the fold's noise model).
/// The noise terms are the fold's own noise model (estimated robot sigma and circle-fit
/// covariance scale, or the given robot sigma).
void predictionCheck(Setup setup, const HandEyeSolution& s, const HandEyeObservation& o, Row& row) {
  const double robot_sigma = s.robot_noise ? s.robot_noise->sigma_mm : 0.0;
  const double fit_scale = s.robot_noise ? s.robot_noise->profile_scale : 1.0;
  const Eigen::Isometry3d T = s.transform.isometry();
  const Eigen::Matrix3d R = T.linear();
  const Side side = o.side == Side::Auto ? Side::Plus : o.side;  // these sets state their side
  const Eigen::Vector3d c = centerWithSide(o, side);
  const Eigen::Vector3d q = R * c;
  const Eigen::Matrix3d A = setup == Setup::EyeInHand ? Eigen::Matrix3d(o.T_BE.linear().transpose())
                                                      : Eigen::Matrix3d(o.T_BE.linear());
  const Eigen::Vector3d b = setup == Setup::EyeInHand ? Eigen::Vector3d(-o.T_BE.linear().transpose() * o.T_BE.translation())
                                                      : Eigen::Vector3d(o.T_BE.translation());
  const Eigen::Vector3d e = q + T.translation() - A * s.sphere_center - b;
  Eigen::Matrix<double, 3, 9> J;
  Eigen::Matrix3d qx;
  qx << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
  J.block<3, 3>(0, 0) = -qx;
  J.block<3, 3>(0, 3) = Eigen::Matrix3d::Identity();
  J.block<3, 3>(0, 6) = -A;
  const Eigen::Matrix3d Sc = fit_scale * fit_scale * covarianceWithSide(o, side);
  const Eigen::Matrix3d Sp = J * s.covariance * J.transpose();
  const Eigen::Matrix3d Sn = R * Sc * R.transpose() + robot_sigma * robot_sigma * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d S = Sp + Sn;
  row.z2.push_back(e.dot(S.ldlt().solve(e)));
  row.checked_error.push_back(e.norm());
  row.sd_param.push_back(std::sqrt(Sp.trace()));
  row.sd_noise.push_back(std::sqrt(Sn.trace()));
}

/// One row of the sigma check (predictionCheck).
void checkRow(const std::string& set, const Row& r) {
  // All held-out samples, then those the full fit's gate kept (a rejected one is an outlier
  // of the model, so its error is not what a standard deviation describes).
  const bool any_rejected = std::find(r.checked_rejected.begin(), r.checked_rejected.end(), 1) != r.checked_rejected.end();
  for (const bool kept_only : {false, true}) {
    if (kept_only && !any_rejected) break;
    std::vector<double> z2;
    double e2 = 0, s2 = 0, p = 0, n = 0;
    for (std::size_t i = 0; i < r.z2.size(); ++i) {
      if (kept_only && r.checked_rejected[i]) continue;
      z2.push_back(r.z2[i] / 3);
      e2 += r.checked_error[i] * r.checked_error[i];
      s2 += r.sd_param[i] * r.sd_param[i] + r.sd_noise[i] * r.sd_noise[i];
      p += r.sd_param[i];
      n += r.sd_noise[i];
    }
    if (z2.empty()) continue;
    double mz = 0;
    for (double v : z2) mz += v / static_cast<double>(z2.size());
    const double m = static_cast<double>(z2.size());
    std::printf("| %s | %s | %s | %zu | %.2f | %.2f | %.2f | %.3f, %.3f |\n", set.c_str(), r.method.c_str(),
                kept_only ? "kept by the gate" : "all", z2.size(), mz, bench::percentile(z2, 0.5), std::sqrt(e2 / s2), p / m,
                n / m);
  }
}

/// Circle of one profile for the SE(3) baselines. \throws DegenerateData.
using CircleOf = std::function<CircleFit(const Cloud&, double sphere_radius)>;

/// `gate`: the solver's chi-square rejection on (as `best`) or off (every sample kept).
Row plain(const Dataset& ds, const std::vector<Cloud::ConstPtr>& clouds, const std::string& name,
          const CircleOf& circleOf, bool gate) {
  Row row;
  row.method = name + (gate ? "" : ", no gate");
  row.resize(ds.samples.size());
  AlignedVector<HandEyeObservation> obs;
  std::vector<std::size_t> index;  // sample of each observation
  for (std::size_t i = 0; i < row.n; ++i) {
    try {
      const CircleFit fit = circleOf(*clouds[i], ds.sphere_radius);
      row.radius[i] = fit.circle.r;
      const SectionCenter sc = sectionToSphereCenter(fit, ds.sphere_radius, Side::Plus);
      HandEyeObservation o;
      o.x = sc.center.x();
      o.z = sc.center.z();
      o.d = sc.d;
      o.covariance = sc.covariance;
      o.side = ds.samples[i].side;
      o.T_BE = ds.samples[i].T_BE;
      obs.push_back(o);
      index.push_back(i);
    } catch (const DegenerateData&) {
    }
  }
  row.fitted = obs.size();
  HandEyeOptions opt;
  opt.setup = ds.setup;
  opt.method = HandEyeMethod::Best;
  opt.sphere_center = ds.sphere_center;
  if (!gate) opt.outlier_gate = 1e12;  // must be finite; no whitened residual comes near
  const HandEyeSolution full = solveHandEye(obs, opt);
  row.printed_mean = full.loo_mean;
  row.printed_max = full.loo_max;
  double s2 = 0;
  std::size_t used = 0;
  for (std::size_t k = 0; k < obs.size(); ++k) row.weight[index[k]] = full.weights[k];
  for (std::size_t k = 0; k < obs.size(); ++k)
    if (full.weights[k] > 0) {
      ++used;
      s2 += full.residuals[k] * full.residuals[k];
    }
  row.used_full = used;
  row.full_rms = used ? std::sqrt(s2 / static_cast<double>(used)) : kNaN;
  opt.leave_one_out = false;
  for (std::size_t k = 0; k < obs.size(); ++k) {
    AlignedVector<HandEyeObservation> fold = obs;
    fold.erase(fold.begin() + static_cast<std::ptrdiff_t>(k));
    try {
      const HandEyeSolution s = solveHandEye(fold, opt);
      row.errors.push_back(handEyeResidual(ds.setup, s.transform, s.sphere_center, obs[k]));
      row.held[index[k]] = row.errors.back();
      if (s.covariance_valid && s.transform.isRigid()) {
        predictionCheck(ds.setup, s, obs[k], row);
        row.checked_rejected.push_back(full.weights[k] == 0);
      }
    } catch (const DegenerateData&) {
      ++row.folds_failed;
    }
  }
  return row;
}

/// --diagnostics: where best's honest LOO comes from on a set. Best's own circles (fitProfile)
/// into the same SE(3) solve as the plain baselines, which reproduces best when the fit is all
/// that differs; the same with the opt-in ArcTrim cut; with a floor on each circle's sigma_r
/// (a systematic radius error: it weights down d = sqrt(R^2 - r^2) where r is near R); and
/// with the sphere radius fixed at other values than the dataset's (R_eff of the sections);
/// and refitted without the last degrees of each arc end (end_margin.h).
void addDiagnostics(const Dataset& ds, const std::vector<Cloud::ConstPtr>& clouds, const CircleOf& direct4,
                    std::vector<Row>& rows) {
  auto best = [](std::optional<ArcTrimOptions> trim, double floor_r) -> CircleOf {
    return [trim, floor_r](const Cloud& c, double r) {
      ProfileFitOptions o;
      o.sphere_radius = r;
      o.arc_trim = trim;
      CircleFit f = fitProfile(c, o).fit;
      f.covariance(2, 2) += floor_r * floor_r;
      return f;
    };
  };
  auto fmt = [](double v, int digits) {
    char b[32];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return std::string(b);
  };
  rows.push_back(plain(ds, clouds, "best circles, SE(3)", best(std::nullopt, 0), true));
  rows.push_back(plain(ds, clouds, "best circles, SE(3)", best(std::nullopt, 0), false));  // does the gate earn its place?
  // The cut's apex towards the frame's origin (the default), and towards +z (a sensor far along
  // +z: the arcs of these sets face +z, and the origin lies up to ~60 deg off their middle).
  for (bool up : {false, true})
    for (double apex : {80.0, 70.0, 60.0}) {
      ArcTrimOptions t;
      t.max_angle_from_apex_deg = apex;
      if (up) t.sensor_origin = Eigen::Vector2d(0.0, 1e4);
      rows.push_back(plain(ds, clouds, "best circles + arc_trim " + fmt(apex, 0) + " deg" + (up ? " about +z" : "") + ", SE(3)",
                           best(t, 0), true));
    }
  for (double margin : {1.0, 2.0, 5.0}) {
    const CircleOf trimmed = [margin](const Cloud& c, double r) {
      ProfileFitOptions o;
      o.sphere_radius = r;
      return bench::withEndMargin(c, fitProfile(c, o), margin);
    };
    rows.push_back(plain(ds, clouds, "best circles, end margin " + fmt(margin, 0) + " deg", trimmed, true));
  }
  for (double floor_r : {0.02, 0.05, 0.1, 0.2})
    rows.push_back(plain(ds, clouds, "best circles, sigma_r floor " + fmt(floor_r, 2) + " mm", best(std::nullopt, floor_r), true));
  for (double floor_r : {0.05, 0.2}) {
    const CircleOf floored = [floor_r, direct4](const Cloud& c, double r) {
      CircleFit f = direct4(c, r);
      f.covariance(2, 2) += floor_r * floor_r;
      return f;
    };
    rows.push_back(plain(ds, clouds, "direct Tukey c=4, sigma_r floor " + fmt(floor_r, 2) + " mm", floored, true));
  }
  for (double radius : {39.3, 39.5, 39.7, 39.9, 40.1}) {
    Dataset fixed = ds;
    fixed.sphere_radius = radius;
    rows.push_back(plain(fixed, clouds, "best circles, R fixed " + fmt(radius, 1), best(std::nullopt, 0), true));
    rows.push_back(plain(fixed, clouds, "direct Tukey c=4, R fixed " + fmt(radius, 1), direct4, true));
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> manifests;
  bool diagnostics = false;
  for (int a = 1; a < argc; ++a) {
    if (std::string(argv[a]) == "--diagnostics")
      diagnostics = true;
    else
      manifests.push_back(argv[a]);
  }
  if (manifests.empty()) {
    std::cerr << "usage: realdata_loo [--diagnostics] DATASET.yaml...\n";
    return 2;
  }
  struct Set {
    std::string name;
    std::vector<std::string> scans;
    std::vector<std::size_t> points, best_used;
    std::vector<Row> rows;
    std::vector<Row> diagnostics;  // --diagnostics: the variants below, not methods
  };
  std::vector<Set> sets;
  try {
    for (const std::string& manifest : manifests) {
      const Dataset ds = loadDataset(manifest);
      Set set;
      set.name = std::filesystem::path(manifest).parent_path().filename().string();
      std::vector<Cloud::ConstPtr> clouds;
      for (const DatasetSample& s : ds.samples) {
        clouds.push_back(loadProfile(s.scan_path, ds.unit_scale).cloud);
        set.scans.push_back(s.scan);
        set.points.push_back(clouds.back()->size());
        ProfileFitOptions o;
        o.sphere_radius = ds.sphere_radius;
        try {
          set.best_used.push_back(fitProfile(*clouds.back(), o).used_points);
        } catch (const DegenerateData&) {
          set.best_used.push_back(0);
        }
      }
      for (HandEyeMethod m : {HandEyeMethod::PaperBaseline, HandEyeMethod::Paper, HandEyeMethod::Best})
        set.rows.push_back(viaCalibrate(ds, clouds, m));
      const CircleOf msac = [](const Cloud& c, double r) { return bench::plainFit(c, r).fit; };
      // The same without MSAC: the direct robust fit on every point (Liu's tuning 2, Best's 4).
      auto direct = [](double tuning) -> CircleOf {
        return [tuning](const Cloud& c, double) {
          std::vector<Eigen::Vector2d> pts;
          for (const auto& p : c)
            if (std::isfinite(p.x) && std::isfinite(p.z)) pts.emplace_back(p.x, p.z);
          CircleFitOptions o;
          o.tuning = tuning;
          return fitCircle(pts, o);
        };
      };
      for (bool gate : {true, false}) set.rows.push_back(plain(ds, clouds, "plain (MSAC+Tukey, SE(3))", msac, gate));
      // paper without the paper's section band (every calibrate section used): the real sets'
      // sections lie mostly outside [13/15, 1] R, so the banded paper method refuses them.
      Dataset all_sections = ds;
      all_sections.section_band_low = 0;
      all_sections.section_band_high = 1.5;
      set.rows.push_back(viaCalibrate(all_sections, clouds, HandEyeMethod::Paper, "paper, all sections (section_band [0, 1.5])"));
      set.rows.push_back(plain(ds, clouds, "direct Tukey c=2, SE(3)", direct(2.0), false));
      for (bool gate : {true, false}) set.rows.push_back(plain(ds, clouds, "direct Tukey c=4, SE(3)", direct(4.0), gate));
      if (diagnostics) addDiagnostics(ds, clouds, direct(4.0), set.diagnostics);
      sets.push_back(std::move(set));
    }
    std::printf("| set | method | samples | fitted | used (full fit) | honest LOO mean | median | max | failed folds | LOO in result (mean / max) | full-fit rms |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Set& set : sets)
      for (const Row& r : set.rows) print(set.name, r);
    // Is best's difference from each baseline more than the folds' scatter? Paired by held-out
    // sample (both errors finite): mean of e_best - e_other and its standard error.
    std::printf("\n| set | best vs | paired samples | best / other (mean) | mean of e_best - e_other | its standard error | t |\n"
                "|---|---|---|---|---|---|---|\n");
    for (const Set& set : sets)
      for (std::size_t k = 0; k < set.rows.size(); ++k) {
        if (k == 2) continue;
        std::vector<double> d;
        double sb = 0, so = 0;
        for (std::size_t i = 0; i < set.scans.size(); ++i)
          if (std::isfinite(set.rows[2].held[i]) && std::isfinite(set.rows[k].held[i])) {
            d.push_back(set.rows[2].held[i] - set.rows[k].held[i]);
            sb += set.rows[2].held[i];
            so += set.rows[k].held[i];
          }
        if (d.size() < 2) continue;
        double mean = 0, var = 0;
        for (double v : d) mean += v / static_cast<double>(d.size());
        for (double v : d) var += (v - mean) * (v - mean) / static_cast<double>(d.size() - 1);
        const double se = std::sqrt(var / static_cast<double>(d.size()));
        std::printf("| %s | %s | %zu | %.3f | %+.4f | %.4f | %+.2f |\n", set.name.c_str(), set.rows[k].method.c_str(), d.size(),
                    sb / so, mean, se, se > 0 ? mean / se : 0.0);
      }
    // The fold's own standard deviations against the held-out error (the SE(3) rows: best's
    // solver with the honest covariance). Honest: mean e^T S^-1 e / 3 near 1.
    std::printf("\n| set | method | held-out samples | n | mean e'S^-1e / 3 | median / 3 | rms e / rms sqrt(tr S) | mean sqrt(tr) parameters, noise (mm) |\n"
                "|---|---|---|---|---|---|---|---|\n");
    for (const Set& set : sets)
      for (const Row& r : set.rows)
        if (!r.z2.empty()) checkRow(set.name, r);
    // best's own circles in the same solve (reproduces best): with --diagnostics.
    for (const Set& set : sets)
      for (const Row& r : set.diagnostics)
        if (r.method == "best circles, SE(3)" && !r.z2.empty()) checkRow(set.name, r);
    // Method best's model comparison (each model's honest LOO, gate inside every fold).
    std::printf("\n| set | model | honest LOO mean | max | R_eff (mm) | s_x, s_z | chosen |\n|---|---|---|---|---|---|---|\n");
    for (const Set& set : sets)
      for (const ModelScore& m : set.rows[2].models)
        std::printf("| %s | %s | %.3f | %.3f | %s | %s | %s |\n", set.name.c_str(), m.name.c_str(), m.loo_mean, m.loo_max,
                    m.sphere_radius_effective ? std::to_string(*m.sphere_radius_effective).substr(0, 6).c_str() : "-",
                    m.scanner_scale ? (std::to_string((*m.scanner_scale)(0)).substr(0, 7) + ", " +
                                       std::to_string((*m.scanner_scale)(1)).substr(0, 7)).c_str()
                                    : "-",
                    m.chosen ? "yes" : "");
    // Per sample: where the errors come from. Rows 0-2 paper-baseline, paper, best; 3 plain
    // MSAC + Tukey (gate); 6 direct c = 4 (no gate). Weight 0 = rejected by that method's gate.
    for (const Set& set : sets) {
      std::printf("\n%s, per sample: section radius r (mm), full-fit weight w, honest LOO error e (mm)\n\n", set.name.c_str());
      std::printf("| scan | points | best used | r p-base | r paper | r best | r plain | r direct | w paper | w best | w plain | e p-base | e paper | e best | e plain | e direct no gate |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
      const std::vector<Row>& r = set.rows;
      for (std::size_t i = 0; i < set.scans.size(); ++i)
        std::printf("| %s | %zu | %zu | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.2f | %.2f | %.3f | %.3f | %.3f | %.3f | %.3f |\n",
                    set.scans[i].c_str(), set.points[i], set.best_used[i], r[0].radius[i], r[1].radius[i], r[2].radius[i],
                    r[3].radius[i], r[6].radius[i], r[1].weight[i], r[2].weight[i], r[3].weight[i], r[0].held[i],
                    r[1].held[i], r[2].held[i], r[3].held[i], r[6].held[i]);
    }
    if (diagnostics) {
      std::printf("\nDiagnostics (--diagnostics): variants of the SE(3) baseline, not methods; the fixed-radius rows\n"
                  "choose R on the data they are scored on, so they are not honest LOO of a method\n\n");
      std::printf("| set | variant | samples | fitted | used (full fit) | honest LOO mean | median | max | failed folds | LOO in result (mean / max) | full-fit rms |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
      for (const Set& set : sets)
        for (const Row& r : set.diagnostics) print(set.name, r);
    }
  } catch (const std::exception& e) {
    std::cerr << "realdata_loo: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
