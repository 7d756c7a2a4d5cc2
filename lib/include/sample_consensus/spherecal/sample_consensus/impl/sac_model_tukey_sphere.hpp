// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"

namespace spherecal {

template <typename PointT>
SampleConsensusModelTukeySphere<PointT>::SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, bool random)
    : Base(cloud, random) {
  model_name_ = "SampleConsensusModelTukeySphere";
  sample_size_ = 4;
  model_size_ = 4;
}

template <typename PointT>
SampleConsensusModelTukeySphere<PointT>::SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud,
                                                                         const pcl::Indices& indices, bool random)
    : Base(cloud, indices, random) {
  model_name_ = "SampleConsensusModelTukeySphere";
  sample_size_ = 4;
  model_size_ = 4;
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::setFitOptions(const SphereFitOptions& options) {
  if (!(options.tuning > 0) || !std::isfinite(options.tuning))
    throw std::invalid_argument("SampleConsensusModelTukeySphere::setFitOptions: tuning " +
                                std::to_string(options.tuning) + ", expected > 0");
  if (options.max_iterations < 0 || !(options.tolerance > 0) || !(options.fixed_radius >= 0) ||
      !std::isfinite(options.fixed_radius))
    throw std::invalid_argument(
        "SampleConsensusModelTukeySphere::setFitOptions: max_iterations must be >= 0, tolerance > 0 and "
        "fixed_radius >= 0");
  fit_options_ = options;
}

template <typename PointT>
bool SampleConsensusModelTukeySphere<PointT>::isSampleGood(const pcl::Indices& samples) const {
  if (samples.size() != sample_size_) return false;
  const Eigen::Vector3d a = position((*input_)[samples[0]]);
  Eigen::Matrix3d Q;
  for (int j = 0; j < 3; ++j) Q.row(j) = (position((*input_)[samples[j + 1]]) - a).transpose();
  if (!a.allFinite() || !Q.allFinite()) return false;
  const double scale = Q.row(0).norm() * Q.row(1).norm() * Q.row(2).norm();
  if (!(scale > 0)) return false;  // coincident points
  // |det| = 6 x the tetrahedron's volume; relative to the edge lengths' product it is the
  // sample's flatness (0 for coplanar points, 1 for orthogonal edges).
  return std::abs(Q.determinant()) > 1e-6 * scale;
}

template <typename PointT>
bool SampleConsensusModelTukeySphere<PointT>::computeModelCoefficients(const pcl::Indices& samples,
                                                                       Eigen::VectorXf& model_coefficients) const {
  if (!isSampleGood(samples)) return false;
  // The centre c = a + u with 2 u.q_j = |q_j|^2 for q_j = p_j - a (j = 1..3): the sphere
  // through the four points, relative to the first.
  const Eigen::Vector3d a = position((*input_)[samples[0]]);
  Eigen::Matrix3d Q;
  Eigen::Vector3d rhs;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d q = position((*input_)[samples[j + 1]]) - a;
    Q.row(j) = 2.0 * q.transpose();
    rhs(j) = q.squaredNorm();
  }
  const Eigen::Vector3d u = Q.partialPivLu().solve(rhs);
  const double r = u.norm();
  const Eigen::Vector3d c = a + u;
  if (!c.allFinite() || !std::isfinite(r) || !(r > 0)) return false;
  model_coefficients.resize(4);
  model_coefficients << static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()),
      static_cast<float>(r);
  return isModelValid(model_coefficients);
}

template <typename PointT>
double SampleConsensusModelTukeySphere<PointT>::distance(const PointT& p, const Eigen::VectorXf& m) const {
  const Eigen::Vector3d c(m[0], m[1], m[2]);
  return std::abs((position(p) - c).norm() - double(m[3]));
}

