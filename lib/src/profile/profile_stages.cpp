// SPDX-License-Identifier: BSD-3-Clause
// Method Best as named stages over one representation, the profile's plane points
// (ProfilePoints): direct fit, consensus, trims, final fit, section checks. A stage selects
// points by their positions in ProfilePoints::xz; the selected points are gathered from there
// (never from the cloud again) when a stage changes the selection. docs/methods-fit.md,
// "Stages".
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_types.h>

#include "spherecal/profile/impl/profile_fit.hpp"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/arc_ends.h"
#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"
#include "spherecal/text.h"

namespace spherecal {
namespace {

/// Best's working state: the plane points, the selection the stages keep (positions into
/// points.xz; every point until a stage trims) and the circle fitted to that selection.
class BestFit {
public:
  /// `own_index`: null, or &points.index when the caller gives it up (run() moves it into
  /// `kept` when every point is kept).
  BestFit(const ProfilePoints& points, const ProfileFitOptions& options, pcl::Indices* own_index);
  ProfileFitResult run();

private:
  bool directFit();
  void consensus();
  void trims();
  void probeDecided() const;
  void finalFit();
  void finish();
  void retryByConsensus(const std::string& direct_why);

  bool cluttered();
  bool explained(const CircleFit& f);
  double xNoise();
  const std::vector<Eigen::Vector2d>& usedPoints() const { return all_ ? points_.xz : used_xz_; }
  std::size_t usedCount() const { return all_ ? points_.xz.size() : used_.size(); }
  void selectAll();
  void select(PointPositions positions);
  void narrow(const PointPositions& kept);

