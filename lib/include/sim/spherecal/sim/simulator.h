// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Simulator of the whole acquisition with ground truth (robot, sphere, line scanner).
///
/// Every assumption and its source is listed in docs/simulator.md. Two scanner frames are
/// used: S, the physical frame (emitter at the origin, laser fan in y = 0, z = range, growing
/// away from the sensor), and C, the reported frame of formats.md (equal to S for the range
/// convention; for the height convention, x_C = x_S, y_C = -y_S, z_C = z_ref - z_S, i.e. z
/// grows toward the sensor and is 0 at the reference distance, as Keyence profilers report).
///
/// Robot poses: the TRUE pose places the sphere (or the scanner) physically; the REPORTED pose
/// (written to poses.csv, in SimulatedDataset::dataset) is the true one perturbed by the
/// robot's repeatability noise and, for the samples flagged gross_pose_error, a gross error.
///
/// \code
///   spherecal::SimConfig cfg = spherecal::simPreset("paper");
///   spherecal::SimulatedDataset sim = spherecal::simulate(cfg, 42);
///   spherecal::writeSimulatedDataset(sim, "out", spherecal::PoseConvention::Quaternion,
///                                    spherecal::PcdEncoding::Binary);
/// \endcode
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/sim/depth_camera.h"

namespace spherecal {

/// The line profiler (frame S, mm, degrees). Defaults: a Keyence LJ-V7080-class head.
struct SimScanner {
  int points = 800;                  ///< points per profile (pixels along the line)
  double reference_distance = 80.0;  ///< z_ref: range at which the X field of view is quoted
  double z_half_range = 20.0;        ///< measured ranges are z_ref +- this; others are NaN
  double fov_x = 32.0;               ///< X field of view at z_ref (the fan widens with range)
  /// Receiver (camera) position (0, receiver_y, receiver_z) in S: triangulation baseline
  /// across the laser plane. A point is seen only if its surface faces the emitter and the
  /// receiver.
  double receiver_y = 30.0, receiver_z = 0.0;
  bool height_convention = false;    ///< reported z toward the sensor (Keyence) vs range

  /// Gaussian range noise along the ray: sigma = noise_sigma / max(cos(i), noise_cos_floor)^p,
  /// i = incidence angle between the laser ray and the surface normal.
  double noise_sigma = 0.006, noise_incidence_power = 1.0, noise_cos_floor = 0.1;
  /// Dropouts (NaN kept in the cloud): everywhere, and more where cos(i) < dropout_end_cos.
  double dropout_prob = 0.01, dropout_end_prob = 0.25, dropout_end_cos = 0.25;
  /// Outlier clusters at both arc ends: the last `end_cluster_points` valid points of an end
  /// are shifted along the ray by a per-cluster amplitude in [0.3, 1] x end_cluster_amplitude
  /// (random sign), both scaled by R / r (smaller sections have worse ends, Liu 2021 Fig. 4).
  int end_cluster_points = 15;
  double end_cluster_amplitude = 0.5, end_cluster_prob = 1.0;
  /// Specular spike band near the apex (|arc angle| < spike_band_deg): each point is a spike
  /// with probability spike_prob, of size up to spike_amplitude, largest at the apex.
  double spike_band_deg = 8.0, spike_prob = 0.3, spike_amplitude = 0.4;
  /// One-sided smooth systematic ramp over the last ramp_deg of the arc's end ramp_end
  /// (+1: +x end, -1: -x end): range offset ramp_amplitude * t^2, t = 0..1 toward the end.
  double ramp_deg = 25.0, ramp_amplitude = 0.02;
  int ramp_end = +1;
  /// Background: a fixture plate perpendicular to the view axis, background_gap behind the
  /// sphere's back, |x - x_c| < background_half_width; seen where the rays miss the sphere.
  bool background = false;
  double background_gap = 6.0, background_half_width = 24.0;

