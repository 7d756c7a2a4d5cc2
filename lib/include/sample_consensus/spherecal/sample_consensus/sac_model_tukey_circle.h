// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file A circle in the laser plane as a PCL sample consensus model, refined by the Tukey
/// IRLS of Liu 2021 eq. (6)-(8).
#include <pcl/memory.h>
#include <pcl/sample_consensus/model_types.h>

#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sample_consensus/sac_model_tukey.h"

namespace spherecal {

/// Outcome of the last optimizeModelCoefficients call written to a user-supplied sink.
using TukeyCircleDiagnostics = TukeyDiagnostics<CircleFit>;

/// SampleConsensusModelTukeyCircle: a circle in a coordinate plane of the points, by
/// default the scanner's laser plane XOZ (axes 0 and 2).
///
/// Coefficients (3): [0] x_c, [1] z_c (centre along the first and second plane axis),
/// [2] r, in the points' units (like SampleConsensusModelCircle2D, whose (x, y) it
/// replaces by configurable axes).
///
/// Differences from pcl::SampleConsensusModelCircle2D:
/// - isSampleGood rejects collinear, coincident and non-finite samples (relative test on
///   the triangle's area), silently: degenerate samples are normal in RANSAC;
/// - computeModelCoefficients never returns true with a NaN or infinite model, nor with
///   one outside the radius limits (MSAC/LMedS abort on such a model otherwise);
/// - optimizeModelCoefficients runs the Tukey IRLS (weight kind, tuning and the optional
///   geometric stage set by setFitOptions) starting from the given model; on failure it
///   keeps the input and, if a diagnostics sink is set, records why.
///
/// getModelType() returns pcl::SACMODEL_CIRCLE2D: PCL's SacModel enum has no slot for
/// user models, and CIRCLE2D has the same coefficient layout and sample size.
///
/// \code
///   auto model = pcl::make_shared<spherecal::SampleConsensusModelTukeyCircle<pcl::PointXYZ>>(cloud);
///   pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, 0.05);  // mm
///   ransac.computeModel();  // then refine: SampleConsensusModelTukey's example
/// \endcode
///
/// The distance overrides, projectPoints and optimizeModelCoefficients are
/// SampleConsensusModelTukey's (sac_model_tukey.h), shared with the sphere.
///
/// Thread safety: as PCL's models (one estimator per thread); the const methods do not
/// modify the model.
template <typename PointT>
class SampleConsensusModelTukeyCircle
    : public SampleConsensusModelTukey<PointT, SampleConsensusModelTukeyCircle<PointT>, CircleFit> {
public:
  using Base = SampleConsensusModelTukey<PointT, SampleConsensusModelTukeyCircle<PointT>, CircleFit>;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;  // PointCloud and PointCloudPtr: Base's
  using Ptr = pcl::shared_ptr<SampleConsensusModelTukeyCircle<PointT>>;
  using ConstPtr = pcl::shared_ptr<const SampleConsensusModelTukeyCircle<PointT>>;

  explicit SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud, bool random = false);
  SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud, const pcl::Indices& indices,
                                  bool random = false);
  ~SampleConsensusModelTukeyCircle() override = default;

  /// Plane axes as indices into (x, y, z): default (0, 2). \throws InvalidOption (field
  /// "setAxes") unless 0 <= a, b <= 2 and a != b.
  void setAxes(int first, int second);
  int getFirstAxis() const { return axis_a_; }
  int getSecondAxis() const { return axis_b_; }

  /// Options of the IRLS in optimizeModelCoefficients (start is ignored: the given model is
  /// the start). \throws InvalidOption naming the field ("tuning", "max_iterations",
  /// "tolerance") for tuning <= 0, max_iterations < 0 or tolerance <= 0.
  void setFitOptions(const CircleFitOptions& options);
  const CircleFitOptions& getFitOptions() const { return fit_options_; }

  bool computeModelCoefficients(const pcl::Indices& samples,
                                Eigen::VectorXf& model_coefficients) const override;
  pcl::SacModel getModelType() const override { return pcl::SACMODEL_CIRCLE2D; }

protected:
  using Base::input_;
  using Base::sample_size_;

  bool isSampleGood(const pcl::Indices& samples) const override;

private:
  friend Base;

  // The hooks SampleConsensusModelTukey calls (sac_model_tukey.h).
  double distance(const PointT& p, const Eigen::VectorXf& m) const;
  Eigen::Vector2d point(const PointT& p) const { return {p.data[axis_a_], p.data[axis_b_]}; }
  void project(PointT& q, const Eigen::VectorXf& m) const;
  void fitFinite(const std::vector<Eigen::Vector2d>& pts, const Eigen::VectorXf& m,
                 TukeyCircleDiagnostics& out) const;
  static Eigen::VectorXf coefficients(const CircleFit& fit);

  int axis_a_ = 0, axis_b_ = 2;
  CircleFitOptions fit_options_{};
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_model_tukey_circle.hpp"
#endif
