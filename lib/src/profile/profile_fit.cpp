// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/profile_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <pcl/sample_consensus/ransac.h>

#include "end_trimming.h"
#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"

namespace spherecal {

using profile_detail::trimDriftingEnds;
using profile_detail::trimEndRamp;

namespace {

/// Noise scale independent of any model: a profile is a function z(x) along the line, so
/// second differences of z over x-sorted points are ~ sqrt(6) sigma where the arc is
/// smooth; their median ignores the steep ends and the jumps to the background.
double localNoise(const std::vector<Eigen::Vector2d>& pts) {
  std::vector<Eigen::Vector2d> s = pts;
  std::sort(s.begin(), s.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
  std::vector<double> dd;
  dd.reserve(s.size());
  for (std::size_t i = 1; i + 1 < s.size(); ++i)
    dd.push_back(s[i - 1].y() - 2 * s[i].y() + s[i + 1].y());
  return robustSigma(dd) / std::sqrt(6.0);
}

double spread(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d lo = pts.front(), hi = pts.front();
  for (const Eigen::Vector2d& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

/// Circle by our Tukey model inside PCL RANSAC, for profiles with heavy background.
/// Returns the points within the consensus band of the refined circle.
bool sacCircle(const std::vector<Eigen::Vector2d>& pts, double threshold, double R, Circle& out,
               std::vector<Eigen::Vector2d>& band_points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(pts.size());
  for (const Eigen::Vector2d& p : pts)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), 0.0f, static_cast<float>(p.y())));
  auto model = pcl::make_shared<SampleConsensusModelTukeyCircle<pcl::PointXYZ>>(cloud);
  if (R > 0) model->setRadiusLimits(0.02 * R, 1.2 * R);
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, threshold);
  ransac.setMaxIterations(2000);
  ransac.setProbability(0.999);
  if (!ransac.computeModel()) return false;
  Eigen::VectorXf coeffs, refined;
  ransac.getModelCoefficients(coeffs);
  pcl::Indices inliers;
  ransac.getInliers(inliers);
  model->optimizeModelCoefficients(inliers, coeffs, refined);
  out = Circle{refined[0], refined[1], refined[2]};
  // A generous band around the refined circle: the final Tukey fit decides.
  pcl::Indices band;
  model->selectWithinDistance(refined, 3.0 * threshold, band);
  band_points.clear();
  for (pcl::index_t i : band) band_points.push_back(pts[i]);
  return band_points.size() >= 3;
}

constexpr double kBestTuning = 4.0;
constexpr int kPaperIterations = 1000;


std::string num(double v) { return formatSignificant(v, 4); }

/// The final circle must be the sphere's: a refit after SAC or trimming can slide onto the
/// background plate (a straight profile: r grows without bound) or a small cluster, and an
/// unsegmented fit (the paper's) of a profile with background converges nowhere or onto a
/// circle several R wide. Such a profile is rejected with the reason, never reported.
/// `scale`: the extent of the given points; `used`: the points entering the final fit.
void requireSphereSection(const CircleFit& fit, std::size_t used, double scale, double R,
                          const char* method) {
  const std::string who = std::string("profile fit") + (method ? std::string(" (") + method + ")" : "");
  if (fit.inliers < 3)
    throw DegenerateData(who + ": " + std::to_string(fit.inliers) + " inliers left, need at least 3");
  const Circle& fc = fit.circle;
  if (!std::isfinite(fc.x) || !std::isfinite(fc.z) || !std::isfinite(fc.r))
    throw DegenerateData(who + ": the fitted circle is not finite");
  if (R > 0 && fc.r > 1.2 * R)
    throw DegenerateData(who + ": fitted section radius " + num(fc.r) +
                         " mm is implausible for sphere radius " + num(R) + " mm (" +
                         num(fc.r / R) + " R > 1.2 R: background plate or a straight profile?)");
  // Best: a section of a sphere cannot be wider than the sphere. 3 % of R leaves room for a
  // certificate that differs from what the scanner sees (a radius offset of size, or a
  // nominal radius when it is estimated) and 4 standard deviations for the noise. A RANSAC
  // circle through the background plate and a few sphere points otherwise passed with
  // r = 1.1-1.2 R (test MostlyBackgroundIsRejectedNotReported).
  const double sd_r = std::sqrt(std::max(0.0, fit.covariance(2, 2)));
  if (!method && R > 0 && fc.r > 1.03 * R + 4 * sd_r)
    throw DegenerateData(who + ": fitted section radius " + num(fc.r) + " mm +- " + num(sd_r) +
                         " exceeds the sphere radius " + num(R) +
                         " mm: not a section of the sphere (background plate?)");
  if (!(fc.r < 10 * scale))
    throw DegenerateData(who + ": fitted radius " + num(fc.r) + " mm is " + num(fc.r / scale) +
                         "x the profile's extent " + num(scale) +
                         " mm: an almost straight profile, not a sphere section");
  const double inlier_fraction = double(fit.inliers) / double(used);
  if (inlier_fraction < 0.5)
    throw DegenerateData(who + ": only " + std::to_string(fit.inliers) + " of " +
                         std::to_string(used) +
                         " points fit the circle (need half): no clear sphere section");
}

}  // namespace

