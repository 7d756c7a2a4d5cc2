// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file ArcTrim: drop non-finite points and the unreliable parts of one laser profile.
#include <pcl/filters/filter_indices.h>
#include <pcl/memory.h>

#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT
#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// How ArcTrim cuts the two arc ends.
enum class ArcTrimMode {
  AngleFromApex,  ///< keep |angle from the apex| <= max angle
  ArcFraction,    ///< drop a fraction of the observed arc's angular extent at each end
};

/// ArcTrim keeps the points of a profile whose angle about the section circle's centre,
/// measured from the apex, lies inside the trusted part of the arc; optionally it also
/// drops a band around the apex (the specular spike of Liu 2021 fig. 4). Non-finite points
/// are always removed (in negative mode too, as pcl::PassThrough does).
///
/// The apex is the direction from the circle's centre towards the sensor (by default the
/// scanner origin): the lit arc faces the sensor whichever sign z has. The circle is given
/// with setCircle, or fitted to the finite input points (robust Tukey fit) when not set.
/// The plane axes default to (x, z), the laser plane.
///
/// \code
///   spherecal::ArcTrim<pcl::PointXYZ> trim;
///   trim.setInputCloud(profile);
///   trim.setMaxAngleFromApex(60.0);   // degrees
///   trim.setApexBand(3.0);            // degrees either side of the apex
///   pcl::PointCloud<pcl::PointXYZ> kept;
///   trim.filter(kept);
/// \endcode
template <typename PointT>
class ArcTrim : public pcl::FilterIndices<PointT> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT);
  using Base = pcl::FilterIndices<PointT>;
  using PointCloud = typename Base::PointCloud;
  using Ptr = pcl::shared_ptr<ArcTrim<PointT>>;
  using ConstPtr = pcl::shared_ptr<const ArcTrim<PointT>>;

  explicit ArcTrim(bool extract_removed_indices = false) : Base(extract_removed_indices) {
    this->filter_name_ = "ArcTrim";
  }

  /// \throws InvalidOption ("setMaxAngleFromApex") unless 0 < degrees <= 180.
  void setMaxAngleFromApex(double degrees);
  double getMaxAngleFromApex() const { return max_angle_deg_; }
  /// \throws InvalidOption ("setEndFraction") unless 0 <= fraction < 0.5.
  void setEndFraction(double fraction);
  double getEndFraction() const { return end_fraction_; }
  void setMode(ArcTrimMode mode) { mode_ = mode; }
  ArcTrimMode getMode() const { return mode_; }
  /// Half-width of the band around the apex to drop, degrees (0: none). \throws
  /// InvalidOption ("setApexBand") when negative or >= 90.
  void setApexBand(double degrees);
  double getApexBand() const { return apex_band_deg_; }
  /// \throws InvalidOption ("setCircle") unless finite with r > 0.
  void setCircle(const Circle& circle);
  void clearCircle() { has_circle_ = false; }
  /// \throws InvalidOption ("setAxes") unless two different indices in 0..2.
  void setAxes(int first, int second);
  /// \throws InvalidOption ("setSensorOrigin") unless finite. filter() throws DegenerateData
  /// when it is the circle's centre (the apex direction is then undefined).
  void setSensorOrigin(const Eigen::Vector2d& origin);
  /// The circle used by the last filter call.
  const Circle& getCircle() const { return circle_; }

protected:
  using Base::indices_;
  using Base::input_;
  using Base::negative_;
  using Base::removed_indices_;
  using Base::extract_removed_indices_;

  /// \throws DegenerateData when no circle is set and none can be fitted.
  void applyFilter(pcl::Indices& indices) override;

private:
  ArcTrimMode mode_ = ArcTrimMode::AngleFromApex;
  double max_angle_deg_ = 70.0;
  double end_fraction_ = 0.1;
  double apex_band_deg_ = 0.0;
  bool has_circle_ = false;
  Circle circle_{};
  int axis_a_ = 0, axis_b_ = 2;
  Eigen::Vector2d sensor_ = Eigen::Vector2d::Zero();
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/filters/impl/arc_trim.hpp"
#endif
