// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file What the Tukey sample consensus models (circle, sphere) share: distances to a model
/// whose last coefficient is the radius, the radius limits, projection onto the model, and
/// optimizeModelCoefficients as a Tukey IRLS from the given model with a diagnostics sink.
#include <set>
#include <string>
#include <vector>

#include <pcl/memory.h>
#include <pcl/sample_consensus/sac_model.h>

#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT

namespace spherecal {

/// Outcome of an optimizeModelCoefficients call (CircleFit or SphereFit), written to a
/// user-supplied sink.
template <typename FitT>
struct TukeyDiagnostics {
  bool optimized = false;  ///< false: the input coefficients were kept
  std::string reason;      ///< why, when not optimized
  FitT fit;                ///< the full fit when optimized (weights in `inliers` order)
};

/// SampleConsensusModelTukey: the base of SampleConsensusModelTukeyCircle and
/// SampleConsensusModelTukeySphere (CRTP: ModelT is the derived model), so that the
/// overrides that only need a point-to-model distance are written once.
///
/// ModelT provides, as members the base may call (it befriends the base):
/// - `double distance(const PointT&, const Eigen::VectorXf&) const`: |distance to centre - r|;
/// - `point(const PointT&) const`: the point's coordinates as a fixed-size double vector
///   (the plane's two axes for the circle, x, y, z for the sphere);
/// - `void project(PointT&, const Eigen::VectorXf&) const`: the point moved onto the model;
/// - `void fitFinite(std::vector<point>&, const Eigen::VectorXf&, Diagnostics&) const`: the
///   IRLS from the model over the finite inliers, setting `fit`, `optimized` or `reason`;
/// - `static Eigen::VectorXf coefficients(const FitT&)`: a fit as model coefficients.
/// The radius is the last of model_size_ coefficients.
///
/// A consensus, then the Tukey refinement over its inliers (either model):
/// \code
///   TukeyCircleDiagnostics why;
///   model->setDiagnosticsSink(&why);
///   Eigen::VectorXf coeffs, refined;
///   ransac.getModelCoefficients(coeffs);
///   pcl::Indices inliers;
///   ransac.getInliers(inliers);
///   model->optimizeModelCoefficients(inliers, coeffs, refined);  // why.optimized, why.reason
/// \endcode
///
/// Thread safety: as PCL's models (one estimator per thread); the const methods do not
/// modify the model.
template <typename PointT, typename ModelT, typename FitT>
class SampleConsensusModelTukey : public pcl::SampleConsensusModel<PointT> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT);
  using Base = pcl::SampleConsensusModel<PointT>;
  using PointCloud = typename Base::PointCloud;
  using PointCloudPtr = typename Base::PointCloudPtr;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;
  using Diagnostics = TukeyDiagnostics<FitT>;

  ~SampleConsensusModelTukey() override = default;

  /// Where optimizeModelCoefficients reports its outcome (not owned; nullptr: nowhere).
  void setDiagnosticsSink(Diagnostics* sink) { diagnostics_ = sink; }

  /// The value-returning form of optimizeModelCoefficients: the IRLS over the finite
  /// `inliers`, starting from `model_coefficients`.
  Diagnostics optimize(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients) const;

  void optimizeModelCoefficients(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
                                 Eigen::VectorXf& optimized_coefficients) const override;
  void getDistancesToModel(const Eigen::VectorXf& model_coefficients, std::vector<double>& distances) const override;
  void selectWithinDistance(const Eigen::VectorXf& model_coefficients, const double threshold,
                            pcl::Indices& inliers) override;
  std::size_t countWithinDistance(const Eigen::VectorXf& model_coefficients, const double threshold) const override;
  /// \throws InvalidOption (field "model_coefficients") for an invalid model.
  void projectPoints(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
                     PointCloud& projected_points, bool copy_data_fields = true) const override;
  bool doSamplesVerifyModel(const std::set<pcl::index_t>& indices, const Eigen::VectorXf& model_coefficients,
                            const double threshold) const override;

protected:
  SampleConsensusModelTukey(const PointCloudConstPtr& cloud, bool random, const char* name, unsigned size);
  SampleConsensusModelTukey(const PointCloudConstPtr& cloud, const pcl::Indices& indices, bool random,
                            const char* name, unsigned size);

  using Base::error_sqr_dists_;
  using Base::indices_;
  using Base::input_;
  using Base::model_name_;
  using Base::model_size_;
  using Base::radius_max_;
  using Base::radius_min_;
  using Base::sample_size_;

  /// Base::isModelValid (the size), finite, r > 0 and within the radius limits.
  bool isModelValid(const Eigen::VectorXf& model_coefficients) const override;

private:
  const ModelT& model() const { return static_cast<const ModelT&>(*this); }

  Diagnostics* diagnostics_ = nullptr;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_model_tukey.hpp"
#endif
