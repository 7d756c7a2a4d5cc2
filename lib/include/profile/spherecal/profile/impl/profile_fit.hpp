// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file fitProfile's templates: the one extraction of a cloud's plane points and the call of
/// the stages on them (lib/src/profile/profile_stages.cpp); the numerics the stages share with
/// the paper's methods (spherecal::detail below) are in lib/src/profile/profile_fit.cpp.
#include <cmath>
#include <vector>


#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"

namespace spherecal {
namespace detail {

/// The fits of the paper's methods (no trimming, no segmentation) on all the points.
/// `own_index`: null, or &points.index when the caller gives it up (moved into `kept`).
ProfileFitResult fitProfileUnsegmented(const ProfilePoints& points, const ProfileFitOptions& options,
                                       pcl::Indices* own_index);
/// Best's IRLS options for its decisions (tuning 4, tolerance 1e-9).
CircleFitOptions bestDecisionOptions();
/// Extent of the points (diagonal of their bounding box).
double profileSpread(const std::vector<Eigen::Vector2d>& pts);
/// Noise scale from second differences of z over x-sorted points (no model needed).
double profileNoise(const std::vector<Eigen::Vector2d>& pts);
/// Noise scale from each point's deviation from the chord of its nearest neighbours in the
/// plane (a low quantile): unlike profileNoise it holds under clutter scattered over the field
/// of view (profile_fit.cpp).
double localNoise(const std::vector<Eigen::Vector2d>& pts);
/// The largest residual scale, in units of localNoise, of a direct fit that is the arc's
/// (fitProfile). Plausible direct fits on all points of real profiles read 0.63-4.6 (the
/// labelled set, 4,633 fits) and 3.9-33.6 (HandEyeSync: correlated residuals and end ramps make
/// neighbours agree far better than the circle does); plausible fits through scatter of 0.3-0.5
/// times the arc's points 106-163 (any fit through scatter: 95 and more). 80: 2.4 times the
/// largest real, 1.3 times below the smallest plausible scatter fit of those. On the
/// simulator's `clutter` preset one plausible fit 1.4 mm off read 72: it is refused by the
/// clutter ratio (kClutterNoiseRatio; 434 there). Known miss: a circle
/// pulled 0.9 mm off the arc by scatter of 0.3 times its points read 13, inside the real range
/// (its misfit is smooth along the arc, like a real arc's undulation).
constexpr double kDirectNoiseRatio = 80.0;
/// A direct fit whose residual scale is at most this many times localNoise is the arc's
/// whatever else the profile holds: the scatter it could have taken up would show in it. White
/// arcs' fits read 0.7-1.4, the labelled real set's 0.63-4.6; fits pulled off the arc by
/// scatter 72 and more (one known miss at 13, above). Above it, the two rules around it decide
/// (and profileNoise is read: on most profiles it is not).
constexpr double kQuietNoiseRatio = 8.0;
/// profileNoise is the consensus's noise unless it exceeds localNoise by more than this: then
/// the x-order differences read scatter, not noise. Without scatter the two agree within
/// 0.63-4.9 on real profiles (the labelled set, background included; HandEyeSync 1.2-3.3) and
/// 0.7-1.4 on simulated ones; scatter of the arc's points makes it 400-630. A cluttered
/// profile's direct fit is the arc's only under kQuietNoiseRatio.
constexpr double kClutterNoiseRatio = 10.0;
/// Whether a fit is the sphere's by Best's plausibility rules; `clearly`: with room for the
/// change between tolerances.
bool plausibleSection(const CircleFit& fit, double sphere_radius, double scale, bool clearly);
/// The shortcut of a coarse fit (tolerance 1e-6) from `fits` (the decisions' fits of the
/// `points` points): the fit, and whether it may be kept when no drift may be there (its
/// self-consistency leaves the decisions' margin intact).
bool coarseFitUsable(CircleFitSeries& fits, std::size_t points, CircleFit& quick);
/// The margin by which coarseFitUsable's drift check lowers the thresholds.
constexpr double kCoarseMargin = 0.75;
/// The largest residual scale, in units of the points' noise (profileNoise), that a circle
/// found by the consensus retry may have (fitProfile: measured margins there).
constexpr double kRetryNoiseRatio = 1.3;
/// Whether ArcEndTrim's drift test at kCoarseMargin finds a drift under the coarse fit of
/// `pts` (then the shortcut is not taken).
bool coarseFitDrifts(const std::vector<Eigen::Vector2d>& pts, const CircleFit& quick);
/// A refit from an intermediate circle. \throws DegenerateData when that circle diverged.
CircleFit refitFrom(const std::vector<Eigen::Vector2d>& pts, const Circle& from, const CircleFitOptions& o);
/// The residual correlation (lag 1, residualCorrelation) at and below which the final
/// fit keeps the decisions' tuning, and at and above which it takes final_tuning in full
/// (linearly between): profile_fit.cpp, finalWiderFit.
constexpr double kWideTuningRhoNone = 0.2;
constexpr double kWideTuningRhoFull = 0.35;
/// The final wider-tuning fit (ProfileFitOptions::final_tuning, in proportion to the
/// residuals' correlation), or `fit` when it is off, the residuals are white or it is not
/// taken. `rho`: the correlation read (NaN when none was), `tuning`: the returned circle's.
CircleFit finalWiderFit(const std::vector<Eigen::Vector2d>& pts, CircleFit fit, double final_tuning,
                        const CircleFitOptions& decisions, double& rho, double& tuning);
/// The final circle must be the sphere's (reasons in profile_fit.cpp). `method`: null for
/// Best, else its name. \throws DegenerateData with the reason.
void requireSphereSection(const CircleFit& fit, std::size_t used, double scale, double R, const char* method);
/// The entries of `index` whose weight is non-zero (branch-free: outliers are scattered).
pcl::Indices inlierIndices(const pcl::Indices& index, const std::vector<double>& weights);
}  // namespace detail

template <typename PointT>
ProfilePoints extractProfilePoints(const pcl::PointCloud<PointT>& cloud) {
  // The points up to the first non-finite one are copied in place (every point, on most
  // profiles: no store waits for the count); from there a branch-free compaction.
  ProfilePoints points;
  const std::size_t n = cloud.size();
  points.xz.resize(n);
  points.index.resize(n);
  Eigen::Vector2d* xz = points.xz.data();
  pcl::index_t* index = points.index.data();
  std::size_t i = 0;
  for (; i < n; ++i) {
    const PointT& p = cloud[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.z))) break;
    xz[i] = Eigen::Vector2d(p.x, p.z);
    index[i] = static_cast<pcl::index_t>(i);
  }
  std::size_t m = i;
  for (; i < n; ++i) {
    const PointT& p = cloud[i];
    xz[m] = Eigen::Vector2d(p.x, p.z);
    index[m] = static_cast<pcl::index_t>(i);
    m += std::isfinite(p.x) && std::isfinite(p.z);
  }
  points.xz.resize(m);
  points.index.resize(m);
  return points;
}

template <typename PointT>
ProfileFitResult fitProfile(const pcl::PointCloud<PointT>& cloud, const ProfileFitOptions& options) {
  return fitProfilePoints(extractProfilePoints(cloud), options);
}

}  // namespace spherecal