  const ProfilePoints& points_;
  pcl::Indices* const own_index_;
  const ProfileFitOptions& options_;
  const CircleFitOptions o_ = detail::bestDecisionOptions();
  const double R_;
  const double scale_;
  const double local_noise_;
  double x_noise_ = -1;  // profileNoise of all points, read when first needed (it sorts them)
  bool all_ = true;      // the selection is every point
  PointPositions used_;  // else these positions of points_.xz
  std::vector<Eigen::Vector2d> used_xz_;  // and their points
  CircleFit fit_;
  bool quick_ok_ = false;   // the coarse fit was kept: trimming at margin 1 would cut nothing
  bool direct_ok_ = false;  // the direct fit is the sphere's by the plausibility rules
  std::string why_;         // why the consensus runs
  double rho_ = std::numeric_limits<double>::quiet_NaN();
  double tuning_;
};

BestFit::BestFit(const ProfilePoints& points, const ProfileFitOptions& options, pcl::Indices* own_index)
    : points_(points),
      own_index_(own_index),
      options_(options),
      R_(options.sphere_radius),
      scale_(detail::profileSpread(points.xz)),
      local_noise_(std::max(detail::localNoise(points.xz), 1e-6 * scale_)),
      tuning_(o_.tuning) {}

void BestFit::selectAll() {
  all_ = true;
  used_.clear();
  used_xz_.clear();
}

void BestFit::select(PointPositions positions) {
  all_ = false;
  used_ = std::move(positions);
  used_xz_.resize(used_.size());
  for (std::size_t k = 0; k < used_.size(); ++k) used_xz_[k] = points_.xz[used_[k]];
}

void BestFit::narrow(const PointPositions& kept) {
  if (all_) return select(kept);
  PointPositions next(kept.size());
  for (std::size_t k = 0; k < kept.size(); ++k) next[k] = used_[kept[k]];
  select(std::move(next));
}

// Clutter: points scattered over the field of view, on no smooth curve (ambient light,
// multipath). A fit on all points then describes the scatter, however plausible it looks
// (the plausibility rules passed circles 0.5-21 mm off on the simulator's `clutter` preset),
// and the noise read along x (profileNoise) is the scatter's, hundreds of times the arc's,
// so the consensus threshold spanned the field. Two rules from the noise between neighbours
// (localNoise), which the scatter does not move. The profile is cluttered when profileNoise
// exceeds it by more than kClutterNoiseRatio; then the consensus runs at the local noise. A
// direct fit is the arc's if its residual scale is at most kQuietNoiseRatio times the local
// noise (no room left for scatter), or at most kDirectNoiseRatio times it on a profile that
// is not cluttered.
double BestFit::xNoise() {
  if (x_noise_ < 0) x_noise_ = detail::profileNoise(points_.xz);
  return x_noise_;
}

bool BestFit::cluttered() { return xNoise() > detail::kClutterNoiseRatio * local_noise_; }

bool BestFit::explained(const CircleFit& f) {
  if (f.sigma <= detail::kQuietNoiseRatio * local_noise_) return true;
  return f.sigma <= detail::kDirectNoiseRatio * local_noise_ && !cluttered();
}

/// Stage 1, the direct fit on every point. Most profiles need no trimming: a coarse fit
/// clearly plausible and clearly free of drift is kept (profile_fit.cpp, coarseFitUsable).
/// Otherwise the decisions' fit, which must be plausible. A plausible one whose residual
/// scale the noise between neighbours does not explain is refused as one whose stages end on
/// a refused circle, so that the consensus circle replacing it must fit its points to their
/// noise (kRetryNoiseRatio; on `hard` such fits sweep through the background plate and the
/// sphere). Returns whether that refusal is pending (`why_` says it).
bool BestFit::directFit() {
  selectAll();
  CircleFitSeries fits(points_.xz, o_);  // the coarse fit and the decisions' share a warm start
  {
    CircleFit quick;
    if (detail::coarseFitUsable(fits, points_.xz.size(), quick) && detail::plausibleSection(quick, R_, scale_, true) &&
        explained(quick) && !detail::coarseFitDrifts(points_.xz, quick)) {
      fit_ = std::move(quick);
      quick_ok_ = direct_ok_ = true;
      return false;
    }
  }
  try {
    fit_ = fits.fit(o_.tolerance);
    direct_ok_ = detail::plausibleSection(fit_, R_, scale_, false);
    if (!direct_ok_) {
      why_ = "the direct fit left too few inliers";
    } else if (!explained(fit_)) {
      why_ = "the direct fit's residual scale " + formatSignificant(fit_.sigma, 3) + " mm is " +
             formatSignificant(fit_.sigma / local_noise_, 3) + " times the noise between neighbours (" +
             formatSignificant(local_noise_, 3) + " mm): scatter, not the arc";
      return true;
    }
  } catch (const DegenerateData& e) {
    why_ = e.what();
  }
  return false;
}

/// Stage 2, consensus: our Tukey circle model in PCL's RANSAC (one refinement pass) on every
/// point, then the Tukey fit on a generous band of 3 thresholds around the refined circle:
/// the final fit decides. For heavy background or range clipping, where the direct fit is
/// not plausible. The segmentation reads the plane points as a cloud of their own (x, 0, z),
/// exactly the cloud's floats, so its positions are ProfilePoints positions.
void BestFit::consensus() {
  const double noise = cluttered() ? local_noise_ : xNoise();
  const double threshold = std::max(4.0 * noise, 1e-6 * scale_);
  const auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points_.xz.size());
  for (std::size_t k = 0; k < points_.xz.size(); ++k)
    (*cloud)[k] = pcl::PointXYZ(static_cast<float>(points_.xz[k].x()), 0.0f, static_cast<float>(points_.xz[k].y()));
  SACSegmentationTukeyCircle<pcl::PointXYZ> seg;
  seg.setInputCloud(cloud);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(threshold);
  if (R_ > 0) seg.setRadiusLimits(0.02 * R_, 1.2 * R_);
  seg.setMaxIterations(2000);
  seg.setProbability(0.999);
  seg.setRefinementPasses(1);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  seg.segment(inliers, coefficients);
  PointPositions band;
  if (coefficients.values.size() == 3) {
    const Eigen::VectorXf circle = Eigen::Map<const Eigen::VectorXf>(coefficients.values.data(), 3);
    std::static_pointer_cast<SampleConsensusModelTukeyCircle<pcl::PointXYZ>>(seg.getModel())
        ->selectWithinDistance(circle, 3.0 * threshold, band);
  }
  if (band.size() < 3)
    throw DegenerateData("profile fit: no circle found in " + std::to_string(points_.xz.size()) + " points (" +
                         why_ + "; RANSAC found no consensus within " + messageNumber(threshold) + " mm)");
  select(std::move(band));
  fit_ = detail::refitFrom(used_xz_, Circle{coefficients.values[0], coefficients.values[1], coefficients.values[2]},
                           o_);
}

/// Stage 3, the trims of the decided circle: the user's angular cut (options.arc_trim, off
/// by default), then the arc-end tests (geometry/arc_ends.h, what ArcEndTrim runs as a
/// filter), each followed by a refit from the circle before it.
void BestFit::trims() {
  // After a cut the arc-end tests run on what is left, as for any trimmed arc.
  if (options_.arc_trim) {
    const ArcTrimOptions& t = *options_.arc_trim;
    if (t.sensor_origin == Eigen::Vector2d(fit_.circle.x, fit_.circle.z))  // atan2(0, 0) would say +x
      throw DegenerateData("profile fit: arc_trim.sensor_origin is the fitted circle's centre: the apex direction is "
                           "undefined (the sensor lies outside the sphere)");
    const ArcCut cut = arcCutAboutApex(fit_.circle, t.sensor_origin, t.max_angle_from_apex_deg, t.apex_band_deg);
    const std::vector<Eigen::Vector2d>& pts = usedPoints();
    PointPositions kept;
    kept.reserve(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k)
      if (cut.keeps(pts[k].x(), pts[k].y())) kept.push_back(static_cast<std::int32_t>(k));
    if (kept.size() < pts.size()) {
      if (kept.size() < 10)
        throw DegenerateData("profile fit: the arc trim (arc_trim) left " + std::to_string(kept.size()) + " of " +
                             std::to_string(pts.size()) +
                             " points, need at least 10 (is arc_trim.sensor_origin on the lit side of the arc?)");
      narrow(kept);
      fit_ = detail::refitFrom(used_xz_, fit_.circle, o_);
      quick_ok_ = false;
    }
  }
  // One-sided end ramps: trim the detected ramp (one end per pass) and refit from the
  // untrimmed circle (measured: the same result as a fresh Hyper start, fewer iterations).
  // Two passes serve both ends; the further ones change nothing on the tests' arcs. A ramp
  // covers at most a third of the arc: trimming that would keep less than two thirds of the
  // points is not a ramp. Only for a direct fit that was plausible, i.e. a circle known to
  // be the sphere's: after RANSAC on a mostly-background profile the circle can be wrong, it
  // shows "ramps" at both ends, and trimming them left r = 1.1-1.2 R circles on 40-point
  // sphere sections that passed every check (test MostlyBackgroundIsRejectedNotReported);
  // the region-mean trimming's refits then expose such a circle.
  const std::size_t ramp_min_kept = (2 * usedCount() + 2) / 3;
  for (int pass = 0; pass < 4 && !quick_ok_ && direct_ok_; ++pass) {
    const PointPositions kept = trimEndRamp(usedPoints(), fit_);
    if (kept.empty() || kept.size() < std::max<std::size_t>(10, ramp_min_kept)) break;
    narrow(kept);
    fit_ = detail::refitFrom(used_xz_, fit_.circle, o_);
  }
  // Other one-sided drifts at the arc ends: drop them and refit until none is left (each
  // refit absorbs less of the drift, so the next pass sees more of it). After the ramp
  // trimming this finds nothing on the tests' arcs (ramps, clipping, everything at once).
  // It keeps at least half of the points it is given: six passes of up to a third per end
  // can otherwise eat an arc whose residuals bow (a wrong radius, a scanner scale error).
  // Measured with the floor (accuracy bench, 20 seeds): `hard` true mean 0.0244 -> 0.0246 mm,
  // the other presets and the labelled real set unchanged; a 2/3 floor cost `hard` 0.0244 ->
  // 0.0266.
  const std::size_t drift_floor = (usedCount() + 1) / 2;
  for (int pass = 0; pass < 6 && !quick_ok_; ++pass) {
    const PointPositions kept = trimDriftingEnds(usedPoints(), fit_, 1.0, true);
    if (kept.empty() || kept.size() < std::max<std::size_t>(10, drift_floor)) break;
    narrow(kept);
    fit_ = detail::refitFrom(used_xz_, fit_.circle, o_);
  }
}

/// A section check after consensus: the circle can be a wrong one through the background
/// plate and a few sphere points (test MostlyBackgroundIsRejectedNotReported); the
/// white-noise drift trimming's refits expose it (they slide to an implausible circle). Its
/// cuts are not kept (on real arcs the white-noise thresholds fire on ~69 % of good arcs);
/// its failure rejects the profile. \throws DegenerateData.
void BestFit::probeDecided() const {
  std::vector<Eigen::Vector2d> probe = usedPoints();
  CircleFit pf = fit_;
  for (int pass = 0; pass < 6; ++pass) {
    const PointPositions kept = trimDriftingEnds(probe, pf, 1.0, false);
    if (kept.empty() || kept.size() < 10) break;
    std::vector<Eigen::Vector2d> next(kept.size());
    for (std::size_t k = 0; k < kept.size(); ++k) next[k] = probe[kept[k]];
    probe = std::move(next);
    pf = detail::refitFrom(probe, pf.circle, o_);
  }
  if (probe.size() != usedCount()) detail::requireSphereSection(pf, probe.size(), scale_, R_, nullptr);
}

/// Stages 4 and 5: the final wider fit, then the section checks of the circle reported.
void BestFit::finalFit() {
  fit_ = detail::finalWiderFit(usedPoints(), std::move(fit_), options_.final_tuning, o_, rho_, tuning_);
  detail::requireSphereSection(fit_, usedCount(), scale_, R_, nullptr);
}

/// Everything after the circle is found. \throws DegenerateData when the circle the stages
/// end on is not the sphere's.
void BestFit::finish() {
  trims();
  if (!direct_ok_) probeDecided();
  finalFit();
}

/// The direct fit was plausible but the stages ended on a circle that is not the sphere's:
/// with a background plate under a small section the direct fit can sweep through both (r
/// near 1.2 R over nearly all points) and the trimming then slides onto the plate (the
/// simulator's `hard` preset: 2.8 % of its profiles, 166 of 6,000, were refused this way).
/// Consensus then gets its chance, as when the direct fit is implausible from the start; a
/// profile it cannot save is refused with both reasons.
void BestFit::retryByConsensus(const std::string& direct_why) {
  why_ = "the direct fit ended on a circle that is not the sphere's";
  selectAll();
  quick_ok_ = direct_ok_ = false;
  try {
    consensus();
    finish();
    // A circle found this way must fit its points to their noise: on the simulator's `hard`
    // profiles the retry's right circles have a residual scale of 0.60-1.06 times the noise
    // of their points (161 of 166 retries over seeds 1-200), the wrong ones (1.5-10 mm off)
    // 1.58-3.59 times. The direct path has no such test: real arcs' fits read 0.86-3.7
    // (median 2.1) on the labelled set and 2.3-9.0 (median 4.3) on HandEyeSync (correlated
    // residuals, undulations). So on real data the retry refuses as the direct path did; it
    // rescues only arcs whose noise is white (bench/README.md).
    const double noise = detail::profileNoise(usedPoints());
    if (noise > 0 && fit_.sigma > detail::kRetryNoiseRatio * noise)
      throw DegenerateData("profile fit: the consensus circle's residual scale " + formatSignificant(fit_.sigma, 3) +
                           " mm is " + formatSignificant(fit_.sigma / noise, 3) + " times the noise of its " +
                           std::to_string(usedCount()) + " points (" + formatSignificant(noise, 3) +
                           " mm; at most " + formatSignificant(detail::kRetryNoiseRatio, 2) +
                           "): not the sphere's circle");
  } catch (const DegenerateData& e) {
    std::string again = e.what();
    const std::string prefix = "profile fit: ";
    if (again.compare(0, prefix.size(), prefix) == 0) again.erase(0, prefix.size());
    throw DegenerateData(direct_why + "; by consensus: " + again);
  }
}

ProfileFitResult BestFit::run() {
  const bool unexplained = directFit();
  if (!direct_ok_) {
    consensus();
    finish();
  } else {
    try {
      if (unexplained) throw DegenerateData("profile fit: " + why_);
      finish();
    } catch (const DegenerateData& e) {
      retryByConsensus(e.what());
    }
  }
  ProfileFitResult res;
  res.points = points_.xz.size();
  res.used_points = usedCount();
  res.outliers = res.points - fit_.inliers;
  if (all_ && own_index_) {
    res.kept = std::move(*own_index_);  // points_.index, given up by the caller: read no more
  } else if (all_) {
    res.kept = points_.index;
  } else {
    res.kept.resize(used_.size());
    for (std::size_t k = 0; k < used_.size(); ++k) res.kept[k] = points_.index[used_[k]];
  }
  res.inliers = detail::inlierIndices(res.kept, fit_.weights);
  res.fit = std::move(fit_);
  res.residual_correlation = rho_;
  res.final_tuning = tuning_;
  return res;
}

}  // namespace

