// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <stdexcept>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"

namespace spherecal {

template <typename PointT>
SampleConsensusModelTukeyCircle<PointT>::SampleConsensusModelTukeyCircle(
    const PointCloudConstPtr& cloud, bool random)
    : Base(cloud, random) {
  model_name_ = "SampleConsensusModelTukeyCircle";
  sample_size_ = 3;
  model_size_ = 3;
}

template <typename PointT>
SampleConsensusModelTukeyCircle<PointT>::SampleConsensusModelTukeyCircle(
    const PointCloudConstPtr& cloud, const pcl::Indices& indices, bool random)
    : Base(cloud, indices, random) {
  model_name_ = "SampleConsensusModelTukeyCircle";
  sample_size_ = 3;
  model_size_ = 3;
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::setAxes(int first, int second) {
  if (first < 0 || first > 2 || second < 0 || second > 2 || first == second)
    throw std::invalid_argument("SampleConsensusModelTukeyCircle::setAxes: axes (" +
                                std::to_string(first) + ", " + std::to_string(second) +
                                "), expected two different indices in 0..2 (x, y, z)");
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::setFitOptions(const CircleFitOptions& options) {
  if (!(options.tuning > 0) || !std::isfinite(options.tuning))
    throw std::invalid_argument("SampleConsensusModelTukeyCircle::setFitOptions: tuning " +
                                std::to_string(options.tuning) + ", expected > 0");
  if (options.max_iterations < 0 || !(options.tolerance > 0))
    throw std::invalid_argument(
        "SampleConsensusModelTukeyCircle::setFitOptions: max_iterations must be >= 0 and "
        "tolerance > 0");
  fit_options_ = options;
}

template <typename PointT>
bool SampleConsensusModelTukeyCircle<PointT>::isSampleGood(const pcl::Indices& samples) const {
  if (samples.size() != sample_size_) return false;
  const Eigen::Vector2d a = planar((*input_)[samples[0]]);
  const Eigen::Vector2d b = planar((*input_)[samples[1]]) - a;
  const Eigen::Vector2d c = planar((*input_)[samples[2]]) - a;
  if (!a.allFinite() || !b.allFinite() || !c.allFinite()) return false;
  const double cross = b.x() * c.y() - b.y() * c.x();
  const double bb = b.squaredNorm(), cc = c.squaredNorm(), bc = (b - c).squaredNorm();
  const double longest = std::max({bb, cc, bc});
  // Coincident (a side of length 0) or collinear up to rounding of float coordinates:
  // |cross| = 2 * area; relative to the longest side squared it is the triangle's flatness.
  if (bb == 0 || cc == 0 || bc == 0) return false;
  return std::abs(cross) > 1e-7 * longest;
}

template <typename PointT>
bool SampleConsensusModelTukeyCircle<PointT>::computeModelCoefficients(
    const pcl::Indices& samples, Eigen::VectorXf& model_coefficients) const {
  if (samples.size() != sample_size_ || !isSampleGood(samples)) return false;
  // Circumcircle relative to the first point (better conditioned than absolute coordinates).
  const Eigen::Vector2d a = planar((*input_)[samples[0]]);
  const Eigen::Vector2d b = planar((*input_)[samples[1]]) - a;
  const Eigen::Vector2d c = planar((*input_)[samples[2]]) - a;
  const double D = 2.0 * (b.x() * c.y() - b.y() * c.x());
  const double bb = b.squaredNorm(), cc = c.squaredNorm();
  const Eigen::Vector2d u((c.y() * bb - b.y() * cc) / D, (b.x() * cc - c.x() * bb) / D);
  const double r = u.norm();
  const Eigen::Vector2d centre = a + u;
  if (!centre.allFinite() || !std::isfinite(r) || !(r > 0)) return false;
  model_coefficients.resize(3);
  model_coefficients << static_cast<float>(centre.x()), static_cast<float>(centre.y()),
      static_cast<float>(r);
  // Radius limits are checked here too: MSAC and LMedS treat a model whose distances
  // cannot be computed as a fatal error, not as a bad sample.
  return isModelValid(model_coefficients);
}

template <typename PointT>
double SampleConsensusModelTukeyCircle<PointT>::distance(const PointT& p,
                                                         const Eigen::VectorXf& m) const {
  return std::abs(std::hypot(double(p.data[axis_a_]) - m[0], double(p.data[axis_b_]) - m[1]) -
                  double(m[2]));
}

template <typename PointT>
bool SampleConsensusModelTukeyCircle<PointT>::isModelValid(
    const Eigen::VectorXf& model_coefficients) const {
  if (!Base::isModelValid(model_coefficients)) return false;
  if (!model_coefficients.allFinite() || !(model_coefficients[2] > 0)) return false;
  if (radius_min_ != -std::numeric_limits<double>::max() && model_coefficients[2] < radius_min_)
    return false;
  if (radius_max_ != std::numeric_limits<double>::max() && model_coefficients[2] > radius_max_)
    return false;
  return true;
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::getDistancesToModel(
    const Eigen::VectorXf& model_coefficients, std::vector<double>& distances) const {
  if (!isModelValid(model_coefficients)) {
    distances.clear();
    return;
  }
  distances.resize(indices_->size());
  for (std::size_t i = 0; i < indices_->size(); ++i)
    distances[i] = distance((*input_)[(*indices_)[i]], model_coefficients);
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::selectWithinDistance(
    const Eigen::VectorXf& model_coefficients, const double threshold, pcl::Indices& inliers) {
  inliers.clear();
  error_sqr_dists_.clear();
  if (!isModelValid(model_coefficients)) return;
  inliers.reserve(indices_->size());
  error_sqr_dists_.reserve(indices_->size());
  for (const pcl::index_t idx : *indices_) {
    const double d = distance((*input_)[idx], model_coefficients);
    if (d <= threshold) {  // NaN points fail the comparison
      inliers.push_back(idx);
      error_sqr_dists_.push_back(d * d);
    }
  }
}

template <typename PointT>
std::size_t SampleConsensusModelTukeyCircle<PointT>::countWithinDistance(
    const Eigen::VectorXf& model_coefficients, const double threshold) const {
  if (!isModelValid(model_coefficients)) return 0;
  std::size_t n = 0;
  for (const pcl::index_t idx : *indices_)
    if (distance((*input_)[idx], model_coefficients) <= threshold) ++n;
  return n;
}

template <typename PointT>
TukeyCircleDiagnostics SampleConsensusModelTukeyCircle<PointT>::optimize(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients) const {
  TukeyCircleDiagnostics out;
  if (!isModelValid(model_coefficients)) {
    out.reason = "the given model is invalid (size, non-finite, r <= 0 or radius limits)";
    return out;
  }
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(inliers.size());
  for (const pcl::index_t idx : inliers) {
    const Eigen::Vector2d p = planar((*input_)[idx]);
    if (p.allFinite()) pts.push_back(p);
  }
  if (pts.size() < 3) {
    out.reason = std::to_string(pts.size()) + " finite inliers, need at least 3";
    return out;
  }
  try {
    const Circle start{model_coefficients[0], model_coefficients[1], model_coefficients[2]};
    out.fit = fitCircle(pts, start, fit_options_);
  } catch (const spherecal::Error& e) {
    out.reason = e.what();
    return out;
  }
  const Circle& c = out.fit.circle;
  if (!std::isfinite(c.x) || !std::isfinite(c.z) || !(c.r > 0) || !std::isfinite(c.r)) {
    out.reason = "the fit diverged to a non-finite circle";
    return out;
  }
  out.optimized = true;
  return out;
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::optimizeModelCoefficients(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
    Eigen::VectorXf& optimized_coefficients) const {
  TukeyCircleDiagnostics d = optimize(inliers, model_coefficients);
  optimized_coefficients = model_coefficients;
  if (d.optimized) {
    optimized_coefficients.resize(3);
    optimized_coefficients << static_cast<float>(d.fit.circle.x),
        static_cast<float>(d.fit.circle.z), static_cast<float>(d.fit.circle.r);
  }
  if (diagnostics_) *diagnostics_ = std::move(d);
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::projectPoints(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients,
    PointCloud& projected_points, bool copy_data_fields) const {
  if (!isModelValid(model_coefficients))
    throw std::invalid_argument(
        "SampleConsensusModelTukeyCircle::projectPoints: the model is invalid");
  projected_points.header = input_->header;
  projected_points.is_dense = input_->is_dense;
  auto project = [&](PointT& q) {
    const double dx = q.data[axis_a_] - model_coefficients[0];
    const double dz = q.data[axis_b_] - model_coefficients[1];
    const double rho = std::hypot(dx, dz);
    if (!(rho > 0)) return;  // the centre projects nowhere in particular: leave it
    const double s = model_coefficients[2] / rho;
    q.data[axis_a_] = static_cast<float>(model_coefficients[0] + s * dx);
    q.data[axis_b_] = static_cast<float>(model_coefficients[1] + s * dz);
  };
  if (copy_data_fields) {
    projected_points = *input_;
    for (const pcl::index_t idx : inliers) project(projected_points[idx]);
  } else {
    projected_points.clear();
    for (const pcl::index_t idx : inliers) {
      projected_points.push_back((*input_)[idx]);
      project(projected_points.back());
    }
    projected_points.width = static_cast<std::uint32_t>(projected_points.size());
    projected_points.height = 1;
  }
}

template <typename PointT>
bool SampleConsensusModelTukeyCircle<PointT>::doSamplesVerifyModel(
    const std::set<pcl::index_t>& indices, const Eigen::VectorXf& model_coefficients,
    const double threshold) const {
  if (!isModelValid(model_coefficients)) return false;
  for (const pcl::index_t idx : indices)
    if (!(distance((*input_)[idx], model_coefficients) <= threshold)) return false;
  return true;
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SampleConsensusModelTukeyCircle(T) \
  template class spherecal::SampleConsensusModelTukeyCircle<T>;
