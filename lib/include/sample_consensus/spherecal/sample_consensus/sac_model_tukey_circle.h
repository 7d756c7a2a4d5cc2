// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file A circle in the laser plane as a PCL sample consensus model, refined by the Tukey
/// IRLS of Liu 2021 eq. (6)-(8).
#include <string>

#include <pcl/memory.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/sample_consensus/sac_model.h>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// Outcome of the last optimizeModelCoefficients call written to a user-supplied sink.
struct TukeyCircleDiagnostics {
  bool optimized = false;   ///< false: the input coefficients were kept
  std::string reason;       ///< why, when not optimized
  CircleFit fit;            ///< the full fit when optimized (weights in `inliers` order)
};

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
///   pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, 0.05);
///   ransac.computeModel();
///   Eigen::VectorXf coeffs, refined;
///   ransac.getModelCoefficients(coeffs);
///   pcl::Indices inliers;
///   ransac.getInliers(inliers);
///   model->optimizeModelCoefficients(inliers, coeffs, refined);
/// \endcode
///
/// Thread safety: as PCL's models (one estimator per thread); the const methods do not
/// modify the model.
template <typename PointT>
class SampleConsensusModelTukeyCircle : public pcl::SampleConsensusModel<PointT> {
public:
  using Base = pcl::SampleConsensusModel<PointT>;
  using PointCloud = typename Base::PointCloud;
  using PointCloudPtr = typename Base::PointCloudPtr;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;
  using Ptr = pcl::shared_ptr<SampleConsensusModelTukeyCircle<PointT>>;
  using ConstPtr = pcl::shared_ptr<const SampleConsensusModelTukeyCircle<PointT>>;

  explicit SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud, bool random = false);
  SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud, const pcl::Indices& indices,
                                  bool random = false);
  ~SampleConsensusModelTukeyCircle() override = default;

  /// Plane axes as indices into (x, y, z): default (0, 2). \throws std::invalid_argument
  /// unless 0 <= a, b <= 2 and a != b.
  void setAxes(int first, int second);
  int getFirstAxis() const { return axis_a_; }
  int getSecondAxis() const { return axis_b_; }

  /// Options of the IRLS in optimizeModelCoefficients (start is ignored: the given model is
  /// the start). \throws std::invalid_argument for tuning <= 0 or max_iterations < 0.
  void setFitOptions(const CircleFitOptions& options);
  const CircleFitOptions& getFitOptions() const { return fit_options_; }

  /// Where optimizeModelCoefficients reports its outcome (not owned; nullptr: nowhere).
  void setDiagnosticsSink(TukeyCircleDiagnostics* sink) { diagnostics_ = sink; }

  /// The value-returning form of optimizeModelCoefficients.
  TukeyCircleDiagnostics optimize(const pcl::Indices& inliers,
                                  const Eigen::VectorXf& model_coefficients) const;

  bool computeModelCoefficients(const pcl::Indices& samples,
                                Eigen::VectorXf& model_coefficients) const override;
  void optimizeModelCoefficients(const pcl::Indices& inliers,
                                 const Eigen::VectorXf& model_coefficients,
                                 Eigen::VectorXf& optimized_coefficients) const override;
  void getDistancesToModel(const Eigen::VectorXf& model_coefficients,
                           std::vector<double>& distances) const override;
  void selectWithinDistance(const Eigen::VectorXf& model_coefficients, const double threshold,
                            pcl::Indices& inliers) override;
  std::size_t countWithinDistance(const Eigen::VectorXf& model_coefficients,
                                  const double threshold) const override;
  void projectPoints(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
                     PointCloud& projected_points, bool copy_data_fields = true) const override;
  bool doSamplesVerifyModel(const std::set<pcl::index_t>& indices,
                            const Eigen::VectorXf& model_coefficients,
                            const double threshold) const override;
  pcl::SacModel getModelType() const override { return pcl::SACMODEL_CIRCLE2D; }

protected:
  using Base::error_sqr_dists_;
  using Base::indices_;
  using Base::input_;
  using Base::model_name_;
  using Base::model_size_;
  using Base::radius_max_;
  using Base::radius_min_;
  using Base::sample_size_;

  bool isModelValid(const Eigen::VectorXf& model_coefficients) const override;
  bool isSampleGood(const pcl::Indices& samples) const override;

private:
  double distance(const PointT& p, const Eigen::VectorXf& m) const;
  Eigen::Vector2d planar(const PointT& p) const { return {p.data[axis_a_], p.data[axis_b_]}; }

  int axis_a_ = 0, axis_b_ = 2;
  CircleFitOptions fit_options_{};
  TukeyCircleDiagnostics* diagnostics_ = nullptr;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_model_tukey_circle.hpp"
#endif
