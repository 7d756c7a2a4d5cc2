// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_model_tukey.h"

namespace spherecal {

namespace detail {
/// The checks of setFitOptions that CircleFitOptions and SphereFitOptions share.
/// \throws InvalidOption naming the field.
template <typename OptionsT>
void checkTukeyFitOptions(const std::string& who, const OptionsT& options) {
  const auto fail = [&who](const char* field, const std::string& what) {
    throw InvalidOption(field, who + "::setFitOptions: " + field + " " + what);
  };
  if (!(options.tuning > 0) || !std::isfinite(options.tuning))
    fail("tuning", messageNumber(options.tuning) + ", expected > 0 and finite");
  if (options.max_iterations < 0) fail("max_iterations", std::to_string(options.max_iterations) + ", expected >= 0");
  if (!(options.tolerance > 0)) fail("tolerance", messageNumber(options.tolerance) + ", expected > 0");
}
}  // namespace detail

template <typename PointT, typename ModelT, typename FitT>
SampleConsensusModelTukey<PointT, ModelT, FitT>::SampleConsensusModelTukey(const PointCloudConstPtr& cloud,
                                                                           bool random, const char* name,
                                                                           unsigned size)
    : Base(cloud, random) {
  model_name_ = name;
  sample_size_ = size;
  model_size_ = size;
}

template <typename PointT, typename ModelT, typename FitT>
SampleConsensusModelTukey<PointT, ModelT, FitT>::SampleConsensusModelTukey(const PointCloudConstPtr& cloud,
                                                                           const pcl::Indices& indices,
                                                                           bool random, const char* name,
                                                                           unsigned size)
    : Base(cloud, indices, random) {
  model_name_ = name;
  sample_size_ = size;
  model_size_ = size;
}

template <typename PointT, typename ModelT, typename FitT>
bool SampleConsensusModelTukey<PointT, ModelT, FitT>::isModelValid(const Eigen::VectorXf& model_coefficients) const {
  if (!Base::isModelValid(model_coefficients)) return false;
  const float r = model_coefficients[model_size_ - 1];
  if (!model_coefficients.allFinite() || !(r > 0)) return false;
  if (radius_min_ != -std::numeric_limits<double>::max() && r < radius_min_) return false;
  if (radius_max_ != std::numeric_limits<double>::max() && r > radius_max_) return false;
  return true;
}

template <typename PointT, typename ModelT, typename FitT>
void SampleConsensusModelTukey<PointT, ModelT, FitT>::getDistancesToModel(const Eigen::VectorXf& model_coefficients,
                                                                          std::vector<double>& distances) const {
  if (!isModelValid(model_coefficients)) {
    distances.clear();
    return;
  }
  distances.resize(indices_->size());
  for (std::size_t i = 0; i < indices_->size(); ++i)
    distances[i] = model().distance((*input_)[(*indices_)[i]], model_coefficients);
}

template <typename PointT, typename ModelT, typename FitT>
void SampleConsensusModelTukey<PointT, ModelT, FitT>::selectWithinDistance(const Eigen::VectorXf& model_coefficients,
                                                                           const double threshold,
                                                                           pcl::Indices& inliers) {
  inliers.clear();
  error_sqr_dists_.clear();
  if (!isModelValid(model_coefficients)) return;
  inliers.reserve(indices_->size());
  error_sqr_dists_.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const double d = model().distance((*input_)[idx], model_coefficients);
    if (d <= threshold) {  // NaN points fail the comparison
      inliers.push_back(idx);
      error_sqr_dists_.push_back(d * d);
    }
  }
}

template <typename PointT, typename ModelT, typename FitT>
std::size_t SampleConsensusModelTukey<PointT, ModelT, FitT>::countWithinDistance(
    const Eigen::VectorXf& model_coefficients, const double threshold) const {
  if (!isModelValid(model_coefficients)) return 0;
  std::size_t n = 0;
  for (const pcl::index_t idx : *indices_)
    if (model().distance((*input_)[idx], model_coefficients) <= threshold) ++n;
  return n;
}

template <typename PointT, typename ModelT, typename FitT>
bool SampleConsensusModelTukey<PointT, ModelT, FitT>::doSamplesVerifyModel(const std::set<pcl::index_t>& indices,
                                                                           const Eigen::VectorXf& model_coefficients,
                                                                           const double threshold) const {
  if (!isModelValid(model_coefficients)) return false;
  for (const pcl::index_t idx : indices)
    if (!(model().distance((*input_)[idx], model_coefficients) <= threshold)) return false;
  return true;
}

template <typename PointT, typename ModelT, typename FitT>
TukeyDiagnostics<FitT> SampleConsensusModelTukey<PointT, ModelT, FitT>::optimize(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients) const {
  Diagnostics out;
  if (!isModelValid(model_coefficients)) {
    out.reason = "the given model is invalid (size, non-finite, r <= 0 or radius limits)";
    return out;
  }
  std::vector<decltype(model().point(std::declval<const PointT&>()))> pts;
  pts.reserve(inliers.size());
  for (const pcl::index_t idx : inliers) {
    const auto p = model().point((*input_)[idx]);
    if (p.allFinite()) pts.push_back(p);
  }
  model().fitFinite(pts, model_coefficients, out);
  return out;
}

template <typename PointT, typename ModelT, typename FitT>
void SampleConsensusModelTukey<PointT, ModelT, FitT>::optimizeModelCoefficients(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
    Eigen::VectorXf& optimized_coefficients) const {
  Diagnostics d = optimize(inliers, model_coefficients);
  optimized_coefficients = model_coefficients;
  if (d.optimized) optimized_coefficients = ModelT::coefficients(d.fit);
  if (diagnostics_) *diagnostics_ = std::move(d);
}

template <typename PointT, typename ModelT, typename FitT>
void SampleConsensusModelTukey<PointT, ModelT, FitT>::projectPoints(const pcl::Indices& inliers,
                                                                    const Eigen::VectorXf& model_coefficients,
                                                                    PointCloud& projected_points,
                                                                    bool copy_data_fields) const {
  if (!isModelValid(model_coefficients))
    throw InvalidOption("model_coefficients", model_name_ + "::projectPoints: model_coefficients invalid (size " +
                                                  std::to_string(model_coefficients.size()) +
                                                  ", non-finite, r <= 0 or outside the radius limits)");
  projected_points.header = input_->header;
  projected_points.is_dense = input_->is_dense;
  if (copy_data_fields) {
    projected_points = *input_;
    for (const pcl::index_t idx : inliers) model().project(projected_points[idx], model_coefficients);
  } else {
    projected_points.clear();
    for (const pcl::index_t idx : inliers) {
      projected_points.push_back((*input_)[idx]);
      model().project(projected_points.back(), model_coefficients);
    }
    projected_points.width = static_cast<std::uint32_t>(projected_points.size());
    projected_points.height = 1;
  }
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SampleConsensusModelTukey(T, ModelT, FitT) \
  template class spherecal::SampleConsensusModelTukey<T, ModelT, FitT>;