  /// \name Real-scan noise, fitted from labelled real profiles
  /// (bench/results/simulator_noise.md; values and sources in docs/simulator.md). All off by
  /// default: the presets above keep their output bit for bit. These draw from their own
  /// random stream (seeded from the profile seed), so switching one on does not move any
  /// other draw. Offsets are section-radial (normal to the profile's circle in the laser
  /// plane, + away from its centre: what a circle fit's residual shows), applied along the ray
  /// as offset / max(cos i_p, noise_cos_floor), i_p the in-plane incidence angle.
  ///@{
  /// Short-range correlated residual: white Gaussian per pixel smoothed by a Gaussian kernel
  /// of smooth_noise_pixels (sd, pixels; the sub-pixel peak detection spreads over
  /// neighbouring columns), scaled to sd smooth_noise_sigma mm. Neighbour correlation
  /// exp(-1 / (4 smooth_noise_pixels^2)).
  double smooth_noise_sigma = 0.0, smooth_noise_pixels = 0.8;
  /// Correlated residual along the arc: a stationary Ornstein-Uhlenbeck process (Gaussian
  /// process with kernel sigma^2 exp(-|du| / length)) of arc length u, sd correlated_sigma mm.
  double correlated_sigma = 0.0, correlation_length = 0.3;
  /// Both correlated parts (smooth_noise_sigma, correlated_sigma) are scaled per profile by
  /// exp(N(0, noise_profile_spread)): the noise level varies between captures.
  double noise_profile_spread = 0.0;
  /// Undulation: a sinusoid of arc length, amplitude uniform in [0.5, 1.5] x
  /// undulation_amplitude, wavelength uniform in [0.7, 1.3] x undulation_wavelength, random
  /// phase, per profile.
  double undulation_amplitude = 0.0, undulation_wavelength = 4.0;
  /// End ramps: with probability end_ramp_prob per arc end, a radial offset h (1 - s/L)^2
  /// over the last L degrees (s: angle from the end of the lit arc); |h| log-normal with
  /// median end_ramp_height and 90th percentile end_ramp_height_p90, outward with probability
  /// end_ramp_outward; L uniform in [end_ramp_deg_min, end_ramp_deg_max].
  double end_ramp_prob = 0.0, end_ramp_height = 0.01, end_ramp_height_p90 = 0.03;
  double end_ramp_outward = 0.5, end_ramp_deg_min = 5.0, end_ramp_deg_max = 20.0;
  /// End bumps: with probability end_bump_prob per end, the outermost points (end_bump_deg
  /// degrees, uniform in [0.5, 1.5] x) are offset radially by end_bump_height x uniform
  /// [0.5, 1.5], outward with probability end_bump_outward. Labelled SimLabel::EndBump.
  double end_bump_prob = 0.0, end_bump_deg = 3.0, end_bump_height = 0.05, end_bump_outward = 0.5;
  /// Depth-range clipping: with probability depth_clip_prob per profile, every point farther
  /// from the sensor than the arc's depth at arc angle phi_clip is lost (NaN), phi_clip uniform
  /// in [depth_clip_deg_min, depth_clip_deg_max]: as if the sphere stood at the far end of the
  /// measuring range.
  double depth_clip_prob = 0.0, depth_clip_deg_min = 40.0, depth_clip_deg_max = 70.0;
  /// Field-of-view cut: with probability fov_cut_prob per profile, one side (random) of the arc
  /// beyond arc angle phi_cut (uniform in [fov_cut_deg_min, fov_cut_deg_max]) is lost: the FOV
  /// edge crosses the arc.
  double fov_cut_prob = 0.0, fov_cut_deg_min = 20.0, fov_cut_deg_max = 70.0;
  ///@}

