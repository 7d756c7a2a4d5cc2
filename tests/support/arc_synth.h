// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Synthetic laser profiles of a sphere section with known truth, for the fit tests
/// and benches: Gaussian noise and the contaminations of real profiles (Liu 2021 fig. 4):
/// outlier clusters at the arc ends, a specular spike band at the apex, random gross
/// spikes, a smooth one-sided ramp over the last degrees of one end, range clipping at one
/// end, and background points (a plane behind the sphere, beside it).
///
/// The lit arc is the part of the circle facing the sensor at the origin, whichever sign z
/// has: the apex direction is from the centre towards (0, 0).
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace spherecal::test {

struct ArcSpec {
  double cx = 4.0, cz = 120.0, r = 12.0;  ///< true section circle, mm
  double half_angle_deg = 75.0;           ///< lit arc: apex +- this
  int n = 800;                            ///< points on the arc (before background)
  double noise = 0.01;                    ///< Gaussian radial noise std, mm
  // Contaminations (all off by default).
  double end_cluster_fraction = 0;    ///< of n, split over both ends, in the last 4 degrees
  double end_cluster_offset = 0.15;   ///< radial offset of those clusters, mm (+ outward)
  double apex_band_deg = 0;           ///< specular spike band half-width around the apex
  double apex_spike_fraction = 0.5;   ///< fraction of the band's points spiking
  double apex_spike_height = 0.3;     ///< mm, towards the sensor (inward), times U(0.3, 1)
  double spike_fraction = 0;          ///< random gross spikes, fraction of n
  double spike_amplitude = 1.0;       ///< mm, +-U(0.2, 1) times this
  double ramp_deg = 0;                ///< one-sided smooth ramp over the last degrees ...
  double ramp_amplitude = 0.1;        ///< ... reaching this radial offset (mm, outward) at the end
  int ramp_end = +1;                  ///< which end: +1 the larger angle, -1 the smaller
  double clip_deg = 0;                ///< range clipping over the last degrees of end -ramp_end
  double background_fraction = 0;     ///< fraction of the final cloud that is background
  bool shuffle = false;               ///< random point order (else along the arc)
};

struct Arc {
  std::vector<Eigen::Vector2d> points;
  std::vector<char> clean;  ///< 1: on the circle with pure Gaussian noise
  Circle truth;
  double apex_angle = 0;  ///< radians, direction centre -> sensor
};

inline Arc makeArc(const ArcSpec& s, std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Arc arc;
  arc.truth = Circle{s.cx, s.cz, s.r};
  arc.apex_angle = std::atan2(-s.cz, -s.cx);
  const double deg = M_PI / 180.0;
  const double h = s.half_angle_deg * deg;
  const int n = s.n;
  const int n_cluster = static_cast<int>(std::lround(s.end_cluster_fraction * n));
  for (int i = 0; i < n; ++i) {
    const double t = n > 1 ? -h + 2.0 * h * i / (n - 1) : 0.0;  // angle from the apex
    const double theta = arc.apex_angle + t;
    double radial = s.noise * gauss(rng);
    bool clean = true;
    const double from_end = h - std::abs(t);  // radians from the nearer end
    const int end = t > 0 ? +1 : -1;
    if (s.ramp_deg > 0 && end == s.ramp_end && from_end < s.ramp_deg * deg) {
      const double u = 1.0 - from_end / (s.ramp_deg * deg);
      radial += s.ramp_amplitude * u * u;  // smooth (zero slope where it starts)
      clean = false;
    }
    // End clusters: the outermost points of each end.
    const int idx_from_end = end > 0 ? n - 1 - i : i;
    if (idx_from_end < n_cluster / 2 + (end > 0 ? n_cluster % 2 : 0)) {
      radial = s.end_cluster_offset + 0.3 * s.end_cluster_offset * uni(rng);
      clean = false;
    }
    if (s.apex_band_deg > 0 && std::abs(t) < s.apex_band_deg * deg &&
        uni(rng) < s.apex_spike_fraction) {
      radial = -s.apex_spike_height * (0.3 + 0.7 * uni(rng));
      clean = false;
    }
    Eigen::Vector2d p(s.cx + (s.r + radial) * std::cos(theta), s.cz + (s.r + radial) * std::sin(theta));
    if (s.clip_deg > 0 && end == -s.ramp_end && from_end < s.clip_deg * deg) {
      // Range clipping: beyond the clip depth the scanner reports the clip depth.
      const double tc = end * (h - s.clip_deg * deg);
      const double clip_range = std::hypot(s.cx + s.r * std::cos(arc.apex_angle + tc),
                                           s.cz + s.r * std::sin(arc.apex_angle + tc));
      const double range = p.norm();
      if (range > clip_range) {
        p *= clip_range / range;
        clean = false;
      }
    }
    arc.points.push_back(p);
    arc.clean.push_back(clean ? 1 : 0);
  }
  if (s.spike_fraction > 0) {
    const int k = static_cast<int>(std::lround(s.spike_fraction * n));
    std::uniform_int_distribution<int> pick(0, n - 1);
    for (int j = 0; j < k; ++j) {
      const int i = pick(rng);
      const Eigen::Vector2d dir = (arc.points[i] - Eigen::Vector2d(s.cx, s.cz)).normalized();
      const double a = s.spike_amplitude * (0.2 + 0.8 * uni(rng)) * (uni(rng) < 0.5 ? -1 : 1);
      arc.points[i] += a * dir;
      arc.clean[i] = 0;
    }
  }
  if (s.background_fraction > 0) {
    // A plane behind the sphere (farther from the sensor), seen beside the sphere.
    const int nb = static_cast<int>(std::lround(s.background_fraction / (1 - s.background_fraction) * n));
    const Eigen::Vector2d c(s.cx, s.cz);
    const Eigen::Vector2d away = c.normalized();  // from the sensor through the centre
    const Eigen::Vector2d along(-away.y(), away.x());
    const double depth = s.r + 0.5 * s.r;
    for (int j = 0; j < nb; ++j) {
      double u = (uni(rng) * 2.0 - 1.0) * 3.0 * s.r;
      if (std::abs(u) < 1.05 * s.r) u = (u < 0 ? -1 : 1) * (1.05 * s.r + (3.0 * s.r - 1.05 * s.r) * uni(rng));
      arc.points.push_back(c + depth * away + u * along + s.noise * gauss(rng) * away);
      arc.clean.push_back(0);
    }
  }
  if (s.shuffle) {
    std::vector<std::size_t> order(arc.points.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    Arc out = arc;
    for (std::size_t i = 0; i < order.size(); ++i) {
      out.points[i] = arc.points[order[i]];
      out.clean[i] = arc.clean[order[i]];
    }
    return out;
  }
  return arc;
}

/// The arc's clean points only.
inline std::vector<Eigen::Vector2d> cleanPoints(const Arc& a) {
  std::vector<Eigen::Vector2d> out;
  for (std::size_t i = 0; i < a.points.size(); ++i)
    if (a.clean[i]) out.push_back(a.points[i]);
  return out;
}

/// Predicted covariance of (x, z, r) for points on `c` with radial noise sigma:
/// sigma^2 (J^T J)^-1, J_i = d(|p_i - c| - r)/d(x, z, r) at the truth.
inline Eigen::Matrix3d predictedCovariance(const std::vector<Eigen::Vector2d>& pts, const Circle& c,
                                           double sigma) {
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector2d& p : pts) {
    const Eigen::Vector2d u = (p - Eigen::Vector2d(c.x, c.z)).normalized();
    const Eigen::Vector3d J(-u.x(), -u.y(), -1.0);
    JtJ += J * J.transpose();
  }
  return sigma * sigma * JtJ.inverse();
}

/// The arc as a laser profile in the scanner frame (y = 0).
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr toCloud(const Arc& a) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  for (const Eigen::Vector2d& p : a.points) {
    PointT q;
    q.x = static_cast<float>(p.x());
    q.y = 0.0f;
    q.z = static_cast<float>(p.y());
    cloud->push_back(q);
  }
  return cloud;
}

}  // namespace spherecal::test
