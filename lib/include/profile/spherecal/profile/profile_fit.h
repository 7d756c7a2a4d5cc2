// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One laser profile -> circle of the sphere section: filters, optional SAC for
/// profiles with background, robust circle fit. Used by the calibration pipeline and `fit`.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/types.h>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// How a profile is fitted; the presets match the calibration methods.
enum class ProfileFitMethod {
  LeastSquares,  ///< paper-baseline: algebraic least squares (eq. 4), no weighting
  PaperTukey,    ///< paper: LS start + Tukey IRLS with the printed weight (eq. 6-8)
  Best,          ///< robust: trimming, SAC when needed, biweight IRLS, geometric refinement
};

/// An angular cut of the arc about the section circle (ArcTrim, filters/arc_trim.h): keep the
/// points within max_angle_from_apex_deg of the apex (the direction from the circle's centre
/// towards sensor_origin) and, with apex_band_deg > 0, drop those within that of the apex
/// (a specular spike). Off by default: on real arcs no decision of Best needs it (the
/// arc-end tests find the bad ends; on real sets a 70-degree cut helps some and costs one 28 %,
/// docs/methods-fit.md),
/// but a cell whose scanner is known to be unreliable beyond some angle, or to glint at the
/// apex, can say so.
struct ArcTrimOptions {
  double max_angle_from_apex_deg = 70.0;  ///< (0, 180]
  double apex_band_deg = 0.0;             ///< [0, 90); 0: no band
  /// (x, z) of the sensor in the profile's frame, scan units: the lit arc faces it. The
  /// default, the frame's origin, suits scanners whose origin is the sensor; a frame whose z
  /// grows towards the sensor (the origin behind the arc) must say where the sensor is, or
  /// the cut keeps the unlit side, i.e. nothing. Finite.
  Eigen::Vector2d sensor_origin = Eigen::Vector2d::Zero();
};

/// The fit's knobs: what a user tunes (CalibrationOptions::profile_fit holds only these; the
/// method follows the calibration method and the radius is the dataset's fact).
struct ProfileFitSettings {
  /// Best: tuning constant (tau = tuning x sigma) of the last biweight fit, on the points the
  /// trimming and segmentation kept; the decisions themselves use 4. 5 is measured on real
  /// arcs (profile_fit.cpp, bench/results/realdata.md); 0 keeps the decisions' fit as final.
  /// A wider tuning (> 4) is taken in proportion to the residuals' lag-1 correlation rho: in
  /// full at rho >= 0.35 (every real arc measured), not at all at rho <= 0.2 (white noise:
  /// the decisions' fit is final), linearly between; a narrower one (< 4) in full. Must be
  /// 0 or in [2, 20].
  double final_tuning = 5.0;
  /// Best only: ArcTrim on the points kept so far, about the first plausible circle, then a
  /// refit; the arc-end tests run after it. Unset: no angular cut.
  std::optional<ArcTrimOptions> arc_trim;
};

/// How far the radius a scanner sees may lie above the sphere's certificate or nominal, as a
/// fraction of it (a radius offset of size; a nominal being estimated): best's bound on a
/// section radius, r <= (1 + this) R + 4 sd(r), and verify's test of whether a certified sphere
/// is the one a `radius: estimate` calibration saw at R_eff.
inline constexpr double kSeenRadiusTolerance = 0.03;

/// One fit's options: the settings, the method and the sphere's radius.
struct ProfileFitOptions : ProfileFitSettings {
  ProfileFitOptions() = default;
  /// `{method, R}`, the settings at their defaults (fitProfile(cloud, {ProfileFitMethod::Best, R})).
  ProfileFitOptions(ProfileFitMethod fit_method, double radius) : method(fit_method), sphere_radius(radius) {}
  ProfileFitMethod method = ProfileFitMethod::Best;
  double sphere_radius = 0;  ///< mm; > 0 enables radius sanity checks (r <= R within noise)
  /// sphere_radius is a nominal the calibration estimates (manifest `radius: estimate`): a
  /// section above it (within the fit's own 3 % plausibility) is kept, its centre on the
  /// equator (d = 0), instead of refused; rigid+radius places it at R_eff. Read where the
  /// section becomes a sphere centre (calibrate's measurement), not by fitProfile.
  bool sphere_radius_nominal = false;
};

