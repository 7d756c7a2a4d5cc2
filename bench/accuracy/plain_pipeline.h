// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The plain pipeline, the floor `best` must beat (bench only): per profile, drop
// the points not connected to the arc and fit a robust circle on all the rest; per dataset,
// the rigid least-squares solve with the sphere centre estimated. No end trimming, no gate,
// no weighting, no model choice.
//
// - The arc: MSAC with our circle model (a 3-point RANSAC family, 0.1 mm band, radius 1 mm to
//   1.02 R), then the connected component of the points (links shorter than kLinkPixels x
//   the median spacing of the arc's consecutive inliers) holding most MSAC inliers.
// - The circle: fitCircle from the MSAC circle, Tukey biweight IRLS with the MAD scale
//   (sigma = median|d| / 0.6745) at the textbook tuning 4.685 (95 % efficiency under Gaussian
//   noise), geometric refinement; on every point of the component. A circle larger than
//   1.02 R (no section is) drops the profile.
// - The centre: Liu 2021 eq. 3, d = sqrt(max(0, R^2 - r^2)), the dataset's side.
// - The solve: min sum_i |e_i|^2 over (R, t, p), e_i the base-frame residual of formats.md
//   (eye-to-hand R c_i + t - T_BE,i p; eye-in-hand T_BE,i (R c_i + t) - p), from a linear
//   start (R as 9 free entries, projected onto SO(3)) by Gauss-Newton with LM damping.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>

#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"

namespace spherecal::bench {

constexpr double kPlainBand = 0.1;         ///< MSAC inlier band, mm (the floor's stated "0.1 mm band")
constexpr int kPlainIterations = 1000;     ///< MSAC iterations
constexpr double kLinkPixels = 10.0;       ///< connectivity: gaps up to 10 pixels' spacing
constexpr double kPlainTuning = 4.685;     ///< Tukey biweight, 95 % Gaussian efficiency
constexpr std::size_t kPlainMinPoints = 10;
constexpr double kPlainMaxRadius = 1.02;   ///< largest section / R (a section is at most R)

/// Union-find over the points, linked when closer than `link` (grid of cell `link`).
inline std::vector<int> components(const std::vector<Eigen::Vector2d>& pts, double link) {
  const std::size_t n = pts.size();
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&parent](int i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      parent[static_cast<std::size_t>(i)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
      i = parent[static_cast<std::size_t>(i)];
    }
    return i;
  };
  auto key = [link](double x, double z) {
    const auto ix = static_cast<unsigned long long>(static_cast<long long>(std::floor(x / link)));
    const auto iz = static_cast<unsigned long long>(static_cast<long long>(std::floor(z / link)));
    return (ix << 32) ^ (iz & 0xffffffffULL);
  };
  std::unordered_map<unsigned long long, std::vector<int>> grid;
  for (std::size_t i = 0; i < n; ++i) grid[key(pts[i].x(), pts[i].y())].push_back(static_cast<int>(i));
  const double link2 = link * link;
  for (std::size_t i = 0; i < n; ++i) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = grid.find(key(pts[i].x() + dx * link, pts[i].y() + dz * link));
        if (it == grid.end()) continue;
        for (int j : it->second) {
          if (j <= static_cast<int>(i) || (pts[static_cast<std::size_t>(j)] - pts[i]).squaredNorm() > link2) continue;
          const int a = find(static_cast<int>(i)), b = find(j);
          if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
        }
      }
  }
  std::vector<int> label(n);
  for (std::size_t i = 0; i < n; ++i) label[i] = find(static_cast<int>(i));
  return label;
}

