// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the sim room: what the simulator's files share (simulator.cpp: poses, profiles,
// datasets; sim_config.cpp: presets and their validation).
#include <optional>
#include <random>
#include <string>

#include "spherecal/sim/simulator.h"

namespace spherecal::detail {

/// Degrees to radians (defined in simulator.cpp).
double rad(double deg);

/// Throws InvalidInput naming the first setting of `c` out of its range.
void validateSimConfig(const SimConfig& c);

/// A depth-camera preset's config (simCloudPresetNames), or nothing for another name.
std::optional<SimConfig> depthCameraPreset(const std::string& name);

/// A sphere centre (frame C) for the depth camera: depth uniform in [sphere_range_min,
/// sphere_range_max], x and y over `spread` of where the whole silhouette stays in the image.
Eigen::Vector3d sampleCameraCentre(const SimDepthCamera& camera, double radius, double spread,
                                   std::mt19937_64& rng);

/// A depth-camera cloud written as x y z (lengths x to_file) through the PCD writer.
void writeDepthCloud(const pcl::PointCloud<pcl::PointXYZI>& cloud, const std::filesystem::path& path,
                     PcdEncoding encoding, double to_file);

/// A uniform draw in [lo, hi) (the simulator's and the depth camera's).
inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace spherecal::detail
