// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the sim room: what the simulator's files share (sim_poses.cpp: poses;
// line_scanner.cpp and line_scanner_effects.cpp: the line profiler's profiles, with
// line_scanner_internal.h; depth_camera.cpp: the depth camera's clouds; simulator.cpp: the
// dataset; sim_config.cpp: presets; sim_validate.cpp: their validation).
#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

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

/// A normal draw of sd `sigma` (nothing drawn for sigma <= 0).
inline double gauss(std::mt19937_64& rng, double sigma) {
  return sigma > 0 ? std::normal_distribution<double>(0.0, sigma)(rng) : 0.0;
}

/// True with probability p (nothing drawn for p <= 0).
inline bool chance(std::mt19937_64& rng, double p) { return p > 0 && uniform(rng, 0.0, 1.0) < p; }

/// tan of the half fan angle: the X field of view is quoted at the reference distance.
inline double tanHalfFan(const SimScanner& s) { return 0.5 * s.fov_x / s.reference_distance; }

// --- Poses (sim_poses.cpp) ---

/// A random unit vector (isotropic).
Eigen::Vector3d randomUnit(std::mt19937_64& rng);

/// `pose` moved by N(0, pos_sigma) per axis and turned by N(0, rot_sigma_rad) per axis.
Eigen::Isometry3d perturb(const Eigen::Isometry3d& pose, double pos_sigma, double rot_sigma_rad,
                          std::mt19937_64& rng);

/// The physical sphere centre in S for a TRUE flange pose (eye-to-hand) or the scanner pose
/// (eye-in-hand), plus the TRUE pose. Shared by simulate() and simulateFreshPoses().
struct PoseDraw {
  Eigen::Isometry3d T_BE_true;
  Eigen::Vector3d center_s;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The nominal orientation of the moving frame (flange for eye-to-hand, scanner for
/// eye-in-hand) before roll and tilt.
Eigen::Matrix3d nominalRotation(const SimConfig& cfg);

/// A pose with the sphere centre drawn where the sensor sees it whole: the line profiler's
/// measuring range at offset |y| = y_s, or the depth camera's field of view.
PoseDraw drawPose(const SimConfig& cfg, double radius, double y_s, std::mt19937_64& rng);

/// Offsets |y| / R: stratified over [min, max], the first `near_equator` within
/// [min, min + 0.1] (capped at max), shuffled. With min = 0 (every older preset) the draws
/// are those of the [0, max] version bit for bit.
std::vector<double> drawOffsets(const SimConfig& cfg, int n, std::mt19937_64& rng);

// --- The line profiler (line_scanner.cpp, line_scanner_effects.cpp) ---

/// The head's linearity field: a combination of the 2-D Legendre terms of degree 2 and 3 in
/// (u, v) in [-1, 1]^2 (SimScanner::linearity_z), for z and for x, each scaled to a largest
/// |value| of 1 over the field.
struct HeadShape {
  static constexpr int kTerms = 7;
  std::array<double, kTerms> z{}, x{};

  static std::array<double, kTerms> terms(double u, double v) {
    const double p2u = 0.5 * (3 * u * u - 1), p2v = 0.5 * (3 * v * v - 1);
    const double p3u = 0.5 * (5 * u * u * u - 3 * u), p3v = 0.5 * (5 * v * v * v - 3 * v);
    return {p2u, p2v, u * v, p3u, p3v, p2u * v, u * p2v};
  }
  static double eval(const std::array<double, kTerms>& a, double u, double v) {
    const std::array<double, kTerms> t = terms(u, v);
    double sum = 0;
    for (int i = 0; i < kTerms; ++i) sum += a[i] * t[i];
    return sum;
  }
};

/// The head of a scanner with linearity errors (all zero without: nothing drawn).
HeadShape drawHead(const SimScanner& s, std::uint64_t seed);

/// One line profile of the sphere at `center_c` (frame C) seen by a scanner with `head`.
SimProfile simulateProfileOfHead(const SimScanner& s, const HeadShape& head, const Eigen::Vector3d& center_c,
                                 double radius, std::uint64_t seed);

}  // namespace spherecal::detail
