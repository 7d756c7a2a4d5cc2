// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <algorithm>
#include <cmath>
#include <string>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/impl/sac_model_tukey.hpp"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"

namespace spherecal {

template <typename PointT>
SampleConsensusModelTukeyCircle<PointT>::SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud,
                                                                         bool random)
    : Base(cloud, random, "SampleConsensusModelTukeyCircle", 3) {}

template <typename PointT>
SampleConsensusModelTukeyCircle<PointT>::SampleConsensusModelTukeyCircle(const PointCloudConstPtr& cloud,
                                                                         const pcl::Indices& indices, bool random)
    : Base(cloud, indices, random, "SampleConsensusModelTukeyCircle", 3) {}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::setAxes(int first, int second) {
  if (first < 0 || first > 2 || second < 0 || second > 2 || first == second)
    throw InvalidOption("setAxes", "SampleConsensusModelTukeyCircle::setAxes: axes (" + std::to_string(first) +
                                       ", " + std::to_string(second) +
                                       "), expected two different indices in 0..2 (x, y, z)");
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::setFitOptions(const CircleFitOptions& options) {
  detail::checkTukeyFitOptions("SampleConsensusModelTukeyCircle", options);
  fit_options_ = options;
}

template <typename PointT>
bool SampleConsensusModelTukeyCircle<PointT>::isSampleGood(const pcl::Indices& samples) const {
  if (samples.size() != sample_size_) return false;
  const Eigen::Vector2d a = point((*input_)[samples[0]]);
  const Eigen::Vector2d b = point((*input_)[samples[1]]) - a;
  const Eigen::Vector2d c = point((*input_)[samples[2]]) - a;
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
bool SampleConsensusModelTukeyCircle<PointT>::computeModelCoefficients(const pcl::Indices& samples,
                                                                       Eigen::VectorXf& model_coefficients) const {
  if (samples.size() != sample_size_ || !isSampleGood(samples)) return false;
  // Circumcircle relative to the first point (better conditioned than absolute coordinates).
  const Eigen::Vector2d a = point((*input_)[samples[0]]);
  const Eigen::Vector2d b = point((*input_)[samples[1]]) - a;
  const Eigen::Vector2d c = point((*input_)[samples[2]]) - a;
  const double D = 2.0 * (b.x() * c.y() - b.y() * c.x());
  const double bb = b.squaredNorm(), cc = c.squaredNorm();
  const Eigen::Vector2d u((c.y() * bb - b.y() * cc) / D, (b.x() * cc - c.x() * bb) / D);
  const double r = u.norm();
  const Eigen::Vector2d centre = a + u;
  if (!centre.allFinite() || !std::isfinite(r) || !(r > 0)) return false;
  model_coefficients.resize(3);
  model_coefficients << static_cast<float>(centre.x()), static_cast<float>(centre.y()), static_cast<float>(r);
  // Radius limits are checked here too: MSAC and LMedS treat a model whose distances
  // cannot be computed as a fatal error, not as a bad sample.
  return this->isModelValid(model_coefficients);
}

template <typename PointT>
double SampleConsensusModelTukeyCircle<PointT>::distance(const PointT& p, const Eigen::VectorXf& m) const {
  return std::abs(std::hypot(double(p.data[axis_a_]) - m[0], double(p.data[axis_b_]) - m[1]) - double(m[2]));
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::project(PointT& q, const Eigen::VectorXf& m) const {
  const double dx = q.data[axis_a_] - m[0];
  const double dz = q.data[axis_b_] - m[1];
  const double rho = std::hypot(dx, dz);
  if (!(rho > 0)) return;  // the centre projects nowhere in particular: leave it
  const double s = m[2] / rho;
  q.data[axis_a_] = static_cast<float>(m[0] + s * dx);
  q.data[axis_b_] = static_cast<float>(m[1] + s * dz);
}

template <typename PointT>
void SampleConsensusModelTukeyCircle<PointT>::fitFinite(const std::vector<Eigen::Vector2d>& pts,
                                                        const Eigen::VectorXf& m, TukeyCircleDiagnostics& out) const {
  if (pts.size() < 3) {
    out.reason = std::to_string(pts.size()) + " finite inliers, need at least 3";
    return;
  }
  try {
    const Circle start{m[0], m[1], m[2]};
    out.fit = fitCircle(pts, start, fit_options_);
  } catch (const spherecal::Error& e) {
    out.reason = e.what();
    return;
  }
  const Circle& c = out.fit.circle;
  if (!std::isfinite(c.x) || !std::isfinite(c.z) || !(c.r > 0) || !std::isfinite(c.r)) {
    out.reason = "the fit diverged to a non-finite circle";
    return;
  }
  out.optimized = true;
}

template <typename PointT>
Eigen::VectorXf SampleConsensusModelTukeyCircle<PointT>::coefficients(const CircleFit& fit) {
  Eigen::VectorXf c(3);
  c << static_cast<float>(fit.circle.x), static_cast<float>(fit.circle.z), static_cast<float>(fit.circle.r);
  return c;
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SampleConsensusModelTukeyCircle(T)                                         \
  PCL_INSTANTIATE_SampleConsensusModelTukey(T, spherecal::SampleConsensusModelTukeyCircle<T>, \
                                            spherecal::CircleFit)                              \
  template class spherecal::SampleConsensusModelTukeyCircle<T>;
