// SPDX-License-Identifier: BSD-3-Clause
// The simulator's depth camera (spherecal/sim/depth_camera.h): the range noise model at two
// ranges, the table and the boxes present and kept off the sphere by fitCloud, a cloud of
// only background refused, the dataset's shape and the config's validation.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/profile/cloud_fit.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

constexpr double kDepthCamRadius = 40.0;  // mm, the presets' ball

/// Depth of the ray z * d (d.z = 1) on the sphere, nearest root (NaN when it misses).
double depthCamTrueDepth(const Eigen::Vector3d& d, const Eigen::Vector3d& c, double radius) {
  const double dd = d.squaredNorm(), dc = d.dot(c);
  const double disc = dc * dc - dd * (c.squaredNorm() - radius * radius);
  return disc > 0 ? (dc - std::sqrt(disc)) / dd : NAN;
}

double depthCamSigma(const SimDepthCamera& cam, double z_mm) {
  const double zm = z_mm * 1e-3;
  return cam.noise_a + cam.noise_b * zm * zm;
}

TEST(DepthCamera, RangeNoiseSdFollowsTheModelAtTwoRanges) {
  SimDepthCamera cam;
  cam.width = 640;  // more points on the far sphere: a tighter test
  cam.height = 480;
  cam.table = false;
  cam.mixed_pixel_prob = 0.0;
  cam.speckle_prob = 0.0;
  for (double range : {500.0, 1200.0}) {
    SCOPED_TRACE("range " + std::to_string(range));
    const Eigen::Vector3d c(20.0, -10.0, range);
    const SimProfile p = simulateDepthCloud(cam, c, kDepthCamRadius, 11);
    double sum_sq = 0, model_var = 0;
    int n = 0;
    for (std::size_t k = 0; k < p.cloud->size(); ++k) {
      if (p.labels[k] != SimLabel::Sphere) continue;
      const pcl::PointXYZI& q = p.cloud->points[k];
      const Eigen::Vector3d d(q.x / q.z, q.y / q.z, 1.0);  // the pixel's ray
      const double z_true = depthCamTrueDepth(d, c, kDepthCamRadius);
      ASSERT_TRUE(std::isfinite(z_true));
      sum_sq += (q.z - z_true) * (q.z - z_true);
      model_var += depthCamSigma(cam, z_true) * depthCamSigma(cam, z_true);
      ++n;
    }
    ASSERT_GT(n, 500);
    const double sd = std::sqrt(sum_sq / n), expected = std::sqrt(model_var / n);
    // A Gaussian sample's sd has relative sd 1 / sqrt(2 n): 5 of those.
    EXPECT_NEAR(sd, expected, 5.0 * expected / std::sqrt(2.0 * n)) << n << " points";
  }
}

TEST(DepthCamera, TableAndBoxesAreSeenAndKeptOffTheSphere) {
  const SimDepthCamera cam;  // the presets' camera: table, 3 boxes, mixed pixels, speckle
  CloudFitOptions fit;
  fit.sphere_radius = kDepthCamRadius;
  for (std::uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Eigen::Vector3d c(30.0, -20.0, 700.0);
    const SimProfile p = simulateDepthCloud(cam, c, kDepthCamRadius, seed);
    std::size_t table = 0, clutter = 0, mixed = 0;
    for (SimLabel l : p.labels) table += l == SimLabel::Background, clutter += l == SimLabel::Clutter, mixed += l == SimLabel::Mixed;
    EXPECT_GT(table, p.labels.size() / 2);  // the table fills most of the view
    EXPECT_GT(clutter, 100u);
    EXPECT_GT(mixed, 10u);
    const CloudFitResult r = fitCloud(*p.cloud, fit);
    EXPECT_GE(r.planes, 1);
    for (int i : r.inliers) {
      const SimLabel l = p.labels[static_cast<std::size_t>(i)];
      EXPECT_TRUE(l == SimLabel::Sphere || l == SimLabel::Mixed) << "inlier " << i << " label " << int(l);
    }
    // The centre within 5 sd of the fit's own covariance.
    const Eigen::Vector3d e = r.fit.sphere.center - c;
    for (int k = 0; k < 3; ++k) EXPECT_LT(std::abs(e(k)), 5.0 * std::sqrt(r.fit.covariance(k, k))) << "axis " << k;
  }
}

