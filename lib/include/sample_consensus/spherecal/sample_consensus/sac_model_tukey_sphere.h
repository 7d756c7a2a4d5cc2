// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file A sphere as a PCL sample consensus model (derived from pcl::SampleConsensusModelSphere,
/// sac_model_sphere.hpp), refined by the Tukey IRLS of Liu 2021 eq. (6)-(8) (geometry/sphere_fit.h).
#include <string>

#include <pcl/memory.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/sample_consensus/sac_model.h>

#include "spherecal/geometry/sphere_fit.h"

namespace spherecal {

/// Outcome of the last optimizeModelCoefficients call written to a user-supplied sink.
struct TukeySphereDiagnostics {
  bool optimized = false;  ///< false: the input coefficients were kept
  std::string reason;      ///< why, when not optimized
  SphereFit fit;           ///< the full fit when optimized (weights in `inliers` order)
};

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
///   model->setRadiusLimits(0.9 * R, 1.1 * R);
///   pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, 0.1 * R);
///   ransac.computeModel();
///   Eigen::VectorXf coeffs, refined;
///   ransac.getModelCoefficients(coeffs);
///   pcl::Indices inliers;
///   ransac.getInliers(inliers);
///   model->optimizeModelCoefficients(inliers, coeffs, refined);
/// \endcode
///
/// Thread safety: as PCL's models (one estimator per thread).
template <typename PointT>
class SampleConsensusModelTukeySphere : public pcl::SampleConsensusModel<PointT> {
public:
  using Base = pcl::SampleConsensusModel<PointT>;
  using PointCloud = typename Base::PointCloud;
  using PointCloudPtr = typename Base::PointCloudPtr;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;
  using Ptr = pcl::shared_ptr<SampleConsensusModelTukeySphere<PointT>>;
  using ConstPtr = pcl::shared_ptr<const SampleConsensusModelTukeySphere<PointT>>;

  explicit SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, bool random = false);
  SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, const pcl::Indices& indices, bool random = false);
  ~SampleConsensusModelTukeySphere() override = default;

  /// Options of the IRLS in optimizeModelCoefficients (fixed_radius > 0 holds r there).
  /// \throws std::invalid_argument for tuning <= 0, max_iterations < 0 or fixed_radius < 0.
  void setFitOptions(const SphereFitOptions& options);
  const SphereFitOptions& getFitOptions() const { return fit_options_; }

  /// Where optimizeModelCoefficients reports its outcome (not owned; nullptr: nowhere).
  void setDiagnosticsSink(TukeySphereDiagnostics* sink) { diagnostics_ = sink; }

  /// The value-returning form of optimizeModelCoefficients.
  TukeySphereDiagnostics optimize(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients) const;

  bool computeModelCoefficients(const pcl::Indices& samples, Eigen::VectorXf& model_coefficients) const override;
  void optimizeModelCoefficients(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
                                 Eigen::VectorXf& optimized_coefficients) const override;
  void getDistancesToModel(const Eigen::VectorXf& model_coefficients, std::vector<double>& distances) const override;
  void selectWithinDistance(const Eigen::VectorXf& model_coefficients, const double threshold,
                            pcl::Indices& inliers) override;
  std::size_t countWithinDistance(const Eigen::VectorXf& model_coefficients, const double threshold) const override;
  void projectPoints(const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
                     PointCloud& projected_points, bool copy_data_fields = true) const override;
  bool doSamplesVerifyModel(const std::set<pcl::index_t>& indices, const Eigen::VectorXf& model_coefficients,
                            const double threshold) const override;
  pcl::SacModel getModelType() const override { return pcl::SACMODEL_SPHERE; }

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
  static Eigen::Vector3d position(const PointT& p) { return {p.x, p.y, p.z}; }

  SphereFitOptions fit_options_{};
  TukeySphereDiagnostics* diagnostics_ = nullptr;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_model_tukey_sphere.hpp"
#endif
