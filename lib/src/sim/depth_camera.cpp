// SPDX-License-Identifier: BSD-3-Clause
// The depth camera (spherecal/sim/depth_camera.h): a pinhole grid of rays cast against the
// sphere, a background plane and boxes; range noise, mixed pixels, speckle, range clipping.
// Values and sources: docs/simulator.md, "Depth camera (sensor cloud)".
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "sim_internal.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/pcd_writer.h"

namespace spherecal {
namespace {

using Rng = std::mt19937_64;

// Each effect its own stream (xor'ed into the cloud's seed): switching one off moves no
// other draw, so a test can compare a cloud with its twin pixel by pixel.
constexpr std::uint64_t kRangeNoiseStream = 0x7a3f9c2e51b8d046ULL;
constexpr std::uint64_t kMixedStream = 0x3c6ef372fe94f82bULL;
constexpr std::uint64_t kBoxStream = 0xa54ff53a5f1d36f1ULL;
constexpr std::uint64_t kSpeckleStream = 0x510e527fade682d1ULL;

/// Half-gap between a box and the sphere, mm: boxes stand beside the sphere, not touching it.
constexpr double kBoxClearance = 10.0;
/// How far beyond that clearance a box may stand, mm (on the table, around the sphere).
constexpr double kBoxSpread = 250.0;

using detail::uniform;

struct Box {
  Eigen::Matrix3d axes;    ///< columns: the box's axes in C
  Eigen::Vector3d centre;  ///< in C
  Eigen::Vector3d half;    ///< half edge lengths along the axes
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Depth of the ray z * d (d.z = 1) entering the box, or +inf (slab test in the box's frame).
double boxDepth(const Box& box, const Eigen::Vector3d& d) {
  const Eigen::Vector3d o = box.axes.transpose() * (-box.centre), r = box.axes.transpose() * d;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(r(k)) < 1e-15) {
      if (std::abs(o(k)) > box.half(k)) return std::numeric_limits<double>::infinity();
      continue;
    }
    double a = (-box.half(k) - o(k)) / r(k), b = (box.half(k) - o(k)) / r(k);
    if (a > b) std::swap(a, b);
    lo = std::max(lo, a);
    hi = std::min(hi, b);
  }
  return lo <= hi && lo > 0 ? lo : std::numeric_limits<double>::infinity();
}

/// The table (SimDepthCamera::table): its normal (toward the camera) and a point on it.
struct Plane {
  Eigen::Vector3d normal, point;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

Plane tablePlane(const SimDepthCamera& cam, const Eigen::Vector3d& c, double radius) {
  Plane p;
  p.normal = Eigen::AngleAxisd(detail::rad(cam.table_tilt_deg), Eigen::Vector3d::UnitX()) * Eigen::Vector3d(0, 0, -1);
  p.point = Eigen::Vector3d(c.x(), c.y(), c.z() + radius + cam.table_gap);
  return p;
}

/// Boxes standing on the table beside the sphere (SimDepthCamera::clutter_boxes).
std::vector<Box, Eigen::aligned_allocator<Box>> drawBoxes(const SimDepthCamera& cam, const Plane& table,
                                                         const Eigen::Vector3d& c, double radius,
                                                         std::uint64_t seed) {
  std::vector<Box, Eigen::aligned_allocator<Box>> boxes;
  if (!cam.table) return boxes;
  Rng rng(seed ^ kBoxStream);
  const Eigen::Vector3d n = table.normal, u = Eigen::Vector3d::UnitX(), v = n.cross(u);
  const Eigen::Vector3d foot = c - (n.dot(c - table.point)) * n;  // the table under the sphere
  for (int i = 0; i < cam.clutter_boxes; ++i) {
    Box b;
    for (int k = 0; k < 3; ++k) b.half(k) = 0.5 * uniform(rng, cam.box_size_min, cam.box_size_max);
    const double yaw = uniform(rng, 0.0, 2.0 * kPi), where = uniform(rng, 0.0, 2.0 * kPi);
    const Eigen::Vector3d a1 = std::cos(yaw) * u + std::sin(yaw) * v, a2 = n.cross(a1);
    b.axes.col(0) = a1;
    b.axes.col(1) = a2;
    b.axes.col(2) = n;
    const double r0 = radius + std::hypot(b.half(0), b.half(1)) + kBoxClearance;
    const double r = uniform(rng, r0, r0 + kBoxSpread);
    b.centre = foot + r * (std::cos(where) * u + std::sin(where) * v) + b.half(2) * n;
    boxes.push_back(b);
  }
  return boxes;
}

}  // namespace

namespace detail {

Eigen::Vector3d sampleCameraCentre(const SimDepthCamera& cam, double radius, double spread, Rng& rng) {
  const double hx = 0.5 * rad(cam.fov_x_deg), hy = 0.5 * rad(cam.fov_y_deg);
  const double z = uniform(rng, cam.sphere_range_min, cam.sphere_range_max + 1e-12);
  // The silhouette's cone (half-angle asin(R / |c|)) inside the image: |x| <= z tan h - R / cos h.
  const double x_half = std::max(0.0, z * std::tan(hx) - radius / std::cos(hx)) * spread;
  const double y_half = std::max(0.0, z * std::tan(hy) - radius / std::cos(hy)) * spread;
  const double x = uniform(rng, -x_half, x_half + 1e-12);
  const double y = uniform(rng, -y_half, y_half + 1e-12);
  return {x, y, z};
}

void writeDepthCloud(const pcl::PointCloud<pcl::PointXYZI>& cloud, const std::filesystem::path& path,
                     PcdEncoding encoding, double to_file) {
  pcl::PointCloud<pcl::PointXYZ> xyz;
  xyz.points.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    xyz.points[i].x = static_cast<float>(cloud.points[i].x * to_file);
    xyz.points[i].y = static_cast<float>(cloud.points[i].y * to_file);
    xyz.points[i].z = static_cast<float>(cloud.points[i].z * to_file);
  }
  xyz.width = cloud.width;
  xyz.height = cloud.height;
  xyz.is_dense = cloud.is_dense;
  writePcd(xyz, path, encoding);
}

}  // namespace detail

SimProfile simulateDepthCloud(const SimDepthCamera& cam, const Eigen::Vector3d& c, double radius,
                              std::uint64_t seed) {
  Rng noise_rng(seed ^ kRangeNoiseStream), mixed_rng(seed ^ kMixedStream), speckle_rng(seed ^ kSpeckleStream);
  const double inf = std::numeric_limits<double>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const double fx = 0.5 * cam.width / std::tan(0.5 * detail::rad(cam.fov_x_deg));
  const double fy = 0.5 * cam.height / std::tan(0.5 * detail::rad(cam.fov_y_deg));
  const double f = std::sqrt(fx * fy);
  const double alpha = std::asin(std::min(1.0, radius / c.norm()));  // the silhouette's half-angle
  const Eigen::Vector3d c_dir = c.normalized();
  const Plane table = tablePlane(cam, c, radius);
  const auto boxes = drawBoxes(cam, table, c, radius, seed);

  SimProfile out;
  out.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  pcl::PointCloud<pcl::PointXYZI>& cloud = *out.cloud;
  cloud.width = static_cast<std::uint32_t>(cam.width);
  cloud.height = static_cast<std::uint32_t>(cam.height);
  cloud.is_dense = false;
  cloud.points.resize(static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height));
  out.labels.assign(cloud.points.size(), SimLabel::None);
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(cam.width) + static_cast<std::size_t>(u);
      const Eigen::Vector3d d((u + 0.5 - 0.5 * cam.width) / fx, (v + 0.5 - 0.5 * cam.height) / fy, 1.0);
      // The sphere: |z d - c| = R, nearest root (z is the depth since d.z = 1).
      const double dd = d.squaredNorm(), dc = d.dot(c);
      const double disc = dc * dc - dd * (c.squaredNorm() - radius * radius);
      const double z_sphere = disc > 0 ? (dc - std::sqrt(disc)) / dd : inf;
      // What lies behind: the table and the boxes, the nearest.
      double z_behind = inf;
      SimLabel behind = SimLabel::None;
      if (cam.table) {
        const double nd = table.normal.dot(d);
        if (nd < 0) {
          z_behind = table.normal.dot(table.point) / nd;
          behind = SimLabel::Background;
        }
      }
      for (const Box& b : boxes) {
        const double z = boxDepth(b, d);
        if (z < z_behind) z_behind = z, behind = SimLabel::Clutter;
      }
      double z = inf;
      SimLabel label = SimLabel::None;
      if (z_sphere < z_behind) {
        z = z_sphere, label = SimLabel::Sphere;
      } else if (z_behind < inf) {
        z = z_behind, label = behind;
      }
      // Mixed pixel: the footprint (angular size 1 / (f |d|^2)) straddles the silhouette; w is
      // the share on the sphere, linear in the ray's angular distance from the silhouette.
      const double theta = std::acos(std::clamp(d.dot(c_dir) / std::sqrt(dd), -1.0, 1.0));
      const double w = std::clamp(0.5 + (alpha - theta) * f * dd, 0.0, 1.0);
      const double bernoulli = std::uniform_real_distribution<double>(0.0, 1.0)(mixed_rng);
      if (w > 0 && w < 1 && z_behind < inf && bernoulli < cam.mixed_pixel_prob) {
        // The sphere's depth at the silhouette: its hit, or where the ray passes it closest.
        const double z_fg = z_sphere < inf ? z_sphere : dc / dd;
        if (z_fg < z_behind) z = w * z_fg + (1 - w) * z_behind, label = SimLabel::Mixed;
      }
      // Every pixel draws its noise and speckle numbers, hit or not: one effect's switch
      // moves no draw of another.
      const double gauss = std::normal_distribution<double>(0.0, 1.0)(noise_rng);
      if (std::uniform_real_distribution<double>(0.0, 1.0)(speckle_rng) < cam.speckle_prob) {
        z = uniform(speckle_rng, cam.min_range, cam.max_range), label = SimLabel::Clutter;
      } else if (z < inf) {
        const double zm = z * 1e-3;  // metres, for noise_b (mm / m^2)
        z += (cam.noise_a + cam.noise_b * zm * zm) * gauss;
      }
      pcl::PointXYZI& p = cloud.points[k];
      p.intensity = 0.0f;
      if (!(z >= cam.min_range && z <= cam.max_range)) {
        p.x = p.y = p.z = nan;
        continue;
      }
      p.x = static_cast<float>(z * d.x());
      p.y = static_cast<float>(z * d.y());
      p.z = static_cast<float>(z);
      out.labels[k] = label;
    }
  }
  return out;
}

}  // namespace spherecal
