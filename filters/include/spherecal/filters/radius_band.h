// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file RadiusBand: keep the profiles of a stack whose section radius lies in a band.
#include <vector>

#include <pcl/filters/filter_indices.h>
#include <pcl/memory.h>

#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT
#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// Default band, relative to the sphere radius R: [kRadiusBandLow, kRadiusBandHigh] * R.
/// Measured (bench/results/fit.md, "sphere-centre error vs r/R"): for a fixed noise and a
/// fixed point spacing along the line, the sphere-centre error is within 1.5x of its
/// minimum for r/R in this range; below, few points and a short arc; above, the y error
/// r/sqrt(R^2-r^2) * sigma_r diverges.
constexpr double kRadiusBandLow = 0.30;
constexpr double kRadiusBandHigh = 0.90;

/// One profile of the stack as seen by the last RadiusBand::filter call.
struct ProfileRadius {
  int profile = 0;          ///< row (organized) or label
  std::size_t points = 0;   ///< finite points
  double radius = 0;        ///< fitted section radius (NaN if no fit)
  bool kept = false;
};

/// RadiusBand splits its input into profiles - the rows of an organized cloud, or the
/// per-point labels given with setProfileLabels - fits each profile's section circle
/// (robust Tukey fit, plane axes x, z by default) and keeps the points of the profiles whose
/// radius lies in [low, high] (absolute, or times the sphere radius). This is Liu 2021
/// section 2.1's "optimal detection area". A profile that cannot be fitted is removed.
/// An unorganized cloud without labels is one profile.
///
/// \code
///   spherecal::RadiusBand<pcl::PointXYZ> band;
///   band.setInputCloud(stack);            // organized: one row per profile
///   band.setSphereRadius(15.0);           // default band kRadiusBandLow..High x R
///   pcl::Indices kept;
///   band.filter(kept);
/// \endcode
template <typename PointT>
class RadiusBand : public pcl::FilterIndices<PointT> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT);
  using Base = pcl::FilterIndices<PointT>;
  using PointCloud = typename Base::PointCloud;
  using Ptr = pcl::shared_ptr<RadiusBand<PointT>>;
  using ConstPtr = pcl::shared_ptr<const RadiusBand<PointT>>;

  explicit RadiusBand(bool extract_removed_indices = false) : Base(extract_removed_indices) {
    this->filter_name_ = "RadiusBand";
  }

  /// \throws InvalidOption ("setSphereRadius") unless R > 0 and finite.
  void setSphereRadius(double radius);
  double getSphereRadius() const { return sphere_radius_; }
  /// Band [low, high]; relative: times the sphere radius. \throws InvalidOption
  /// ("setBand") unless 0 <= low < high, finite.
  void setBand(double low, double high, bool relative);
  double getBandLow() const { return low_; }
  double getBandHigh() const { return high_; }
  bool getBandRelative() const { return relative_; }
  /// One label per input point (size must match the cloud at filter time); empty: rows.
  void setProfileLabels(std::vector<int> labels) { labels_ = std::move(labels); }
  void setAxes(int first, int second);
  void setMinPoints(std::size_t n) { min_points_ = n; }
  /// The section radius of each profile, fitted elsewhere (radii[k] for profile id k, e.g.
  /// by fitProfile): filter() then judges each profile by it and fits no circle (a profile
  /// without an entry, or with NaN, is removed). Empty (the default): filter() fits them.
  /// This is how calibrate() runs the band over its samples' sections.
  void setSectionRadii(std::vector<double> radii) { radii_ = std::move(radii); }
  /// Whether a section radius lies in the band (what filter() keeps a profile by): the
  /// calibration asks this of each sample's fitted radius (calibrate.h, section_band).
  /// \throws InvalidInput for a relative band without a sphere radius.
  bool contains(double section_radius) const;
  /// Per profile, from the last filter call, in increasing profile id.
  const std::vector<ProfileRadius>& getProfiles() const { return profiles_; }

protected:
  using Base::indices_;
  using Base::input_;
  using Base::negative_;
  using Base::removed_indices_;
  using Base::extract_removed_indices_;

  /// \throws InvalidInput (label count mismatch, relative band without sphere radius).
  void applyFilter(pcl::Indices& indices) override;

private:
  double sphere_radius_ = 0;
  double low_ = kRadiusBandLow, high_ = kRadiusBandHigh;
  bool relative_ = true;
  std::vector<int> labels_;
  std::vector<double> radii_;
  int axis_a_ = 0, axis_b_ = 2;
  std::size_t min_points_ = 10;
  std::vector<ProfileRadius> profiles_;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/filters/impl/radius_band.hpp"
#endif