template <typename PointT>
bool SampleConsensusModelTukeySphere<PointT>::isModelValid(const Eigen::VectorXf& model_coefficients) const {
  if (!Base::isModelValid(model_coefficients)) return false;
  if (!model_coefficients.allFinite() || !(model_coefficients[3] > 0)) return false;
  if (radius_min_ != -std::numeric_limits<double>::max() && model_coefficients[3] < radius_min_) return false;
  if (radius_max_ != std::numeric_limits<double>::max() && model_coefficients[3] > radius_max_) return false;
  return true;
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::getDistancesToModel(const Eigen::VectorXf& model_coefficients,
                                                                  std::vector<double>& distances) const {
  if (!isModelValid(model_coefficients)) {
    distances.clear();
    return;
  }
  distances.resize(indices_->size());
  for (std::size_t i = 0; i < indices_->size(); ++i) distances[i] = distance((*input_)[(*indices_)[i]], model_coefficients);
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::selectWithinDistance(const Eigen::VectorXf& model_coefficients,
                                                                   const double threshold, pcl::Indices& inliers) {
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
std::size_t SampleConsensusModelTukeySphere<PointT>::countWithinDistance(const Eigen::VectorXf& model_coefficients,
                                                                         const double threshold) const {
  if (!isModelValid(model_coefficients)) return 0;
  std::size_t n = 0;
  for (const pcl::index_t idx : *indices_)
    if (distance((*input_)[idx], model_coefficients) <= threshold) ++n;
  return n;
}

template <typename PointT>
TukeySphereDiagnostics SampleConsensusModelTukeySphere<PointT>::optimize(
    const pcl::Indices& inliers, const Eigen::VectorXf& model_coefficients) const {
  TukeySphereDiagnostics out;
  if (!isModelValid(model_coefficients)) {
    out.reason = "the given model is invalid (size, non-finite, r <= 0 or radius limits)";
    return out;
  }
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(inliers.size());
  for (const pcl::index_t idx : inliers) {
    const Eigen::Vector3d p = position((*input_)[idx]);
    if (p.allFinite()) pts.push_back(p);
  }
  try {
    Sphere start;
    start.center = Eigen::Vector3d(model_coefficients[0], model_coefficients[1], model_coefficients[2]);
    start.r = model_coefficients[3];
    out.fit = fitSphere(pts, start, fit_options_);
  } catch (const spherecal::Error& e) {
    out.reason = e.what();
    return out;
  }
  out.optimized = true;
  return out;
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::optimizeModelCoefficients(const pcl::Indices& inliers,
                                                                        const Eigen::VectorXf& model_coefficients,
                                                                        Eigen::VectorXf& optimized_coefficients) const {
  TukeySphereDiagnostics d = optimize(inliers, model_coefficients);
  optimized_coefficients = model_coefficients;
  if (d.optimized) {
    const Sphere& s = d.fit.sphere;
    optimized_coefficients.resize(4);
    optimized_coefficients << static_cast<float>(s.center.x()), static_cast<float>(s.center.y()),
        static_cast<float>(s.center.z()), static_cast<float>(s.r);
  }
  if (diagnostics_) *diagnostics_ = std::move(d);
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::projectPoints(const pcl::Indices& inliers,
                                                            const Eigen::VectorXf& model_coefficients,
                                                            PointCloud& projected_points, bool copy_data_fields) const {
  if (!isModelValid(model_coefficients))
    throw std::invalid_argument("SampleConsensusModelTukeySphere::projectPoints: the model is invalid");
  projected_points.header = input_->header;
  projected_points.is_dense = input_->is_dense;
  const Eigen::Vector3d c(model_coefficients[0], model_coefficients[1], model_coefficients[2]);
  auto project = [&](PointT& q) {
    const Eigen::Vector3d v = position(q) - c;
    const double rho = v.norm();
    if (!(rho > 0)) return;  // the centre projects nowhere in particular: leave it
    const Eigen::Vector3d p = c + v * (model_coefficients[3] / rho);
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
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
bool SampleConsensusModelTukeySphere<PointT>::doSamplesVerifyModel(const std::set<pcl::index_t>& indices,
                                                                   const Eigen::VectorXf& model_coefficients,
                                                                   const double threshold) const {
  if (!isModelValid(model_coefficients)) return false;
  for (const pcl::index_t idx : indices)
    if (!(distance((*input_)[idx], model_coefficients) <= threshold)) return false;
  return true;
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SampleConsensusModelTukeySphere(T) template class spherecal::SampleConsensusModelTukeySphere<T>;
