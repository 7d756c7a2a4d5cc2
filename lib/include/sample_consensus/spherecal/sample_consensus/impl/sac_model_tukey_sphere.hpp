// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <string>

#include <Eigen/LU>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/impl/sac_model_tukey.hpp"
#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"

namespace spherecal {

template <typename PointT>
SampleConsensusModelTukeySphere<PointT>::SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud, bool random)
    : Base(cloud, random, "SampleConsensusModelTukeySphere", 4) {}

template <typename PointT>
SampleConsensusModelTukeySphere<PointT>::SampleConsensusModelTukeySphere(const PointCloudConstPtr& cloud,
                                                                         const pcl::Indices& indices, bool random)
    : Base(cloud, indices, random, "SampleConsensusModelTukeySphere", 4) {}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::setFitOptions(const SphereFitOptions& options) {
  detail::checkTukeyFitOptions("SampleConsensusModelTukeySphere", options);
  if (!(options.fixed_radius >= 0) || !std::isfinite(options.fixed_radius))
    throw InvalidOption("fixed_radius", "SampleConsensusModelTukeySphere::setFitOptions: fixed_radius " +
                                            messageNumber(options.fixed_radius) + ", expected >= 0 and finite (0: free)");
  fit_options_ = options;
}

template <typename PointT>
bool SampleConsensusModelTukeySphere<PointT>::isSampleGood(const pcl::Indices& samples) const {
  if (samples.size() != sample_size_) return false;
  const Eigen::Vector3d a = point((*input_)[samples[0]]);
  Eigen::Matrix3d Q;
  for (int j = 0; j < 3; ++j) Q.row(j) = (point((*input_)[samples[j + 1]]) - a).transpose();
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
  const Eigen::Vector3d a = point((*input_)[samples[0]]);
  Eigen::Matrix3d Q;
  Eigen::Vector3d rhs;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d q = point((*input_)[samples[j + 1]]) - a;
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
  return this->isModelValid(model_coefficients);
}

template <typename PointT>
double SampleConsensusModelTukeySphere<PointT>::distance(const PointT& p, const Eigen::VectorXf& m) const {
  const Eigen::Vector3d c(m[0], m[1], m[2]);
  return std::abs((point(p) - c).norm() - double(m[3]));
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::project(PointT& q, const Eigen::VectorXf& m) {
  const Eigen::Vector3d c(m[0], m[1], m[2]);
  const Eigen::Vector3d v = point(q) - c;
  const double rho = v.norm();
  if (!(rho > 0)) return;  // the centre projects nowhere in particular: leave it
  const Eigen::Vector3d p = c + v * (m[3] / rho);
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
}

template <typename PointT>
void SampleConsensusModelTukeySphere<PointT>::fitFinite(const std::vector<Eigen::Vector3d>& pts,
                                                        const Eigen::VectorXf& m, TukeySphereDiagnostics& out) const {
  try {
    Sphere start;
    start.center = Eigen::Vector3d(m[0], m[1], m[2]);
    start.r = m[3];
    out.fit = fitSphere(pts, start, fit_options_);
  } catch (const spherecal::Error& e) {
    out.reason = e.what();
    return;
  }
  out.optimized = true;
}

template <typename PointT>
Eigen::VectorXf SampleConsensusModelTukeySphere<PointT>::coefficients(const SphereFit& fit) {
  const Sphere& s = fit.sphere;
  Eigen::VectorXf c(4);
  c << static_cast<float>(s.center.x()), static_cast<float>(s.center.y()), static_cast<float>(s.center.z()),
      static_cast<float>(s.r);
  return c;
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SampleConsensusModelTukeySphere(T)                                         \
  PCL_INSTANTIATE_SampleConsensusModelTukey(T, spherecal::SampleConsensusModelTukeySphere<T>, \
                                            spherecal::SphereFit)                              \
  template class spherecal::SampleConsensusModelTukeySphere<T>;
