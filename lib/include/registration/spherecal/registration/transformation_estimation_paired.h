// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Paired-point estimators in the shape of pcl::registration::TransformationEstimation
/// (derived from it, so they plug into pcl::IterativeClosestPoint::setTransformationEstimation
/// and friends): the paper's affine least squares (Liu 2021 eq. 9-10), its reweighting
/// (eq. 11-13) over the affine or the rigid fit, and a weighted rigid SVD (det = +1).
///
/// Design: the PCL base is kept (all four pure virtuals are overridden), and weights are
/// added as overloads taking `const std::vector<double>&` (STYLE.md 5: weights are
/// arguments, not state). The numerics live on Eigen types in paired_point.h; these classes
/// only gather points and forward, so the same code serves the hand-eye solver.
///
/// Source = sphere centres in the scanner frame, target = the same centres in the robot
/// frame; the matrix maps source into target. Note that the "rigid" in PCL's method name is
/// PCL's: TransformationEstimationAffine returns a general affine matrix.
///
/// pcl::Correspondence::weight is honoured as the pair's weight. It shares storage with
/// `distance` (a union in PCL): correspondences from a CorrespondenceEstimation carry
/// distances there, which would weight far pairs *more*; set weights explicitly.
///
/// Errors (unlike PCL's SVD estimator, which logs and leaves the matrix stale): size
/// mismatch, out-of-range index, non-finite point, negative / non-finite weight or all
/// weights zero throw spherecal::InvalidInput; too few pairs or degenerate spread throws
/// spherecal::DegenerateData. The output matrix is untouched when a call throws.
/// Thread safety: const methods, no mutable state.
///
/// \code
///   spherecal::TransformationEstimationReweighted<pcl::PointXYZ, pcl::PointXYZ, double> est;
///   est.setModel(spherecal::PairedModel::Affine);
///   Eigen::Matrix4d T;
///   est.estimateRigidTransformation(centres_scanner, centres_robot, weights, T);
/// \endcode
#include <pcl/correspondence.h>
#include <pcl/memory.h>
#include <pcl/point_cloud.h>
#include <pcl/registration/transformation_estimation.h>

#include <vector>

#include "spherecal/registration/paired_point.h"
#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT

namespace spherecal {

/// Common gathering of points, indices, correspondences and weights; leaves implement
/// estimate(). Not instantiable on its own.
template <typename PointSource, typename PointTarget, typename Scalar = float>
class TransformationEstimationPaired
    : public pcl::registration::TransformationEstimation<PointSource, PointTarget, Scalar> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointSource);
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointTarget);
  SPHERECAL_REQUIRE_PRECOMPILED_SCALAR(Scalar);
  using Base = pcl::registration::TransformationEstimation<PointSource, PointTarget, Scalar>;
  using Matrix4 = typename Base::Matrix4;
  using Ptr = pcl::shared_ptr<TransformationEstimationPaired<PointSource, PointTarget, Scalar>>;
  using ConstPtr =
      pcl::shared_ptr<const TransformationEstimationPaired<PointSource, PointTarget, Scalar>>;

  /// Unit weights; pair i = (cloud_src[i], cloud_tgt[i]).
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   Matrix4& transformation_matrix) const override;
  /// Unit weights; pair i = (cloud_src[indices_src[i]], cloud_tgt[i]).
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::Indices& indices_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   Matrix4& transformation_matrix) const override;
  /// Unit weights; pair i = (cloud_src[indices_src[i]], cloud_tgt[indices_tgt[i]]).
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::Indices& indices_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const pcl::Indices& indices_tgt,
                                   Matrix4& transformation_matrix) const override;
  /// Weights from pcl::Correspondence::weight (see the file comment).
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const pcl::Correspondences& correspondences,
                                   Matrix4& transformation_matrix) const override;

  /// Weighted: weights[i] belongs to pair i.
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const std::vector<double>& weights,
                                   Matrix4& transformation_matrix) const;
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::Indices& indices_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const pcl::Indices& indices_tgt,
                                   const std::vector<double>& weights,
                                   Matrix4& transformation_matrix) const;

  /// The value API: column i of source pairs with column i of target.
  virtual Eigen::Matrix4d estimate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const Eigen::VectorXd& weights) const = 0;

protected:
  TransformationEstimationPaired() = default;

private:
  void run(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
           const Eigen::VectorXd& weights, Matrix4& transformation_matrix) const;
};

/// Liu 2021 eq. (9)-(10): weighted 3x4 affine least squares (not rigid; >= 4 non-coplanar).
template <typename PointSource, typename PointTarget, typename Scalar = float>
class TransformationEstimationAffine
    : public TransformationEstimationPaired<PointSource, PointTarget, Scalar> {
public:
  using Ptr = pcl::shared_ptr<TransformationEstimationAffine<PointSource, PointTarget, Scalar>>;
  using ConstPtr =
      pcl::shared_ptr<const TransformationEstimationAffine<PointSource, PointTarget, Scalar>>;

  Eigen::Matrix4d estimate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                           const Eigen::VectorXd& weights) const override;
};

/// Weighted rigid SVD (Umeyama without scale), rotation with det = +1 (>= 3 non-collinear).
template <typename PointSource, typename PointTarget, typename Scalar = float>
class TransformationEstimationWeightedRigid
    : public TransformationEstimationPaired<PointSource, PointTarget, Scalar> {
public:
  using Ptr =
      pcl::shared_ptr<TransformationEstimationWeightedRigid<PointSource, PointTarget, Scalar>>;
  using ConstPtr = pcl::shared_ptr<
      const TransformationEstimationWeightedRigid<PointSource, PointTarget, Scalar>>;

  Eigen::Matrix4d estimate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                           const Eigen::VectorXd& weights) const override;
};

/// Liu 2021 eq. (11)-(13) iterated to convergence over the affine or the rigid fit; the
/// given weights are the prior (the paper's is 1). estimateReweighted() also returns the
/// final weights and residuals.
template <typename PointSource, typename PointTarget, typename Scalar = float>
class TransformationEstimationReweighted
    : public TransformationEstimationPaired<PointSource, PointTarget, Scalar> {
public:
  using Ptr = pcl::shared_ptr<TransformationEstimationReweighted<PointSource, PointTarget, Scalar>>;
  using ConstPtr =
      pcl::shared_ptr<const TransformationEstimationReweighted<PointSource, PointTarget, Scalar>>;

  explicit TransformationEstimationReweighted(PairedModel model = PairedModel::Affine)
      : model_(model) {}

  void setModel(PairedModel model) { model_ = model; }
  PairedModel getModel() const { return model_; }
  /// \throws InvalidOption naming the field unless max_iterations >= 0 and tolerance >= 0
  /// (finite).
  void setOptions(const ReweightOptions& options);
  const ReweightOptions& getOptions() const { return options_; }

  Eigen::Matrix4d estimate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                           const Eigen::VectorXd& weights) const override;
  ReweightResult estimateReweighted(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                    const Eigen::VectorXd& weights) const;

private:
  PairedModel model_ = PairedModel::Affine;
  ReweightOptions options_;
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/registration/impl/transformation_estimation_paired.hpp"
#endif