/// The plain circle of one profile (finite points, mm), or none when MSAC finds no arc.
inline std::optional<CircleFit> plainCircle(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud,
                                            double sphere_radius) {
  if (cloud->size() < kPlainMinPoints) return std::nullopt;
  SACSegmentationTukeyCircle<pcl::PointXYZI> seg;
  seg.setInputCloud(cloud);
  seg.setMethodType(pcl::SAC_MSAC);
  seg.setDistanceThreshold(kPlainBand);
  seg.setRadiusLimits(1.0, kPlainMaxRadius * sphere_radius);
  seg.setMaxIterations(kPlainIterations);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  seg.segment(inliers, coefficients);
  if (coefficients.values.size() < 3 || inliers.indices.size() < kPlainMinPoints) return std::nullopt;
  Circle start;
  start.x = coefficients.values[0];
  start.z = coefficients.values[1];
  start.r = coefficients.values[2];
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(cloud->size());
  for (const pcl::PointXYZI& p : *cloud) pts.emplace_back(p.x, p.z);
  // The arc's pixel spacing: consecutive MSAC inliers in angle about the MSAC circle.
  std::vector<std::pair<double, int>> by_angle;
  for (int i : inliers.indices)
    by_angle.emplace_back(std::atan2(pts[static_cast<std::size_t>(i)].x() - start.x,
                                     pts[static_cast<std::size_t>(i)].y() - start.z),
                          i);
  std::sort(by_angle.begin(), by_angle.end());
  std::vector<double> gaps;
  for (std::size_t k = 1; k < by_angle.size(); ++k)
    gaps.push_back((pts[static_cast<std::size_t>(by_angle[k].second)] -
                    pts[static_cast<std::size_t>(by_angle[k - 1].second)])
                       .norm());
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2), gaps.end());
  const double link = kLinkPixels * std::max(gaps[gaps.size() / 2], 1e-6);
  const std::vector<int> label = components(pts, link);
  std::unordered_map<int, std::size_t> votes;
  for (int i : inliers.indices) ++votes[label[static_cast<std::size_t>(i)]];
  const int arc = std::max_element(votes.begin(), votes.end(), [](const auto& a, const auto& b) {
                    return a.second < b.second || (a.second == b.second && a.first > b.first);
                  })->first;
  std::vector<Eigen::Vector2d> kept;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (label[i] == arc) kept.push_back(pts[i]);
  if (kept.size() < kPlainMinPoints) return std::nullopt;
  CircleFitOptions options;
  options.robust = true;
  options.weight = TukeyWeight::Biweight;
  options.tuning = kPlainTuning;
  options.geometric = true;
  try {
    CircleFit fit = fitCircle(kept, start, options);
    // A section is at most R (MSAC's own limit): a larger circle is not the arc (on `hard` the
    // IRLS from a consensus circle on the plate runs off to a near-straight circle).
    if (!(fit.circle.r <= kPlainMaxRadius * sphere_radius)) return std::nullopt;
    return fit;
  } catch (const DegenerateData&) {
    return std::nullopt;
  }
}

