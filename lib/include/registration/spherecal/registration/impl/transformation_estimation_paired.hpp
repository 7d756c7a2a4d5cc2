// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <string>

#include "spherecal/error.h"
#include "spherecal/registration/transformation_estimation_paired.h"

namespace spherecal {
namespace detail {

template <typename PointT>
Eigen::Matrix3Xd gatherPoints(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                              const char* what) {
  const std::size_t n = indices ? indices->size() : cloud.size();
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const pcl::index_t k = indices ? (*indices)[i] : static_cast<pcl::index_t>(i);
    if (k < 0 || static_cast<std::size_t>(k) >= cloud.size())
      throw InvalidInput(std::string(what) + " index " + std::to_string(i) + " is " +
                         std::to_string(k) + ", expected 0.." + std::to_string(cloud.size()) +
                         " (exclusive)");
    const PointT& p = cloud[static_cast<std::size_t>(k)];
    m.col(static_cast<Eigen::Index>(i)) << p.x, p.y, p.z;
  }
  return m;
}

inline Eigen::VectorXd toWeights(const std::vector<double>& w) {
  return Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size()));
}

}  // namespace detail

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::run(
    const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const Eigen::VectorXd& weights,
    Matrix4& transformation_matrix) const {
  transformation_matrix = estimate(source, target, weights).template cast<Scalar>();
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::PointCloud<PointTarget>& cloud_tgt,
    Matrix4& transformation_matrix) const {
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, nullptr, "source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, nullptr, "target");
  run(src, tgt, Eigen::VectorXd::Ones(static_cast<Eigen::Index>(cloud_src.size())),
      transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::Indices& indices_src,
    const pcl::PointCloud<PointTarget>& cloud_tgt, Matrix4& transformation_matrix) const {
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, &indices_src, "source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, nullptr, "target");
  run(src, tgt, Eigen::VectorXd::Ones(static_cast<Eigen::Index>(indices_src.size())),
      transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::Indices& indices_src,
    const pcl::PointCloud<PointTarget>& cloud_tgt, const pcl::Indices& indices_tgt,
    Matrix4& transformation_matrix) const {
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, &indices_src, "source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, &indices_tgt, "target");
  run(src, tgt, Eigen::VectorXd::Ones(static_cast<Eigen::Index>(indices_src.size())),
      transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::PointCloud<PointTarget>& cloud_tgt,
    const pcl::Correspondences& correspondences, Matrix4& transformation_matrix) const {
  pcl::Indices is, it;
  Eigen::VectorXd w(static_cast<Eigen::Index>(correspondences.size()));
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    is.push_back(correspondences[i].index_query);
    it.push_back(correspondences[i].index_match);
    w(static_cast<Eigen::Index>(i)) = correspondences[i].weight;
  }
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, &is, "correspondence source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, &it, "correspondence target");
  run(src, tgt, w, transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::PointCloud<PointTarget>& cloud_tgt,
    const std::vector<double>& weights, Matrix4& transformation_matrix) const {
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, nullptr, "source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, nullptr, "target");
  run(src, tgt, detail::toWeights(weights), transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationPaired<PointSource, PointTarget, Scalar>::estimateRigidTransformation(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::Indices& indices_src,
    const pcl::PointCloud<PointTarget>& cloud_tgt, const pcl::Indices& indices_tgt,
    const std::vector<double>& weights, Matrix4& transformation_matrix) const {
  const Eigen::Matrix3Xd src =
      detail::gatherPoints(cloud_src, &indices_src, "source");  // source first: message order
  const Eigen::Matrix3Xd tgt = detail::gatherPoints(cloud_tgt, &indices_tgt, "target");
  run(src, tgt, detail::toWeights(weights), transformation_matrix);
}

template <typename PointSource, typename PointTarget, typename Scalar>
Eigen::Matrix4d TransformationEstimationAffine<PointSource, PointTarget, Scalar>::estimate(
    const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
    const Eigen::VectorXd& weights) const {
  return estimateAffineWeighted(source, target, weights);
}

template <typename PointSource, typename PointTarget, typename Scalar>
Eigen::Matrix4d TransformationEstimationWeightedRigid<PointSource, PointTarget, Scalar>::estimate(
    const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
    const Eigen::VectorXd& weights) const {
  return estimateRigidWeighted(source, target, weights);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationReweighted<PointSource, PointTarget, Scalar>::setOptions(
    const ReweightOptions& options) {
  if (options.max_iterations < 0)
    throw InvalidOption("max_iterations", "TransformationEstimationReweighted::setOptions: max_iterations " +
                                              std::to_string(options.max_iterations) + ", expected >= 0");
  if (!std::isfinite(options.tolerance) || options.tolerance < 0)
    throw InvalidOption("tolerance", "TransformationEstimationReweighted::setOptions: tolerance " +
                                         messageNumber(options.tolerance) + ", expected finite >= 0");
  options_ = options;
}

template <typename PointSource, typename PointTarget, typename Scalar>
Eigen::Matrix4d TransformationEstimationReweighted<PointSource, PointTarget, Scalar>::estimate(
    const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
    const Eigen::VectorXd& weights) const {
  return estimateReweighted(source, target, weights).matrix;
}

template <typename PointSource, typename PointTarget, typename Scalar>
ReweightResult
TransformationEstimationReweighted<PointSource, PointTarget, Scalar>::estimateReweighted(
    const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
    const Eigen::VectorXd& weights) const {
  return spherecal::estimateReweighted(source, target, weights, model_, options_);
}

}  // namespace spherecal

#define PCL_INSTANTIATE_TransformationEstimationPaired(S, T, Scalar) \
  template class spherecal::TransformationEstimationPaired<S, T, Scalar>;
#define PCL_INSTANTIATE_TransformationEstimationAffine(S, T, Scalar) \
  template class spherecal::TransformationEstimationAffine<S, T, Scalar>;
#define PCL_INSTANTIATE_TransformationEstimationWeightedRigid(S, T, Scalar) \
  template class spherecal::TransformationEstimationWeightedRigid<S, T, Scalar>;
#define PCL_INSTANTIATE_TransformationEstimationReweighted(S, T, Scalar) \
  template class spherecal::TransformationEstimationReweighted<S, T, Scalar>;
