// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Synthetic 3D views of a sphere with known truth: the cap a camera at the origin sees, with
// Gaussian noise along the view ray, a background plane, clutter and mixed pixels.
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <pcl/point_cloud.h>

namespace spherecal::test {

/// n points on the cap of the sphere (centre c, radius R) that faces the origin, out to
/// `half_angle_deg` from the direction towards the origin, each moved along its ray from the
/// origin by N(0, sigma).
inline std::vector<Eigen::Vector3d> sphereCap(const Eigen::Vector3d& c, double R, int n, double half_angle_deg,
                                              double sigma, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, sigma);
  const Eigen::Vector3d axis = -c.normalized();
  const Eigen::Quaterniond to_axis = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis);
  const double cmin = std::cos(half_angle_deg * M_PI / 180.0);
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<std::size_t>(n));
  while (static_cast<int>(pts.size()) < n) {
    const double z = cmin + (1 - cmin) * u(rng), phi = 2 * M_PI * u(rng);  // uniform on the cap
    const double s = std::sqrt(std::max(0.0, 1 - z * z));
    const Eigen::Vector3d p = c + R * (to_axis * Eigen::Vector3d(s * std::cos(phi), s * std::sin(phi), z));
    pts.push_back(p + noise(rng) * p.normalized());
  }
  return pts;
}

/// n points on the plane z = depth, |x - cx|, |y - cy| < half, with noise N(0, sigma) in z,
/// leaving out those the sphere (c, R) hides from the origin.
inline std::vector<Eigen::Vector3d> backgroundPlane(double depth, double cx, double cy, double half, int n,
                                                    const Eigen::Vector3d& c, double R, double sigma,
                                                    std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-half, half);
  std::normal_distribution<double> noise(0, sigma);
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p(cx + u(rng), cy + u(rng), depth + noise(rng));
    const Eigen::Vector3d ray = p.normalized();
    const double along = c.dot(ray);
    if ((c - along * ray).norm() < R) continue;  // behind the sphere
    pts.push_back(p);
  }
  return pts;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr toCloud(const std::vector<Eigen::Vector3d>& pts) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  for (const Eigen::Vector3d& p : pts) {
    PointT q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    cloud->push_back(q);
  }
  return cloud;
}

}  // namespace spherecal::test