/// The plain solve's estimate.
struct PlainSolution {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Base-frame residual e_i of formats.md and its Jacobian in (rotation about the parent
/// frame, t, p) for centre c (scanner frame) and pose T_BE.
inline Eigen::Vector3d plainResidual(Setup setup, const Eigen::Isometry3d& T, const Eigen::Vector3d& p,
                                     const Eigen::Vector3d& c, const Eigen::Isometry3d& T_BE,
                                     Eigen::Matrix<double, 3, 9>* J) {
  const Eigen::Vector3d rc = T.linear() * c;
  Eigen::Matrix3d skew;
  skew << 0, -rc.z(), rc.y(), rc.z(), 0, -rc.x(), -rc.y(), rc.x(), 0;
  if (setup == Setup::EyeToHand) {
    if (J) *J << -skew, Eigen::Matrix3d::Identity(), -T_BE.linear();
    return rc + T.translation() - T_BE * p;
  }
  if (J) *J << -T_BE.linear() * skew, T_BE.linear(), -Eigen::Matrix3d::Identity();
  return T_BE * (rc + T.translation()) - p;
}

/// Unweighted rigid least squares with the sphere centre unknown over every observation
/// (centre (x, sign(side) d, z), side Auto taken as Plus). \throws DegenerateData for fewer
/// than 5 observations or a rank-deficient linear start.
inline PlainSolution plainSolve(Setup setup, const AlignedVector<HandEyeObservation>& obs) {
  const int n = static_cast<int>(obs.size());
  if (n < 5) throw DegenerateData("plain solve: " + std::to_string(n) + " observations, need 5");
  std::vector<Eigen::Vector3d> c(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const HandEyeObservation& o = obs[static_cast<std::size_t>(i)];
    c[static_cast<std::size_t>(i)] = Eigen::Vector3d(o.x, (o.side == Side::Minus ? -1.0 : 1.0) * o.d, o.z);
  }
  // Linear start: unknowns vec(R) (column-major), t, p.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * n, 15);
  Eigen::VectorXd b(3 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Isometry3d& P = obs[static_cast<std::size_t>(i)].T_BE;
    const Eigen::Vector3d& ci = c[static_cast<std::size_t>(i)];
    Eigen::Matrix<double, 3, 9> kron;
    for (int col = 0; col < 3; ++col) kron.block<3, 3>(0, 3 * col) = ci(col) * Eigen::Matrix3d::Identity();
    if (setup == Setup::EyeToHand) {
      A.block<3, 9>(3 * i, 0) = kron;
      A.block<3, 3>(3 * i, 9) = Eigen::Matrix3d::Identity();
      A.block<3, 3>(3 * i, 12) = -P.linear();
      b.segment<3>(3 * i) = P.translation();
    } else {
      A.block<3, 9>(3 * i, 0) = P.linear() * kron;
      A.block<3, 3>(3 * i, 9) = P.linear();
      A.block<3, 3>(3 * i, 12) = -Eigen::Matrix3d::Identity();
      b.segment<3>(3 * i) = -P.translation();
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < 15) throw DegenerateData("plain solve: rank-deficient linear start");
  const Eigen::VectorXd x0 = qr.solve(b);
  const Eigen::Matrix3d M = Eigen::Map<const Eigen::Matrix3d>(x0.data());
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  PlainSolution s;
  s.transform.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  s.transform.translation() = x0.segment<3>(9);
  s.sphere_center = x0.segment<3>(12);
  auto cost = [&](const PlainSolution& q) {
    double sum = 0;
    for (int i = 0; i < n; ++i)
      sum += plainResidual(setup, q.transform, q.sphere_center, c[static_cast<std::size_t>(i)],
                           obs[static_cast<std::size_t>(i)].T_BE, nullptr)
                 .squaredNorm();
    return sum;
  };
  double current = cost(s), lambda = 1e-6;
  for (int iter = 0; iter < 100; ++iter) {
    Eigen::Matrix<double, 9, 9> H = Eigen::Matrix<double, 9, 9>::Zero();
    Eigen::Matrix<double, 9, 1> g = Eigen::Matrix<double, 9, 1>::Zero();
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix<double, 3, 9> J;
      const Eigen::Vector3d e = plainResidual(setup, s.transform, s.sphere_center, c[static_cast<std::size_t>(i)],
                                              obs[static_cast<std::size_t>(i)].T_BE, &J);
      H += J.transpose() * J;
      g += J.transpose() * e;
    }
    bool improved = false;
    Eigen::Matrix<double, 9, 1> step = Eigen::Matrix<double, 9, 1>::Zero();
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      Eigen::Matrix<double, 9, 9> Hd = H;
      Hd.diagonal() *= 1.0 + lambda;
      step = -Hd.ldlt().solve(g);
      PlainSolution trial = s;
      const Eigen::Vector3d w = step.head<3>();
      if (w.norm() > 0) trial.transform.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()) * s.transform.linear();
      trial.transform.translation() += step.segment<3>(3);
      trial.sphere_center += step.tail<3>();
      const double c_trial = cost(trial);
      if (c_trial <= current) {
        s = trial;
        current = c_trial;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved || step.norm() < 1e-12) break;
  }
  return s;
}

}  // namespace spherecal::bench
