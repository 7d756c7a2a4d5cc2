// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file A sphere as a PCL sample consensus model (derived from pcl::SampleConsensusModelSphere,
/// sac_model_sphere.hpp), refined by the Tukey IRLS of Liu 2021 eq. (6)-(8) (geometry/sphere_fit.h).
#include <pcl/memory.h>
#include <pcl/sample_consensus/model_types.h>

#include "spherecal/geometry/sphere_fit.h"
#include "spherecal/sample_consensus/sac_model_tukey.h"

namespace spherecal {

/// Outcome of the last optimizeModelCoefficients call written to a user-supplied sink.
using TukeySphereDiagnostics = TukeyDiagnostics<SphereFit>;

/// SampleConsensusModelTukeySphere: a sphere in 3D.
///
/// Coefficients (4): [0] x_c, [1] y_c, [2] z_c, [3] r, in the points' units (the layout of
/// pcl::SampleConsensusModelSphere).
///
/// Differences from pcl::SampleConsensusModelSphere:
/// - the four-point sphere is solved relative to the first point (3x3 system) instead of
///   PCL's 4x4 determinants of absolute coordinates, which lose precision far from the
///   origin (a camera's cloud sits ~1 m away); isSampleGood rejects coplanar, coincident and
///   non-finite samples silently (a relative test on the tetrahedron's volume);
/// - computeModelCoefficients never returns true with a NaN model nor one outside the
///   radius limits (set them around the certified radius to segment that sphere only);
/// - optimizeModelCoefficients runs fitSphere (Tukey IRLS; at a fixed radius when
///   setFitOptions says so) from the given model; on failure it keeps the input and, if a
///   diagnostics sink is set, records why.
///
/// \code
///   auto model = pcl::make_shared<spherecal::SampleConsensusModelTukeySphere<pcl::PointXYZ>>(cloud);
///   model->setRadiusLimits(0.9 * R, 1.1 * R);  // that sphere only
///   pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, 0.1 * R);
///   ransac.computeModel();  // then refine: SampleConsensusModelTukey's example
/// \endcode
///
/// The distance overrides, projectPoints and optimizeModelCoefficients are
/// SampleConsensusModelTukey's (sac_model_tukey.h), shared with the circle.
///
/// Thread safety: as PCL's models (one estimator per thread).
template <typename PointT>
class SampleConsensusModelTukeySphere
    : public SampleConsensusModelTukey<PointT, SampleConsensusModelTukeySphere<PointT>, SphereFit> {
public:
  using Base = SampleConsensusModelTukey<PointT, SampleConsensusModelTukeySphere<PointT>, SphereFit>;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;  // PointCloud and PointCloudPtr: Base's
  using Ptr = pcl::shared_ptr<SampleConsensusModelTukeySphere<PointT>>;
  using ConstPtr = pcl::shared_ptr<const SampleConsensusModelTukeySphere<PointT>>;

  explicit SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, bool random = false);
  SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, const pcl::Indices& indices, bool random = false);
  ~SampleConsensusModelTukeySphere() override = default;

  /// Options of the IRLS in optimizeModelCoefficients (fixed_radius > 0 holds r there).
  /// \throws InvalidOption naming the field ("tuning", "max_iterations", "tolerance",
  /// "fixed_radius") for tuning <= 0, max_iterations < 0, tolerance <= 0 or fixed_radius < 0.
  void setFitOptions(const SphereFitOptions& options);
  const SphereFitOptions& getFitOptions() const { return fit_options_; }

  bool computeModelCoefficients(const pcl::Indices& samples, Eigen::VectorXf& model_coefficients) const override;
  pcl::SacModel getModelType() const override { return pcl::SACMODEL_SPHERE; }

protected:
  using Base::input_;
  using Base::sample_size_;

  bool isSampleGood(const pcl::Indices& samples) const override;

private:
  friend Base;

  // The hooks SampleConsensusModelTukey calls (sac_model_tukey.h).
  double distance(const PointT& p, const Eigen::VectorXf& m) const;
  static Eigen::Vector3d point(const PointT& p) { return {p.x, p.y, p.z}; }
  static void project(PointT& q, const Eigen::VectorXf& m);
  void fitFinite(const std::vector<Eigen::Vector3d>& pts, const Eigen::VectorXf& m, TukeySphereDiagnostics& out) const;
  static Eigen::VectorXf coefficients(const SphereFit& fit);

  SphereFitOptions fit_options_{};
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_model_tukey_sphere.hpp"
#endif