ProfileFitResult fitProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud,
                            const ProfileFitOptions& options) {
  if (options.sphere_radius < 0 || !std::isfinite(options.sphere_radius))
    throw InvalidInput("profile fit: sphere radius " + std::to_string(options.sphere_radius) +
                       ", expected >= 0");
  if (!(options.final_tuning == 0 || (options.final_tuning >= 2 && options.final_tuning <= 20)))
    throw InvalidInput("profile fit: final_tuning " + num(options.final_tuning) + ", expected 0 or 2..20");
  // Branch-free compaction of the finite points (most profiles have few NaN holes).
  std::vector<Eigen::Vector2d> pts(cloud.size());
  std::size_t m = 0;
  for (const pcl::PointXYZI& p : cloud) {
    pts[m] = Eigen::Vector2d(p.x, p.z);
    m += std::isfinite(p.x) && std::isfinite(p.z);
  }
  pts.resize(m);
  ProfileFitResult res;
  res.points = pts.size();
  if (pts.size() < 3)
    throw DegenerateData("profile fit: " + std::to_string(pts.size()) +
                         " finite points, need at least 3");
  const double R = options.sphere_radius;

  auto done = [&](CircleFit fit, std::size_t used) {
    res.fit = std::move(fit);
    res.used_points = used;
    res.outliers = res.points - res.fit.inliers;
    return res;
  };

  CircleFitOptions o;
  switch (options.method) {
    case ProfileFitMethod::LeastSquares:
      o.start = AlgebraicFit::Kasa;
      o.robust = false;
      o.geometric = false;
      return done(fitCircle(pts, o), pts.size());
    case ProfileFitMethod::PaperTukey:
      o.start = AlgebraicFit::Kasa;
      o.robust = true;
      o.weight = TukeyWeight::PaperCubic;
      o.tuning = 2.0;
      o.geometric = false;
      {
        // Issue 10: the paper's fit has no segmentation; on a profile with background it
        // can stop unconverged or on a circle of several R. Refused with the reason, as
        // Best's final checks (which it shares) refuse theirs.
        // The reweighted Kasa fit converges linearly (slowly on long real arcs): 50 passes
        // left 12 of HandEyeSync cam0's 18 plausible sections short of 1e-6; the paper
        // iterates to convergence, so we allow kPaperIterations before calling it a failure.
        o.max_iterations = kPaperIterations;
        CircleFit f = fitCircle(pts, o);
        if (!f.converged)
          throw DegenerateData("profile fit (paper): the Tukey iteration did not converge in " +
                               std::to_string(f.iterations) + " iterations (section radius " +
                               num(f.circle.r) + " mm" +
                               (R > 0 ? ", sphere radius " + num(R) + " mm" : std::string()) +
                               "): no clear sphere section");
        requireSphereSection(f, pts.size(), spread(pts), R, "paper");
        return done(std::move(f), pts.size());
      }
    case ProfileFitMethod::Best:
      break;
  }

  o.start = AlgebraicFit::Hyper;
  o.robust = true;
  o.weight = TukeyWeight::Biweight;
  o.tuning = kBestTuning;
  o.geometric = true;
  // The drift trimming below makes discrete decisions from the converged circle; at the
  // default 1e-6 its choices flip on a few of the ramp tests' seeds (measured: 1.39x ->
  // 1.56x of the clean error on the -y ramp): those decisions are made at 1e-9.
  o.tolerance = 1e-9;
  const double scale = spread(pts);
  // clearly: with room for the change between tolerances (a few inliers, ~1e-9 r).
  auto plausible = [&](const CircleFit& f, bool clearly) {
    const double inlier_fraction = double(f.inliers) / double(f.weights.size());
    const double m = clearly ? 0.99 : 1.0;
    if (inlier_fraction < (clearly ? 0.62 : 0.6)) return false;
    if (R > 0 && f.circle.r > 1.2 * m * R) return false;
    return f.circle.r < 10 * m * scale;  // an almost straight "arc": background dominated
  };

  std::vector<Eigen::Vector2d> used;
  CircleFit fit;
  // Most profiles need no trimming: fit at the default tolerance 1e-6 (already ~1e-9 r
  // after its last Newton step, the estimate within a few percent of its standard error of
  // the 1e-9 one; bench/results/fit.md) and keep that fit when it is clearly plausible and
  // clearly free of drift, i.e. the decisions hold with thresholds lowered by kMargin.
  // The trimming statistics scale with sigma, which the fit at tolerance tol leaves
  // self-consistent only to eps = max(1e-6, tol r sqrt(n) / sigma) relative (circle_fit.cpp;
  // 3.4 % for 800 points, r = 12 mm, sigma = 0.01 mm); the circle then moves by ~eps of
  // its standard error. Statistic / threshold moves by ~3 eps at most, so the shortcut is
  // taken only for 3 eps <= 1 - kMargin. Otherwise everything below runs at 1e-9 from the
  // start, exactly as without this shortcut.
  constexpr double kMargin = 0.75;
  try {
    CircleFitOptions coarse = o;
    coarse.tolerance = 1e-6;
    CircleFit quick = fitCircle(pts, coarse);
    const double eps = std::max(1e-6, coarse.tolerance * quick.circle.r *
                                          std::sqrt(double(pts.size())) /
                                          std::max(quick.sigma, 1e-300));
    if (quick.converged && 3 * eps <= 1 - kMargin && plausible(quick, true) &&
        trimDriftingEnds(pts, quick, kMargin).empty()) {
      used.swap(pts);  // pts is only read again on the !ok path below
      fit = std::move(quick);
    }
  } catch (const DegenerateData&) {
    // decided below at 1e-9, with the reason
  }
  const bool quick_ok = !used.empty();  // then trimming at margin 1 would cut nothing
  bool ok = quick_ok;
  std::string why;
  if (!ok) {
    used = pts;
    try {
      fit = fitCircle(used, o);
      ok = plausible(fit, false);
      if (!ok) why = "the direct fit left too few inliers";
    } catch (const DegenerateData& e) {
      why = e.what();
    }
  }
  const bool direct_ok = ok;
  // A refit from an intermediate circle: when that circle diverged (not finite), the profile
  // gives no centre (DegenerateData, a rejected sample) rather than an invalid-argument error
  // for the whole run (found by the planning evidence bench, one of 1,800 simulated fits).
  const auto refit = [&o](const std::vector<Eigen::Vector2d>& points, const Circle& from) {
    if (!std::isfinite(from.x) || !std::isfinite(from.z) || !std::isfinite(from.r) || !(from.r > 0))
      throw DegenerateData("profile fit: the fit diverged (circle not finite) on " + std::to_string(points.size()) +
                           " points");
    return fitCircle(points, from, o);
  };
  if (!ok) {
    // Heavy background or range clipping: consensus first, then the Tukey fit on the band.
    const double noise = localNoise(pts);
    const double threshold = std::max(4.0 * noise, 1e-6 * scale);
    Circle sac;
    std::vector<Eigen::Vector2d> band;
    if (!sacCircle(pts, threshold, R, sac, band))
      throw DegenerateData("profile fit: no circle found in " + std::to_string(pts.size()) +
                           " points (" + why + "; RANSAC found no consensus at " +
                           std::to_string(threshold) + ")");
    used = band;
    fit = refit(used, sac);
  }
  // One-sided end ramps: trim the detected ramp (one end per pass) and refit from the
  // untrimmed circle (measured: the same result as a fresh Hyper start, fewer iterations).
  // Two passes serve both ends; the further ones change nothing on the tests' arcs. A ramp
  // covers at most a third of the arc: trimming that would keep less than two thirds of the
  // points is not a ramp. Only for a direct fit that was plausible, i.e. a circle known to
  // be the sphere's: after RANSAC on a mostly-background profile the circle can be wrong, it
  // shows "ramps" at both ends, and trimming them left r = 1.1-1.2 R circles on 40-point
  // sphere sections that passed every check below (test MostlyBackgroundIsRejectedNotReported);
  // the region-mean trimming's refits then expose such a circle, as before.
  const std::size_t ramp_min_kept = (2 * used.size() + 2) / 3;
  for (int pass = 0; pass < 4 && !quick_ok && direct_ok; ++pass) {
    std::vector<Eigen::Vector2d> kept = trimEndRamp(used, fit);
    if (kept.size() < std::max<std::size_t>(10, ramp_min_kept)) break;
    used = std::move(kept);
    fit = refit(used, fit.circle);
  }
  // Other one-sided drifts at the arc ends: drop them and refit until none is left (each
  // refit absorbs less of the drift, so the next pass sees more of it). After the ramp
  // trimming this finds nothing on the tests' arcs (ramps, clipping, everything at once).
  // A floor on what the drift trimming keeps, half of the points it is given (issue 10: it
  // had none beyond 10 points, and six passes of up to a third per end can eat an arc whose
  // residuals bow, e.g. a wrong radius or a scanner scale error). Measured with the floor
  // (accuracy bench, 20 seeds): `hard` true mean 0.0244 -> 0.0246 mm, the other presets and
  // the labelled real set unchanged; a 2/3 floor cost `hard` 0.0244 -> 0.0266.
  const std::size_t drift_floor = (used.size() + 1) / 2;
  for (int pass = 0; pass < 6 && !quick_ok; ++pass) {
    std::vector<Eigen::Vector2d> kept = trimDriftingEnds(used, fit);
    if (kept.size() < std::max<std::size_t>(10, drift_floor)) break;
    used = std::move(kept);
    fit = refit(used, fit.circle);
  }
  // After RANSAC the circle can be a wrong one through the background plate and a few
  // sphere points (test MostlyBackgroundIsRejectedNotReported); the white-noise drift
  // trimming's refits used to expose it (they slide to an implausible circle). That probe
  // still runs, but only as a check: its cuts are not kept (on real arcs the white-noise
  // thresholds fire on ~69 % of good arcs), its failure rejects the profile.
  if (!direct_ok) {
    std::vector<Eigen::Vector2d> probe = used;
    CircleFit pf = fit;
    for (int pass = 0; pass < 6; ++pass) {
      std::vector<Eigen::Vector2d> kept = trimDriftingEnds(probe, pf, 1.0, false);
      if (kept.size() < 10) break;
      probe = std::move(kept);
      pf = refit(probe, pf.circle);
    }
    if (probe.size() != used.size()) requireSphereSection(pf, probe.size(), scale, R, nullptr);
  }
  // The final circle: the same Tukey fit with a wider tuning constant, from the decided
  // circle on the decided points. Real residuals correlate along the arc and undulate (issue
  // 10), so that good points near the arc ends sit at 2-3 sigma for stretches; tuning 4 gives
  // them weights 0.3-0.6 and the centre moves with them. Chosen on the labelled real set's
  // train split (centre error against the geometric fit of the labelled arc, tunings 4, 4.5,
  // 4.75, 5, 5.25, 5.5): 5 is the smallest with no train profile above 0.1 mm (4: 3 of them,
  // max 0.143 mm); on the test split p99 0.051 -> 0.022 mm, max 0.061 -> 0.050 mm, median
  // 0.0079 -> 0.0094 mm; repeat-capture spread p90 0.0068 -> 0.0067 mm; HandEyeSync honest
  // LOO unchanged within 0.004 mm; simulator true error no worse (bench/results/realdata.md,
  // accuracy.md). The decisions above stay at tuning 4: they need the sharper rejection.
  if (options.final_tuning > 0) {
    CircleFitOptions final_options = o;
    final_options.tuning = options.final_tuning;
    // No decision depends on this fit: the library's default tolerance (1e-6 relative, the
    // estimate within a few percent of its standard error of the 1e-9 one) instead of the
    // decisions' 1e-9. Measured (bench_fit, same run): the final fit at 1e-9 made `best`
    // 1.8x slower (800 points 21.7 -> 39.8 us).
    final_options.tolerance = 1e-6;
    // It may only re-weight what the decisions kept, not take up new structure: kept when its
    // inliers grow by at most 10 % (+5) and its centre moves by less than 5 sigma. On all of
    // a RANSAC band, 40 sphere points among 760 of a plate otherwise slid onto the plate (r 12
    // -> 17.7 mm, test MostlyBackgroundIsRejectedNotReported).
    const Circle& from = fit.circle;
    if (std::isfinite(from.x) && std::isfinite(from.z) && std::isfinite(from.r) && from.r > 0) {
      CircleFit wide = fitCircle(used, from, final_options);
      const double moved = std::hypot(wide.circle.x - from.x, wide.circle.z - from.z);
      if (wide.inliers <= fit.inliers + fit.inliers / 10 + 5 && moved < 5 * fit.sigma &&
          std::abs(wide.circle.r - from.r) < 5 * fit.sigma)
        fit = std::move(wide);
    }
  }
  requireSphereSection(fit, used.size(), scale, R, nullptr);
  ProfileFitResult out = done(std::move(fit), used.size());
  return out;
}

}  // namespace spherecal
