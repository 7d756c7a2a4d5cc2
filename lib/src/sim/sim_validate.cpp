// SPDX-License-Identifier: BSD-3-Clause
// The validation of a simulator configuration: the line profiler's settings, the depth
// camera's, and what depends on them (presets: sim_config.cpp).
#include <cmath>
#include <string>

#include "sim_internal.h"
#include "spherecal/error.h"

namespace spherecal {
namespace detail {
namespace {

void requirePositive(double value, const char* name) {
  if (!(value > 0) || !std::isfinite(value))
    throw InvalidInput(std::string("simulator config: ") + name + " must be > 0, got " +
                       std::to_string(value));
}

void requireNonNegative(double value, const char* name) {
  if (!(value >= 0) || !std::isfinite(value))
    throw InvalidInput(std::string("simulator config: ") + name + " must be >= 0, got " +
                       std::to_string(value));
}

void requireProbability(double value, const char* name) {
  if (!(value >= 0 && value <= 1))
    throw InvalidInput(std::string("simulator config: ") + name + " must be in [0, 1], got " +
                       std::to_string(value));
}

/// Clutter at most this many times the arc's points (a profile stays a few thousand points).
constexpr double kMaxClutterRatio = 20.0;

/// lo <= hi, both in [min, max] (degrees, or the unit of the field).
void requireRange(double lo, double hi, double min, double max, const char* name) {
  if (!(lo >= min && hi <= max && lo <= hi))
    throw InvalidInput(std::string("simulator config: ") + name + " must satisfy " + std::to_string(min) +
                       " <= min <= max <= " + std::to_string(max) + ", got " + std::to_string(lo) + " / " +
                       std::to_string(hi));
}

/// The line profiler's settings and what depends on them (sphere size, section offsets).
void validateScanner(const SimConfig& c) {
  const SimScanner& s = c.scanner;
  if (s.points < 3) throw InvalidInput("simulator config: scanner.points must be >= 3");
  requirePositive(s.reference_distance, "scanner.reference_distance");
  requirePositive(s.z_half_range, "scanner.z_half_range");
  requirePositive(s.fov_x, "scanner.fov_x");
  requireNonNegative(s.noise_sigma, "scanner.noise_sigma");
  requirePositive(s.noise_cos_floor, "scanner.noise_cos_floor");
  if (s.z_half_range >= s.reference_distance)
    throw InvalidInput("simulator config: scanner.z_half_range must be < reference_distance");
  requirePositive(c.sphere_radius, "sphere_radius");
  requirePositive(c.sphere_radius + c.radius_certificate_error, "true sphere radius");
  if (c.sphere_radius + c.radius_certificate_error >= 2 * s.z_half_range)
    throw InvalidInput("simulator config: the sphere (radius " + std::to_string(c.sphere_radius) +
                       ") does not fit the scanner's Z range (2 x " +
                       std::to_string(s.z_half_range) + ")");
  if (!(c.offset_max_fraction >= 0 && c.offset_max_fraction < 1))
    throw InvalidInput("simulator config: offset_max_fraction must be in [0, 1)");
  if (!(c.offset_min_fraction >= 0 && c.offset_min_fraction <= c.offset_max_fraction))
    throw InvalidInput("simulator config: offset_min_fraction must be in [0, offset_max_fraction], got " +
                       std::to_string(c.offset_min_fraction));
  if (c.robot.gross_errors < 0 || c.robot.gross_errors > c.n_calibrate)
    throw InvalidInput("simulator config: robot.gross_errors must be in [0, n_calibrate]");
  requireNonNegative(s.smooth_noise_sigma, "scanner.smooth_noise_sigma");
  requirePositive(s.smooth_noise_pixels, "scanner.smooth_noise_pixels");
  requireNonNegative(s.correlated_sigma, "scanner.correlated_sigma");
  requireNonNegative(s.noise_profile_spread, "scanner.noise_profile_spread");
  requirePositive(s.correlation_length, "scanner.correlation_length");
  requireNonNegative(s.undulation_amplitude, "scanner.undulation_amplitude");
  requirePositive(s.undulation_wavelength, "scanner.undulation_wavelength");
  requireProbability(s.end_ramp_prob, "scanner.end_ramp_prob");
  requireProbability(s.end_ramp_outward, "scanner.end_ramp_outward");
  requirePositive(s.end_ramp_height, "scanner.end_ramp_height");
  if (!(s.end_ramp_height_p90 >= s.end_ramp_height) || !std::isfinite(s.end_ramp_height_p90))
    throw InvalidInput("simulator config: scanner.end_ramp_height_p90 must be >= end_ramp_height (" +
                       std::to_string(s.end_ramp_height) + "), got " + std::to_string(s.end_ramp_height_p90));
  requireRange(s.end_ramp_deg_min, s.end_ramp_deg_max, 0.0, 90.0, "scanner.end_ramp_deg_min/max");
  requireProbability(s.end_bump_prob, "scanner.end_bump_prob");
  requireProbability(s.end_bump_outward, "scanner.end_bump_outward");
  requireNonNegative(s.end_bump_height, "scanner.end_bump_height");
  requirePositive(s.end_bump_deg, "scanner.end_bump_deg");
  requireProbability(s.depth_clip_prob, "scanner.depth_clip_prob");
  requireRange(s.depth_clip_deg_min, s.depth_clip_deg_max, 0.0, 90.0, "scanner.depth_clip_deg_min/max");
  requireProbability(s.fov_cut_prob, "scanner.fov_cut_prob");
  requireRange(s.fov_cut_deg_min, s.fov_cut_deg_max, 0.0, 90.0, "scanner.fov_cut_deg_min/max");
  requireNonNegative(s.linearity_z, "scanner.linearity_z");
  requireNonNegative(s.linearity_x, "scanner.linearity_x");
  if (!(std::abs(s.bow) < s.reference_distance))
    throw InvalidInput("simulator config: scanner.bow must be finite and below reference_distance in size, got " +
                       std::to_string(s.bow));
  requireProbability(s.clutter_prob, "scanner.clutter_prob");
  requireRange(s.clutter_ratio_min, s.clutter_ratio_max, 0.0, kMaxClutterRatio, "scanner.clutter_ratio_min/max");
}

/// Largest image side, pixels (a cloud stays a few million points at most).
constexpr int kMaxCameraPixels = 4096;
/// Largest field of view, degrees (a pinhole camera's rays stay in front of it).
constexpr double kMaxCameraFovDeg = 150.0;
/// Largest table tilt, degrees (a table seen edge-on is not a surface the camera measures).
constexpr double kMaxTableTiltDeg = 80.0;
/// Most boxes on the table.
constexpr int kMaxBoxes = 50;

/// The depth camera's settings (SimDepthCamera) and the sphere's place in its view.
void validateDepthCamera(const SimConfig& c) {
  const SimDepthCamera& d = c.camera;
  if (d.width < 8 || d.width > kMaxCameraPixels || d.height < 8 || d.height > kMaxCameraPixels)
    throw InvalidInput("simulator config: camera.width and camera.height must be in [8, " +
                       std::to_string(kMaxCameraPixels) + "] pixels, got " + std::to_string(d.width) + " x " +
                       std::to_string(d.height));
  requireRange(d.fov_x_deg, d.fov_x_deg, 1.0, kMaxCameraFovDeg, "camera.fov_x_deg");
  requireRange(d.fov_y_deg, d.fov_y_deg, 1.0, kMaxCameraFovDeg, "camera.fov_y_deg");
  requirePositive(d.min_range, "camera.min_range");
  requirePositive(d.max_range - d.min_range, "camera.max_range - camera.min_range");
  requireNonNegative(d.noise_a, "camera.noise_a");
  requireNonNegative(d.noise_b, "camera.noise_b");
  requireProbability(d.mixed_pixel_prob, "camera.mixed_pixel_prob");
  requireNonNegative(d.table_gap, "camera.table_gap");
  requireRange(d.table_tilt_deg, d.table_tilt_deg, 0.0, kMaxTableTiltDeg, "camera.table_tilt_deg");
  if (d.clutter_boxes < 0 || d.clutter_boxes > kMaxBoxes)
    throw InvalidInput("simulator config: camera.clutter_boxes must be in [0, " + std::to_string(kMaxBoxes) +
                       "], got " + std::to_string(d.clutter_boxes));
  requirePositive(d.box_size_min, "camera.box_size_min");
  requireRange(d.box_size_min, d.box_size_max, d.box_size_min, 1e4, "camera.box_size_min/max");
  requireProbability(d.speckle_prob, "camera.speckle_prob");
  if (c.scanner.height_convention)
    throw InvalidInput("simulator config: a depth camera reports depth (range convention): "
                       "scanner.height_convention must be false");
  requirePositive(c.sphere_radius, "sphere_radius");
  requirePositive(c.sphere_radius + c.radius_certificate_error, "true sphere radius");
  const double r = c.sphere_radius + c.radius_certificate_error;
  // The whole sphere inside the measured depths, and its silhouette inside the image.
  requireRange(d.sphere_range_min, d.sphere_range_max, d.min_range + r, d.max_range - r,
               "camera.sphere_range_min/max (within min_range + R and max_range - R)");
  const double h = 0.5 * rad(std::min(d.fov_x_deg, d.fov_y_deg));
  if (!(d.sphere_range_min * std::tan(h) > r / std::cos(h)))
    throw InvalidInput("simulator config: the sphere (radius " + std::to_string(r) + ") does not fit the camera's "
                       "view at camera.sphere_range_min " + std::to_string(d.sphere_range_min) + " mm");
  if (c.robot.gross_errors < 0 || c.robot.gross_errors > c.n_calibrate)
    throw InvalidInput("simulator config: robot.gross_errors must be in [0, n_calibrate]");
}

}  // namespace

void validateSimConfig(const SimConfig& c) {
  if (!std::isfinite(c.scanner.receiver_y) || !std::isfinite(c.scanner.receiver_z))
    throw InvalidInput("simulator config: scanner.receiver (y, z) must be finite numbers");
  if (c.n_calibrate < 0) throw InvalidInput("simulator config: n_calibrate must be >= 0, got " + std::to_string(c.n_calibrate));
  if (c.n_verify < 0) throw InvalidInput("simulator config: n_verify must be >= 0, got " + std::to_string(c.n_verify));
  if (c.n_calibrate + c.n_verify == 0) throw InvalidInput("simulator config: n_calibrate + n_verify must be > 0 (got 0 + 0)");
  if (c.n_calibrate + c.n_verify > 999)
    throw InvalidInput("simulator config: at most 999 samples (scans/NNN.pcd), got " +
                       std::to_string(c.n_calibrate + c.n_verify));
  if (c.sensor == SensorKind::Cloud) {
    validateDepthCamera(c);
  } else {
    validateScanner(c);
  }
  requireNonNegative(c.robot.position_sigma, "robot.position_sigma");
  requireNonNegative(c.robot.rotation_sigma_deg, "robot.rotation_sigma_deg");
}

}  // namespace detail

}  // namespace spherecal