  /// \name Head systematic errors and clutter (docs/simulator.md). All off by
  /// default, so every older preset keeps its output bit for bit; each draws from its own
  /// random stream, so switching one on moves no other draw.
  ///@{
  /// Linearity: a smooth error of the reported z (range or height) and x over the field of
  /// view, fixed for the head (simulate(): one head per dataset, drawn from the dataset seed;
  /// simulateLabelledProfile alone: from its seed). Shape: a random combination of the 2-D
  /// Legendre terms of degree 2 and 3 in u = x / (z tan half-fan) and v = (z - z_ref) /
  /// z_half_range (a linearity figure is the deviation from the best straight line, so no
  /// constant or linear term), scaled so that its largest |value| over the field is
  /// linearity_z (linearity_x) mm.
  double linearity_z = 0.0, linearity_x = 0.0;
  /// Laser-line bow: the lit sheet is not a plane. A ray at fan angle a leaves the emitter
  /// toward (tan a, bow / z_ref (tan a / tan half-fan)^2, 1): on a plane at z_ref the line
  /// lies bow mm (signed, along y of S) out of y = 0 at the field's edges, 0 in the middle.
  /// The head reports the hit's (x, z) as if it lay in y = 0.
  double bow = 0.0;
  /// Clutter (ambient light, multipath): with probability clutter_prob per profile, extra
  /// points spread uniformly over the field of view (|x| <= z tan half-fan, z within the
  /// measuring range), as many as uniform [clutter_ratio_min, clutter_ratio_max] x the arc's
  /// points. They are added to the profile's pixels (labelled SimLabel::Clutter), all in fan
  /// angle order: such a profile has more than `points` points.
  double clutter_prob = 0.0, clutter_ratio_min = 1.0, clutter_ratio_max = 2.0;
  ///@}
};

/// What a simulated profile point is (SimulatedDataset::labels, one per pixel).
enum class SimLabel : std::uint8_t {
  None = 0,        ///< no point (NaN): no hit, dropout, clipped or cut
  Sphere = 1,      ///< the sphere's surface with the noise model (correlated, ramps, ...)
  Spike = 2,       ///< a specular spike near the apex
  EndCluster = 3,  ///< an end outlier cluster (end_cluster_*)
  EndBump = 4,     ///< an end bump (end_bump_*)
  Background = 5,  ///< the fixture plate
  Clutter = 6,     ///< a scattered point (clutter_*): ambient light, multipath; a depth
                   ///< camera's box or speckle
  Mixed = 7,       ///< a depth camera's mixed pixel at the sphere's silhouette
};

/// The robot (mm, degrees). Defaults from a 0.05 mm repeatability class robot.
struct SimRobot {
  /// Repeatability: reported = true * exp(noise); per-axis sigmas of the flange pose.
  double position_sigma = 0.02, rotation_sigma_deg = 0.003;
  /// Orientation spread: uniform +-spread about each axis of the nominal orientation, plus
  /// uniform +-roll_spread_deg about the view axis.
  double orientation_spread_deg = 25.0, roll_spread_deg = 60.0;
  /// Smooth pose-dependent position error of the reported pose (the robot's uncalibrated
  /// kinematics; Liu 2021 gives "linearity 0.096 mm"): dp = systematic_mm * (M w + w^T Q w / 2),
  /// w = orientation offset from the nominal / 0.5 rad, M and Q random per seed (unit scale).
  double systematic_mm = 0.0;
  /// Gross pose errors on `gross_errors` randomly chosen calibrate samples.
  int gross_errors = 0;
  double gross_position_mm = 4.0, gross_rotation_deg = 1.0;
};

/// Every knob of the simulation, in mm / degrees. Presets fill it; see simPreset().
struct SimConfig {
  std::string preset = "paper";
  Setup setup = Setup::EyeToHand;
  int n_calibrate = 20, n_verify = 10;