struct ProfileFitResult {
  CircleFit fit;                  ///< weights in the order of `kept`
  std::size_t points = 0;         ///< finite points given
  std::size_t used_points = 0;    ///< after trimming/segmentation, entering the final fit
  std::size_t outliers = 0;       ///< points - inliers
  /// Indices into the input cloud of the points that entered the final fit (ascending; the
  /// finite points for the paper's methods), and of those the fit kept as inliers (weight
  /// > 0): what an embedder colours a cloud with.
  pcl::Indices kept;
  pcl::Indices inliers;
  /// Best: the lag-1 correlation of the decided circle's inlier residuals that set the final
  /// fit's tuning (NaN when it was not read: final_tuning 0 or below 4), and the tuning the
  /// reported circle was fitted at (4: the decisions' circle kept). NaN for the paper's
  /// methods.
  double residual_correlation = std::numeric_limits<double>::quiet_NaN();
  double final_tuning = std::numeric_limits<double>::quiet_NaN();
};

/// One profile's points in the fit plane, extracted once from the cloud (extractProfilePoints):
/// the one representation every stage of fitProfile reads (docs/methods-fit.md, "Stages").
/// Stages select points by their positions here; `index` maps a position back to the cloud.
struct ProfilePoints {
  std::vector<Eigen::Vector2d> xz;  ///< (x, z) of the points finite on both, in cloud order
  pcl::Indices index;               ///< index[k]: the cloud index of xz[k]
};

/// The points of `cloud` finite in x and z, as (x, z) in double (exact: the floats widened),
/// with their cloud indices. Any point type with x and z (defined in impl/profile_fit.hpp).
template <typename PointT>
ProfilePoints extractProfilePoints(const pcl::PointCloud<PointT>& cloud);

/// \throws InvalidOption naming the field (sphere_radius < 0, final_tuning not 0 or in
/// [2, 20], arc_trim out of range or set for a method other than Best). fitProfile and
/// fitProfilePoints call it; calibrate() once, before the first profile, and then fits
/// through detail::fitProfilePointsChecked.
void validateProfileFitOptions(const ProfileFitOptions& options);

/// One profile (a pcl::PointCloud in the scanner frame, laser plane y = 0, fitted in XOZ;
/// non-finite points skipped) -> the sphere section's circle: extractProfilePoints, then
/// fitProfilePoints. Method Best runs named stages over those points: the direct fit (a
/// coarse fit kept when clearly plausible and free of drift, else fitCircle), the consensus
/// (SACSegmentationTukeyCircle) when the direct fit is not plausible (background, clipping, or
/// a residual scale the noise between neighbours does not explain: clutter over the field of
/// view, where the consensus then runs at that noise; docs/methods-fit.md "Clutter") or when
/// the stages after a plausible one end on a circle the checks refuse (then they run again
/// from the consensus circle, which must fit its points to their noise), the trims (ArcTrim's
/// cut when options.arc_trim is set, then the arc-end tests of geometry/arc_ends.h that
/// ArcEndTrim runs as a filter), the final wider fit and the section checks. An embedder who
/// runs the public filters in the same order on the cloud gets the same circle (test
/// EmbedderPipeline).
/// Any point type with x and z (y is ignored): pcl::PointXYZRGB, PointXYZINormal, ... as well.
/// \throws InvalidInput for bad options; DegenerateData with the reason (too few points, no
/// circle found, not a section of the sphere, ...).
template <typename PointT>
ProfileFitResult fitProfile(const pcl::PointCloud<PointT>& cloud, const ProfileFitOptions& options);

/// fitProfile on points already extracted (what fitProfile runs after extractProfilePoints):
/// the stages direct fit, consensus, trims, final fit and section checks
/// (docs/methods-fit.md, "Stages"). Indices in the result are `points.index` entries.
/// \throws as fitProfile.
ProfileFitResult fitProfilePoints(const ProfilePoints& points, const ProfileFitOptions& options);
/// The same on points the caller gives up (fitProfile's own extraction): the result's `kept`
/// takes `points.index` over instead of a copy when the stages keep every point.
ProfileFitResult fitProfilePoints(ProfilePoints&& points, const ProfileFitOptions& options);

namespace detail {
/// fitProfilePoints for options the caller has validated (validateProfileFitOptions): the
/// per-profile path of calibrate(), which checks its options once for the whole dataset.
ProfileFitResult fitProfilePointsChecked(const ProfilePoints& points, const ProfileFitOptions& options);
ProfileFitResult fitProfilePointsChecked(ProfilePoints&& points, const ProfileFitOptions& options);
}  // namespace detail

}  // namespace spherecal

// The templates over the point type are defined here, for every type with x, y, z (they only
// copy or map points; the work is compiled in the library).
#include "spherecal/profile/impl/profile_fit.hpp"