ProfileFitResult fitProfilePoints(const ProfilePoints& points, const ProfileFitOptions& options) {
  validateProfileFitOptions(options);
  return detail::fitProfilePointsChecked(points, options);
}

ProfileFitResult fitProfilePoints(ProfilePoints&& points, const ProfileFitOptions& options) {
  validateProfileFitOptions(options);
  return detail::fitProfilePointsChecked(std::move(points), options);
}

namespace {

/// The stages on `points`; `own_index`: null, or &points.index when the caller gives it up.
ProfileFitResult fitCheckedPoints(const ProfilePoints& points, const ProfileFitOptions& options,
                                  pcl::Indices* own_index) {
  SPHERECAL_ASSERT(points.xz.size() == points.index.size());
  if (points.xz.size() < 3)
    throw DegenerateData("profile fit: " + std::to_string(points.xz.size()) + " finite points, need at least 3");
  // Every stage scales its thresholds by the points' spread and noise, both 0 here: say what
  // the profile is rather than which threshold it made 0.
  const Eigen::Vector2d& first = points.xz.front();
  if (std::all_of(points.xz.begin(), points.xz.end(), [&first](const Eigen::Vector2d& p) { return p == first; }))
    throw DegenerateData("profile fit: all " + std::to_string(points.xz.size()) + " points coincide at (x, z) = (" +
                         messageNumber(first.x()) + ", " + messageNumber(first.y()) + ") mm: no arc");
  if (options.method != ProfileFitMethod::Best) return detail::fitProfileUnsegmented(points, options, own_index);
  return BestFit(points, options, own_index).run();
}

}  // namespace

ProfileFitResult detail::fitProfilePointsChecked(const ProfilePoints& points, const ProfileFitOptions& options) {
  return fitCheckedPoints(points, options, nullptr);
}

ProfileFitResult detail::fitProfilePointsChecked(ProfilePoints&& points, const ProfileFitOptions& options) {
  return fitCheckedPoints(points, options, &points.index);
}

}  // namespace spherecal