  /// What measures the sphere: the line profiler `scanner`, or (SensorKind::Cloud) the depth
  /// camera `camera`, whose clouds make a `sensor: cloud` dataset (depth_camera.h).
  SensorKind sensor = SensorKind::Profile;
  SimScanner scanner;
  SimDepthCamera camera;
  SimRobot robot;
  double sphere_radius = 15.0;             ///< nominal (certified), written to the manifest
  double radius_certificate_error = 0.0;   ///< true radius = nominal + this
  /// True unknown: T_BC (eye-to-hand) or T_EC (eye-in-hand), of the reported frame C.
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  /// p_E (eye-to-hand) or p_B (eye-in-hand), mm.
  Eigen::Vector3d sphere_center = Eigen::Vector3d(0.0, 25.0, 145.0);
  bool write_sphere_center = false;  ///< false: omitted from the manifest (estimated)
  bool write_sides = true;           ///< per-row `side` column; false: center_side auto
  /// Sphere centre offsets |y_C| / R: stratified over [offset_min_fraction,
  /// offset_max_fraction], and the first `near_equator` draws (shuffled) within
  /// [offset_min_fraction, offset_min_fraction + 0.1] (capped at the maximum). A section band
  /// [a, b] R is offsets [sqrt(1 - b^2), sqrt(1 - a^2)].
  double offset_min_fraction = 0.0;
  double offset_max_fraction = 0.9;
  int near_equator = 3;
  /// Fraction of the feasible x / z range over which the sphere centre is spread.
  double spread_fraction = 0.9;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Presets: "paper", "clean", "hard", "eye-in-hand", "real-noise" (the paper cell with the
/// noise fitted from real arcs), and from descriptions of cells we have not seen:
/// "small-ball" (R 12.7 mm, eye-in-hand, white noise), "clutter" (small-ball with scattered
/// points), "robot-error" (small-ball with 0.1-0.5 mm pose-dependent robot error and gross
/// poses), "paper-cell" (Liu 2021's cell from its text and figures); the depth-camera presets
/// (simCloudPresetNames) too. \throws InvalidInput.
SimConfig simPreset(const std::string& name);
/// The line-laser presets (SensorKind::Profile).
std::vector<std::string> simPresetNames();
/// The depth-camera presets (SensorKind::Cloud): "depth-camera" (eye-to-hand: the camera fixed
/// in the cell, the sphere on the flange), "depth-camera-in-hand" (the camera on the flange).
std::vector<std::string> simCloudPresetNames();

/// Ground truth of one simulated dataset (always in mm).
struct SimTruth {
  Setup setup = Setup::EyeToHand;
  std::string preset;
  std::uint64_t seed = 0;
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();  ///< T_BC or T_EC
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();   ///< p_E or p_B
  double sphere_radius_true = 0, sphere_radius_nominal = 0;
  struct Sample {
    std::string scan;                                           ///< as in the poses CSV
    Role role = Role::Calibrate;
    Eigen::Isometry3d T_BE_true = Eigen::Isometry3d::Identity();
    Eigen::Vector3d center_scanner = Eigen::Vector3d::Zero();  ///< true c_i (frame C)
    double section_radius = 0;                                  ///< sqrt(R_true^2 - y^2)
    Side side = Side::Plus;
    bool gross_pose_error = false;
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };
  AlignedVector<Sample> samples;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The truth of a dataset simulated from `config` with `seed`, before its samples: setup,
/// preset, seed, transform, sphere centre, true radius (nominal + certificate error).
SimTruth simTruthHeader(const SimConfig& config, std::uint64_t seed);

struct SimulatedDataset {
  Dataset dataset;  ///< reported poses, scan names "scans/NNN.pcd" (relative)
  /// One per sample, mm: a profile, or for SensorKind::Cloud the depth camera's organised cloud
  /// (NaN where no depth; intensity 0; written as x y z).
  std::vector<pcl::PointCloud<pcl::PointXYZI>::Ptr> profiles;
  std::vector<std::vector<SimLabel>> labels;  ///< per profile, per pixel (not written to files)
  SimTruth truth;
};

/// One simulated profile and what each of its pixels is.
struct SimProfile {
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud;
  std::vector<SimLabel> labels;  ///< one per pixel of `cloud`
};

/// One depth-camera cloud (depth_camera.h) of a sphere of radius `radius` centred at
/// `center_c` (frame C, mm), organised width x height, with a label per pixel (Sphere,
/// Mixed, Background for the table, Clutter for boxes and speckle, None for no depth). Each
/// effect draws from its own stream of `seed`. Used by simulate() for SensorKind::Cloud.
SimProfile simulateDepthCloud(const SimDepthCamera& camera, const Eigen::Vector3d& center_c, double radius,
                              std::uint64_t seed);

/// Deterministic for a given (config, seed): std::mt19937_64 seeded with `seed`.
/// \throws InvalidInput for an inconsistent config (named field).
SimulatedDataset simulate(const SimConfig& config, std::uint64_t seed);

/// Random flange poses (TRUE) for the same cell as `config`: used to measure the true
/// calibration error across the working volume. Each pose puts the sphere centre inside
/// the scanner's measuring range. Returns T_BE; the true centres follow from the config.
AlignedVector<Eigen::Isometry3d> simulateFreshPoses(const SimConfig& config, std::size_t count,
                                                    std::uint64_t seed);

/// One profile of a sphere of radius `radius` centred at `center_c` (frame C), with the
/// scanner model of `scanner` and random numbers from `seed`. Used by simulate().
pcl::PointCloud<pcl::PointXYZI>::Ptr simulateProfile(const SimScanner& scanner,
                                                     const Eigen::Vector3d& center_c,
                                                     double radius, std::uint64_t seed);
/// The same profile with its per-pixel labels.
SimProfile simulateLabelledProfile(const SimScanner& scanner, const Eigen::Vector3d& center_c,
                                   double radius, std::uint64_t seed);

/// T_SC: the reported frame C into the physical frame S (see the file comment).
Eigen::Isometry3d scannerFrameToPhysical(const SimScanner& scanner);

/// Write scans/*.pcd, poses.csv, dataset.yaml and truth.yaml into `dir` (created if
/// missing; existing files of the same names are replaced atomically, one by one).
/// Lengths in the PCDs and poses are in `units` ("mm" or "m"); truth.yaml is always mm.
/// \throws IoError, InvalidInput (bad units).
void writeSimulatedDataset(const SimulatedDataset& sim, const std::filesystem::path& dir,
                           PoseConvention convention, PcdEncoding encoding,
                           const std::string& units = "mm");
void writeTruth(const SimTruth& truth, const std::filesystem::path& path);
/// \throws IoError (unreadable), InvalidInput (malformed; message names file and key).
SimTruth readTruth(const std::filesystem::path& path);

}  // namespace spherecal