// Only the table and the speckle: no sphere to find. (Boxes are left out: without the ball,
// fitCloud takes a box's corner, three faces within its band, for a sphere of radius ~1.03 R.)
TEST(DepthCamera, TableAndSpeckleAloneAreRefusedAsNoSphere) {
  SimDepthCamera cam;
  cam.clutter_boxes = 0;
  SimProfile p = simulateDepthCloud(cam, Eigen::Vector3d(0.0, 0.0, 700.0), kDepthCamRadius, 5);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::size_t left = 0;
  for (std::size_t k = 0; k < p.cloud->size(); ++k) {
    if (p.labels[k] == SimLabel::Sphere || p.labels[k] == SimLabel::Mixed) p.cloud->points[k].x = nan;
    left += p.labels[k] == SimLabel::Background || p.labels[k] == SimLabel::Clutter;
  }
  EXPECT_GT(left, p.labels.size() / 2);
  CloudFitOptions fit;
  fit.sphere_radius = kDepthCamRadius;
  EXPECT_THROW(fitCloud(*p.cloud, fit), DegenerateData);
}

TEST(DepthCamera, DepthsOutsideTheRangeAreClipped) {
  SimDepthCamera cam;
  cam.max_range = 1000.0;  // the tilted table reaches ~1170 mm behind a ball at 700 mm
  const SimProfile p = simulateDepthCloud(cam, Eigen::Vector3d(0.0, 0.0, 700.0), kDepthCamRadius, 8);
  std::size_t clipped = 0;
  for (std::size_t k = 0; k < p.cloud->size(); ++k) {
    const pcl::PointXYZI& q = p.cloud->points[k];
    if (!std::isfinite(q.z)) {
      ++clipped;
      EXPECT_EQ(p.labels[k], SimLabel::None);
      continue;
    }
    EXPECT_GE(q.z, cam.min_range);
    EXPECT_LE(q.z, cam.max_range);
  }
  EXPECT_GT(clipped, p.cloud->size() / 10);
  EXPECT_FALSE(p.cloud->is_dense);
}

TEST(DepthCamera, PresetMakesACloudDatasetWithTruth) {
  for (const std::string& name : simCloudPresetNames()) {
    SCOPED_TRACE(name);
    SimConfig cfg = simPreset(name);
    cfg.n_calibrate = 3;
    cfg.n_verify = 1;
    const SimulatedDataset sim = simulate(cfg, 4);
    EXPECT_EQ(sim.dataset.sensor, SensorKind::Cloud);
    ASSERT_EQ(sim.profiles.size(), 4u);
    ASSERT_EQ(sim.truth.samples.size(), 4u);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      EXPECT_EQ(sim.profiles[i]->width, static_cast<std::uint32_t>(cfg.camera.width));
      EXPECT_EQ(sim.profiles[i]->height, static_cast<std::uint32_t>(cfg.camera.height));
      const Eigen::Vector3d& c = sim.truth.samples[i].center_scanner;
      EXPECT_GE(c.z(), cfg.camera.sphere_range_min);
      EXPECT_LE(c.z(), cfg.camera.sphere_range_max);
      EXPECT_EQ(sim.truth.samples[i].side, c.y() < 0 ? Side::Minus : Side::Plus);  // a cloud's side is its centre's
      EXPECT_EQ(sim.truth.samples[i].section_radius, cfg.sphere_radius);           // no section: R
      // The true centre is where the true poses put it: eye-to-hand T_BC c = T_BE p_E.
      const Eigen::Isometry3d& T_BE = sim.truth.samples[i].T_BE_true;
      const Eigen::Vector3d residual = cfg.setup == Setup::EyeToHand
                                           ? Eigen::Vector3d(sim.truth.T_true * c - T_BE * sim.truth.sphere_center)
                                           : Eigen::Vector3d(T_BE * (sim.truth.T_true * c) - sim.truth.sphere_center);
      EXPECT_LT(residual.norm(), 1e-9 * 1e3);  // exact up to rounding of ~1000 mm values
    }
  }
}

TEST(DepthCamera, BadConfigIsRefusedNamingTheField) {
  const std::vector<std::pair<std::string, void (*)(SimConfig&)>> cases = {
      {"camera.width", [](SimConfig& c) { c.camera.width = 0; }},
      {"camera.fov_x_deg", [](SimConfig& c) { c.camera.fov_x_deg = 200; }},
      {"camera.noise_a", [](SimConfig& c) { c.camera.noise_a = -1; }},
      {"camera.mixed_pixel_prob", [](SimConfig& c) { c.camera.mixed_pixel_prob = 1.5; }},
      {"camera.sphere_range_min/max", [](SimConfig& c) { c.camera.sphere_range_max = 1490; }},
      {"camera.clutter_boxes", [](SimConfig& c) { c.camera.clutter_boxes = -1; }},
  };
  for (const auto& [field, spoil] : cases) {
    SCOPED_TRACE(field);
    SimConfig cfg = simPreset("depth-camera");
    spoil(cfg);
    try {
      simulate(cfg, 1);
      ADD_FAILURE() << "accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace spherecal
