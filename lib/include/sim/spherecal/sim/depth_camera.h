// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The simulator's 3D sensor: a depth camera (RGB-D, structured light) that sees the
/// sphere as an organised cloud, with range noise growing with range, mixed pixels at the
/// sphere's silhouette, a background plane and clutter. Values and sources: docs/simulator.md,
/// "Depth camera (sensor cloud)".
///
/// Frame C is the camera's optical frame: origin at the projection centre, z the viewing axis
/// (depth, away from the camera), x to the right of the image and y down (the OpenCV / ROS
/// optical convention). Pixel (u, v) looks along ((u + 0.5 - W/2) / f_x, (v + 0.5 - H/2) / f_y, 1)
/// with f = (W/2) / tan(fov_x/2) and (H/2) / tan(fov_y/2). A pixel reports the point of depth z
/// on its ray, or NaN (no return, or depth outside [min_range, max_range]).
///
/// \code
///   spherecal::SimConfig cfg = spherecal::simPreset("depth-camera");
///   spherecal::SimulatedDataset sim = spherecal::simulate(cfg, 42);  // sim.profiles: clouds
/// \endcode
#include <cstdint>

namespace spherecal {

/// The depth camera (mm, degrees). Defaults: a Kinect v1 / structured-light class camera at
/// QVGA resolution.
struct SimDepthCamera {
  int width = 320, height = 240;            ///< pixels
  double fov_x_deg = 58.0, fov_y_deg = 45.0;  ///< full field of view across x and y
  /// Depths (along z) outside [min_range, max_range] are not measured (NaN).
  double min_range = 400.0, max_range = 1500.0;
  /// Range noise: depth z + N(0, sigma), sigma = noise_a + noise_b (z / 1 m)^2 (mm), applied
  /// along the pixel's ray. Khoshelham & Oude Elberink 2012: the disparity's noise gives a
  /// depth sd growing with z^2 (about 40 mm at 5 m: b = 1.6 mm/m^2); a the floor at close range.
  double noise_a = 1.0, noise_b = 1.6;
  /// Mixed (flying) pixels: a pixel whose footprint the sphere's silhouette crosses covers a
  /// fraction w of the sphere; with this probability it reports the depth w z_sphere + (1 - w)
  /// z_behind (labelled SimLabel::Mixed), else the surface that covers most of it.
  double mixed_pixel_prob = 0.5;
  /// Background plane (a table or wall behind the sphere): through the point table_gap mm
  /// behind the sphere's far side along z, its normal the camera's -z turned by table_tilt_deg
  /// about x. Off: nothing behind the sphere.
  bool table = true;
  double table_gap = 150.0, table_tilt_deg = 30.0;
  /// Clutter: clutter_boxes boxes standing on the table (edge lengths uniform in
  /// [box_size_min, box_size_max] mm, turned about the table's normal at random), beside the
  /// sphere (their centres at least R + the box's half diagonal from its axis), ray-cast with
  /// the sphere and the table (nearest surface wins: a box may hide part of the sphere).
  int clutter_boxes = 3;
  double box_size_min = 40.0, box_size_max = 120.0;
  /// Speckle (multipath, interference): each pixel with this probability reports a depth
  /// uniform in [min_range, max_range] on its ray.
  double speckle_prob = 0.002;
  /// The sphere centre's depth is drawn uniformly in [sphere_range_min, sphere_range_max] (mm),
  /// its x and y over spread_fraction of where the whole silhouette stays in the image.
  double sphere_range_min = 550.0, sphere_range_max = 950.0;
};

}  // namespace spherecal
