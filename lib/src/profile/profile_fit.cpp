// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/profile/profile_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <pcl/point_types.h>

#include "spherecal/error.h"
#include "spherecal/types.h"
#include "spherecal/profile/impl/profile_fit.hpp"
#include "spherecal/geometry/arc_ends.h"

namespace spherecal {

namespace {



constexpr double kBestTuning = 4.0;
constexpr int kPaperIterations = 1000;





/// localNoise's neighbour choice: the point nearest to s[i] among the ranks [lo, hi] at a
/// distance > 0 and, with `u`, on the other side of s[i] (u . v < 0); ties go to the lowest
/// rank, as a scan in rank order with a strict < finds. `s` is sorted by x, so a direction is
/// left once the x gap alone exceeds the best distance found (exact: d >= dx^2 in floating
/// point too). -1 when there is none. `up_first`: the higher ranks are scanned first; the
/// answer does not depend on it (the smallest (d, rank) of the window, the pruning exact), only
/// the work: for the other side of `u`, scanning away from u first finds a candidate at
/// once, and the pruning then cuts the scan on u's side, where few points qualify
/// (callgrind 2026-12-24, `batch` of 20 x 30 paper profiles: localNoise 87.8 M -> 75.9 M; the
/// search templated on u and unrolled into its two directions: -> 62.8 M).
/// WithU: the search on the other side of `u` (else u is not read).
template <bool WithU>
int nearestInWindow(const std::vector<Eigen::Vector2d>& s, int i, int lo, int hi, const Eigen::Vector2d& u,
                    bool up_first) {
  const Eigen::Vector2d p = s[i];
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  auto consider = [&](int j) {  // false: the x gap alone exceeds best_d, leave this direction
    const Eigen::Vector2d v = s[j] - p;
    if (v.x() * v.x() > best_d) return false;
    const double d = v.squaredNorm();
    if (d > 0 && (!WithU || u.dot(v) < 0) && (d < best_d || (d == best_d && j < best))) best_d = d, best = j;
    return true;
  };
  auto up = [&] {
    for (int j = i + 1; j <= hi && consider(j); ++j) {
    }
  };
  auto down = [&] {
    for (int j = i - 1; j >= lo && consider(j); --j) {
    }
  };
  if (up_first) {
    up();
    down();
  } else {
    down();
    up();
  }
  return best;
}

}  // namespace

void validateProfileFitOptions(const ProfileFitOptions& options) {
  if (options.sphere_radius < 0 || !std::isfinite(options.sphere_radius))
    throw InvalidOption("sphere_radius",
                        "profile fit: sphere radius " + std::to_string(options.sphere_radius) + ", expected >= 0");
  if (!(options.final_tuning == 0 || (options.final_tuning >= 2 && options.final_tuning <= 20)))
    throw InvalidOption("final_tuning",
                        "profile fit: final_tuning " + formatSignificant(options.final_tuning, 4) + ", expected 0 or 2..20");
  if (options.arc_trim) {
    const ArcTrimOptions& t = *options.arc_trim;
    if (options.method != ProfileFitMethod::Best)
      throw InvalidOption("arc_trim",
                          "profile fit: arc_trim applies to method best only (the paper's fits trim nothing)");
    if (!(t.max_angle_from_apex_deg > 0 && t.max_angle_from_apex_deg <= 180))
      throw InvalidOption("arc_trim", "profile fit: arc_trim max_angle_from_apex_deg " +
                                          formatSignificant(t.max_angle_from_apex_deg, 4) + ", expected in (0, 180]");
    if (!(t.apex_band_deg >= 0 && t.apex_band_deg < 90 && t.apex_band_deg < t.max_angle_from_apex_deg))
      throw InvalidOption("arc_trim", "profile fit: arc_trim apex_band_deg " + formatSignificant(t.apex_band_deg, 4) +
                                          ", expected in [0, 90) and below max_angle_from_apex_deg");
    if (!t.sensor_origin.allFinite())
      throw InvalidOption("arc_trim", "profile fit: arc_trim sensor_origin (" + formatSignificant(t.sensor_origin.x(), 4) + ", " +
                                          formatSignificant(t.sensor_origin.y(), 4) + ") is not finite");
  }
}

namespace detail {

pcl::Indices inlierIndices(const pcl::Indices& index, const std::vector<double>& weights) {
  SPHERECAL_ASSERT(index.size() == weights.size());
  // Most fits weigh every point (least squares always): then the inliers are `index`, one
  // copy instead of the compaction (a counting pass that vectorizes).
  std::size_t zero = 0;
  for (const double w : weights) zero += !(w > 0);
  if (zero == 0) return index;
  pcl::Indices in(index.size());
  std::size_t m = 0;
  for (std::size_t k = 0; k < index.size(); ++k) {
    in[m] = index[k];
    m += weights[k] > 0;
  }
  in.resize(m);
  return in;
}

ProfileFitResult fitProfileUnsegmented(const ProfilePoints& points, const ProfileFitOptions& options,
                                       pcl::Indices* own_index) {
  const std::vector<Eigen::Vector2d>& pts = points.xz;
  const double R = options.sphere_radius;
  auto done = [&](CircleFit fit) {
    ProfileFitResult res;
    res.points = res.used_points = pts.size();
    res.outliers = res.points - fit.inliers;
    res.inliers = inlierIndices(points.index, fit.weights);
    if (own_index)
      res.kept = std::move(*own_index);  // points.index, given up by the caller: read no more
    else
      res.kept = points.index;
    res.fit = std::move(fit);
    return res;
  };
  CircleFitOptions o;
  o.start = AlgebraicFit::Kasa;
  o.geometric = false;
  if (options.method == ProfileFitMethod::LeastSquares) {
    o.robust = false;
    return done(fitCircle(pts, o));
  }
  SPHERECAL_ASSERT(options.method == ProfileFitMethod::PaperTukey);
  o.robust = true;
  o.weight = TukeyWeight::PaperCubic;
  o.tuning = 2.0;
  // The paper's fit has no segmentation; on a profile with background it
  // can stop unconverged or on a circle of several R. Refused with the reason, as
  // Best's final checks (which it shares) refuse theirs.
  // The reweighted Kasa fit converges linearly (slowly on long real arcs): 50 passes
  // left 12 of HandEyeSync cam0's 18 plausible sections short of 1e-6; the paper
  // iterates to convergence, so we allow kPaperIterations before calling it a failure.
  o.max_iterations = kPaperIterations;
  CircleFit f = fitCircle(pts, o);
  if (!f.converged)
    throw DegenerateData("profile fit (paper): the Tukey iteration did not converge in " +
                         std::to_string(f.iterations) + " iterations (section radius " + formatSignificant(f.circle.r, 4) + " mm" +
                         (R > 0 ? ", sphere radius " + formatSignificant(R, 4) + " mm" : std::string()) +
                         "): no clear sphere section");
  requireSphereSection(f, pts.size(), profileSpread(pts), R, "paper");
  return done(std::move(f));
}

CircleFitOptions bestDecisionOptions() {
  CircleFitOptions o;
  o.start = AlgebraicFit::Hyper;
  o.robust = true;
  o.weight = TukeyWeight::Biweight;
  o.tuning = kBestTuning;
  o.geometric = true;
  // The drift trimming below makes discrete decisions from the converged circle; at the
  // default 1e-6 its choices flip on a few of the ramp tests' seeds (measured: 1.39x ->
  // 1.56x of the clean error on the -y ramp): those decisions are made at 1e-9.
  o.tolerance = 1e-9;
  return o;
}

double profileSpread(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d lo = pts.front(), hi = pts.front();
  for (const Eigen::Vector2d& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

/// Noise scale independent of any model: a profile is a function z(x) along the line, so
/// second differences of z over x-sorted points are ~ sqrt(6) sigma where the arc is
/// smooth; their median ignores the steep ends and the jumps to the background.
double profileNoise(const std::vector<Eigen::Vector2d>& pts) {
  std::vector<Eigen::Vector2d> s = pts;
  std::sort(s.begin(), s.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
  std::vector<double> dd;
  dd.reserve(s.size());
  for (std::size_t i = 1; i + 1 < s.size(); ++i)
    dd.push_back(s[i - 1].y() - 2 * s[i].y() + s[i + 1].y());
  return robustSigma(dd) / std::sqrt(6.0);
}

/// Noise scale from each point's deviation from the chord of its two nearest neighbours (the
/// nearest one, and the nearest on the other side of the point), sought among the kLocalRanks
/// points either side of it in x order. On a smooth curve sampled more densely than it bends
/// the deviation is the point's noise minus the mean of its neighbours', sd sqrt(1.5) sigma
/// (nearest neighbours are picked partly for agreeing: it reads 0.7-1.0 sigma on white arcs).
/// Unlike profileNoise it does not need the points to form one function z(x): a point
/// scattered over the field of view has no neighbour within the arc's spacing, so its
/// deviation is of the order of the scatter's spacing (millimetres), never of the noise. The
/// scale is a low quantile (kLocalQuantile) of the deviations, normalized for Gaussian noise:
/// it stays on the arc's deviations while the arc holds more than that share of the points
/// (scatter up to 1 / kLocalQuantile - 1 = 5 times the arc's points), and reads the arc's noise
/// when there is no scatter. Correlated noise makes neighbours agree: real arcs read 1/34 to
/// 1 of their direct fit's residual scale (fitProfile, kDirectNoiseRatio).
double localNoise(const std::vector<Eigen::Vector2d>& pts) {
  constexpr int kLocalRanks = 8;
  constexpr double kLocalQuantile = 1.0 / 6.0;
  // Phi^-1((1 + q) / 2) for q = 1/6: the q-quantile of |N(0, 1)|.
  constexpr double kHalfNormalQuantile = 0.21042839424792484;
  // The deviations of every stride-th point in x order (256-511 of them when there are more)
  // set the quantile, every point remaining a candidate neighbour: this runs on every profile,
  // and all 800 points of one cost 45 us, 3x the fit itself. The quantile's relative sampling
  // error, ~ 1/sqrt(q m), is 15 % at m = 256; the rules using it have margins of 1.3x and more.
  constexpr int kLocalSamples = 256;
  // x order, ties by z (a total order: any sort gives the same sequence). Profiles arrive in
  // scan order, along the arc, so x is nearly monotonic (either way): an insertion sort of the
  // points in that direction moves only the few out of order (spikes, steep ends), in ~n
  // steps; when it would take more than kInsertionBudget steps per point, std::sort does it.
  constexpr std::size_t kInsertionBudget = 8;
  const auto byX = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  };
  std::vector<Eigen::Vector2d> s(pts.size());
  if (pts.front().x() <= pts.back().x())
    std::copy(pts.begin(), pts.end(), s.begin());
  else
    std::reverse_copy(pts.begin(), pts.end(), s.begin());
  std::size_t steps = 0;
  const std::size_t budget = kInsertionBudget * s.size();
  for (std::size_t i = 1; i < s.size() && steps <= budget; ++i) {
    const Eigen::Vector2d v = s[i];
    std::size_t j = i;
    for (; j > 0 && byX(v, s[j - 1]) && steps <= budget; --j, ++steps) s[j] = s[j - 1];
    s[j] = v;
  }
  if (steps > budget) std::sort(s.begin(), s.end(), byX);
  const int n = static_cast<int>(s.size());
  const int stride = std::max(1, n / kLocalSamples);
  std::vector<double> dev;
  dev.reserve(static_cast<std::size_t>(n / stride + 1));
  for (int i = 0; i < n; i += stride) {
    const Eigen::Vector2d& p = s[i];
    const int lo = std::max(0, i - kLocalRanks), hi = std::min(n - 1, i + kLocalRanks);
    const int a = nearestInWindow<false>(s, i, lo, hi, p, false);
    if (a < 0) continue;
    const Eigen::Vector2d u = s[a] - p;
    const int b = nearestInWindow<true>(s, i, lo, hi, u, a < i);
    if (b < 0) continue;
    const Eigen::Vector2d chord = s[b] - s[a];
    const double len = chord.norm();
    if (!(len > 0)) continue;
    dev.push_back(std::abs(chord.x() * (p.y() - s[a].y()) - chord.y() * (p.x() - s[a].x())) / len);
  }
  if (dev.size() < 3) return 0;

  const std::size_t k = static_cast<std::size_t>(kLocalQuantile * double(dev.size()));
  std::nth_element(dev.begin(), dev.begin() + k, dev.end());
  return dev[k] / (kHalfNormalQuantile * std::sqrt(1.5));
}

bool plausibleSection(const CircleFit& f, double R, double scale, bool clearly) {
  const double inlier_fraction = double(f.inliers) / double(f.weights.size());
  const double m = clearly ? 0.99 : 1.0;
  if (inlier_fraction < (clearly ? 0.62 : 0.6)) return false;
  if (R > 0 && f.circle.r > 1.2 * m * R) return false;
  return f.circle.r < 10 * m * scale;  // an almost straight "arc": background dominated
}

bool coarseFitUsable(CircleFitSeries& fits, std::size_t points, CircleFit& quick) {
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
  // (fitProfile then runs the drift test at kCoarseMargin on it.) `fits`: the decisions'
  // fits of the points, so that the fit at 1e-9 reuses this one's warm start.
  static_assert(kCoarseMargin > 0 && kCoarseMargin < 1, "a margin lowers the thresholds");
  try {
    constexpr double kCoarseTolerance = 1e-6;
    quick = fits.fit(kCoarseTolerance);
    const double eps = std::max(1e-6, kCoarseTolerance * quick.circle.r * std::sqrt(double(points)) /
                                          std::max(quick.sigma, 1e-300));
    return quick.converged && 3 * eps <= 1 - kCoarseMargin;
  } catch (const DegenerateData&) {
    return false;  // decided at 1e-9, with the reason
  }
}

bool coarseFitDrifts(const std::vector<Eigen::Vector2d>& pts, const CircleFit& quick) {
  // ArcEndTrim's drift test (the same decision bit for bit, trimDriftingEnds' core: test
  // EmbedderPipeline.HandComposedFiltersGiveFitProfilesCircle composes the filter) on the
  // points held already: through the filter they were gathered from the cloud again and the
  // fit copied, ~30 instructions per point on the path most profiles take, for a decision
  // that keeps every point (bench/README.md, bench_fit A/B).
  return driftsAtEnds(pts, quick, kCoarseMargin, true);
}

CircleFit refitFrom(const std::vector<Eigen::Vector2d>& points, const Circle& from, const CircleFitOptions& o) {
  // A refit from an intermediate circle: when that circle diverged (not finite), the profile
  // gives no centre (DegenerateData, a rejected sample) rather than an invalid-argument error
  // for the whole run (found by the planning evidence bench, one of 1,800 simulated fits).
  if (!std::isfinite(from.x) || !std::isfinite(from.z) || !std::isfinite(from.r) || !(from.r > 0))
    throw DegenerateData("profile fit: the fit diverged (circle not finite) on " + std::to_string(points.size()) +
                         " points");
  return fitCircle(points, from, o);
}

CircleFit finalWiderFit(const std::vector<Eigen::Vector2d>& used, CircleFit fit, double final_tuning,
                        const CircleFitOptions& o, double& rho, double& tuning) {
  rho = std::numeric_limits<double>::quiet_NaN();
  tuning = o.tuning;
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
  //
  // The reason is the residuals' correlation, so the wider tuning is taken in proportion to
  // it: in full when the decided circle's residuals correlate at lag 1 (rho, the end tests'
  // estimator: residualCorrelation) by kWideTuningRhoFull or more, not at all at
  // kWideTuningRhoNone or less (the decided fit is final), linearly between. On white noise a
  // wider tuning only lets more contamination in: on the simulator's white presets the
  // tuning-4 circle is better (200 paired seeds against tuning 5 everywhere: eye-in-hand
  // verify mean -1.6 %, t -5.0, true max -0.8 %, t -1.9; paper true mean -1.2 %, t -3.0;
  // bench/README.md, final tuning). Measured rho of best's decided circle on whole profiles
  // (`realdata_noise_model`): every real profile 0.39 or more (the 2,255 labelled ones 0.79-0.95,
  // p1 0.95; HandEyeSync 0.39-0.95), white simulator presets (paper, clean, hard, eye-in-hand; 20
  // seeds) median 0.001-0.017, p99 0.15-0.25. A final_tuning below the decisions' (a
  // narrower last fit) is a choice that needs no correlation: it is taken in full.
  if (!(final_tuning > 0)) return fit;
  double share = 1.0;
  if (final_tuning > o.tuning) {
    rho = residualCorrelation(used, fit);
    share = std::clamp((rho - kWideTuningRhoNone) / (kWideTuningRhoFull - kWideTuningRhoNone), 0.0, 1.0);
    if (!(share > 0)) return fit;
  }
  CircleFitOptions final_options = o;
  final_options.tuning = o.tuning + share * (final_tuning - o.tuning);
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
        std::abs(wide.circle.r - from.r) < 5 * fit.sigma) {
      tuning = final_options.tuning;
      return wide;
    }
  }
  return fit;
}

/// The final circle must be the sphere's: a refit after SAC or trimming can slide onto the
/// background plate (a straight profile: r grows without bound) or a small cluster, and an
/// unsegmented fit (the paper's) of a profile with background converges nowhere or onto a
/// circle several R wide. Such a profile is rejected with the reason, never reported.
/// `scale`: the extent of the given points; `used`: the points entering the final fit.
void requireSphereSection(const CircleFit& fit, std::size_t used, double scale, double R, const char* method) {
  const std::string who = std::string("profile fit") + (method ? std::string(" (") + method + ")" : "");
  if (fit.inliers < 3)
    throw DegenerateData(who + ": " + std::to_string(fit.inliers) + " inliers left, need at least 3");
  const Circle& fc = fit.circle;
  if (!std::isfinite(fc.x) || !std::isfinite(fc.z) || !std::isfinite(fc.r))
    throw DegenerateData(who + ": the fitted circle is not finite");
  if (R > 0 && fc.r > 1.2 * R)
    throw DegenerateData(who + ": fitted section radius " + formatSignificant(fc.r, 4) +
                         " mm is implausible for sphere radius " + formatSignificant(R, 4) + " mm (" +
                         formatAgainst(fc.r / R, 1.2, 4) + " R > 1.2 R: background plate or a straight profile?)");
  // Best: a section of a sphere cannot be wider than the sphere. 3 % of R leaves room for a
  // certificate that differs from what the scanner sees (a radius offset of size, or a
  // nominal radius when it is estimated) and 4 standard deviations for the noise. A RANSAC
  // circle through the background plate and a few sphere points otherwise passed with
  // r = 1.1-1.2 R (test MostlyBackgroundIsRejectedNotReported).
  const double sd_r = std::sqrt(std::max(0.0, fit.covariance(2, 2)));
  if (!method && R > 0 && fc.r > (1 + kSeenRadiusTolerance) * R + 4 * sd_r)
    throw DegenerateData(who + ": fitted section radius " + formatSignificant(fc.r, 4) + " mm +- " + formatSignificant(sd_r, 4) +
                         " exceeds the sphere radius " + formatSignificant(R, 4) +
                         " mm: not a section of the sphere (background plate?)");
  if (!(fc.r < 10 * scale))
    throw DegenerateData(who + ": fitted radius " + formatSignificant(fc.r, 4) + " mm is " + formatSignificant(fc.r / scale, 4) +
                         "x the profile's extent " + formatSignificant(scale, 4) +
                         " mm: an almost straight profile, not a sphere section");
  const double inlier_fraction = double(fit.inliers) / double(used);
  if (inlier_fraction < 0.5)
    throw DegenerateData(who + ": only " + std::to_string(fit.inliers) + " of " +
                         std::to_string(used) +
                         " points fit the circle (need half): no clear sphere section");
}

}  // namespace detail

}  // namespace spherecal
