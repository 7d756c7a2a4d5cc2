// SPDX-License-Identifier: BSD-3-Clause
// Simulator presets (docs/simulator.md) and the truth header a configuration implies (their
// validation: sim_validate.cpp).
#include <cmath>
#include <string>

#include "sim_internal.h"
#include "spherecal/error.h"

namespace spherecal {
namespace {

using detail::rad;

// The real-noise preset's values (fitted: bench/results/simulator_noise.md, docs/simulator.md).
constexpr int kRealNoisePoints = 670;           // 0.09 mm pixel pitch at z_ref: real spacing
constexpr double kRealNoiseFov = 60.0;          // mm: the arc does not fill the FOV (real: 150)
constexpr double kRealNoiseWhite = 0.002;       // mm, white along the ray
constexpr double kRealNoiseSmooth = 0.020;       // mm, pixel-smoothed part
constexpr double kRealNoiseSpread = 0.25;       // log-sd of the per-profile noise scale
constexpr double kRealNoiseSmoothPixels = 0.75; // kernel sd, pixels
constexpr double kRealNoiseOu = 0.015;          // mm, long-range part
constexpr double kRealNoiseOuLength = 2.0;      // mm along the arc
constexpr double kRealRampProb = 0.9;
constexpr double kRealRampHeight = 0.08, kRealRampHeightP90 = 0.115;  // mm
constexpr double kRealRampOutward = 0.95;
constexpr double kRealRampDegMin = 10.0, kRealRampDegMax = 30.0;
constexpr double kRealBumpProb = 0.99, kRealBumpDeg = 4.0, kRealBumpHeight = 0.0, kRealBumpOutward = 0.9;
constexpr double kRealEndCos = 0.17;            // cos 80 deg: no signal beyond
constexpr double kRealDropout = 0.01;
constexpr double kRealBackgroundGap = 1.0;      // mm
constexpr double kRealBackgroundHalfWidth = 40.0;
constexpr double kRealDepthClipProb = 0.0, kRealFovCutProb = 0.0;

SimConfig paperCell() {
  SimConfig c;
  c.preset = "paper";
  c.setup = Setup::EyeToHand;
  c.scanner.height_convention = true;  // Keyence reports height (z toward the head)
  // Liu 2021 section 3: T_BC printed as [[0.7191 -0.0057 0.6916 1667.784] [0.7177 -0.0088
  // 0.7143 668.698] [0.0018 -0.9704 0 1471.907]] (an affine estimate, not orthonormal: its
  // first and third columns are nearly parallel). Nearby proper rotation: keep the third
  // column's direction and y_C = -z_B, complete right-handed (the (2,1) entry flips sign).
  const Eigen::Vector3d col3 = Eigen::Vector3d(0.6916, 0.7143, 0.0).normalized();
  const Eigen::Vector3d col2(0, 0, -1);
  const Eigen::Vector3d col1 = col2.cross(col3);
  c.transform.setIdentity();
  c.transform.linear().col(0) = col1;
  c.transform.linear().col(1) = col2;
  c.transform.linear().col(2) = col3;
  c.transform.translation() = Eigen::Vector3d(1667.784, 668.698, 1471.907);
  c.sphere_center = Eigen::Vector3d(0.0, 25.0, 145.0);  // 150 mm stem, tilted ~10 deg
  // robot.systematic_mm stays 0: the issue asks for repeatability-class robot noise; see
  // docs/simulator.md for what 0.05 mm of systematic robot error does to every method.
  return c;
}

// The presets from descriptions: cells described in words, not fitted to any data we have.
// Each value's source is in docs/simulator.md ("Presets from descriptions").
//
// small-ball: eye-in-hand line-laser scans of a sphere of R 12.7 mm (a 1-inch ball), 300-460
// points per arc, white residuals, clean arcs.
constexpr double kSmallBallRadius = 12.7;
constexpr double kSmallBallFov = 49.0;         // mm at z_ref, 800 points: ~370 points per arc
constexpr double kSmallBallOffsetMax = 0.6;    // |y| / R: sections of 0.8-1 R, as 300-460 points need
constexpr double kSmallBallSpread = 0.8;       // of the feasible x / z range: ranges 66-95 mm
constexpr double kSmallBallNoise = 0.0095;     // mm along the ray, white: residual sd ~0.01 mm
constexpr double kSmallBallDropout = 0.005, kSmallBallEndDropout = 0.1;  // a clean scan
// clutter: 3 of 10 profiles with 460-520 scattered points around a ~360-point arc
// (1.3-1.4x); the test asks for up to 2x: 1-2x on 30 % of the profiles.
constexpr double kClutterProb = 0.3, kClutterRatioMin = 1.0, kClutterRatioMax = 2.0;
// robot-error: fit residuals of 0.2-0.4 mm on that robot: 0.1-0.5 mm per pose, part white,
// part a smooth function of the configuration; 3 gross poses of 20.
constexpr double kRobotErrorWhite = 0.12;       // mm per axis
constexpr double kRobotErrorRotation = 0.01;    // deg per axis
constexpr double kRobotErrorSystematic = 0.1;   // robot.systematic_mm
constexpr int kRobotErrorGross = 3;
constexpr double kRobotErrorGrossMm = 2.0, kRobotErrorGrossDeg = 0.5;
// paper-cell (Liu 2021: sec. 2.1, Fig. 3-4, sec. 3).
constexpr double kPaperCellBandLow = 0.85, kPaperCellBandHigh = 0.99;  // section radius / R
constexpr double kPaperCellNoise = 0.008;       // mm along the ray: mean LS deviation < 0.025 mm in band
constexpr double kPaperCellSpikeBand = 10.0;    // deg about the apex: "the middle, growing toward it"
constexpr double kPaperCellSpikeProb = 0.3, kPaperCellSpikeAmplitude = 0.15;  // max deviation < 0.2 mm
constexpr int kPaperCellEndPoints = 20;         // "both ends": scattered points and deviations
constexpr double kPaperCellEndAmplitude = 0.15;
constexpr double kPaperCellLinearityZ = 0.04;   // mm, 0.1 % of the 40 mm range (assumed)
constexpr double kPaperCellLinearityX = 0.02;   // mm (assumed)
constexpr double kPaperCellBow = 0.05;          // mm at the field's edge (assumed)
constexpr double kPaperCellSystematic = 0.03;   // robot.systematic_mm: "linearity 0.096 mm"
constexpr int kPaperCellGross = 3;
constexpr double kPaperCellGrossMm = 2.0, kPaperCellGrossDeg = 0.5;

SimConfig smallBallCell(const std::string& name) {
  SimConfig c = paperCell();
  c.preset = name;
  c.setup = Setup::EyeInHand;
  c.sphere_radius = kSmallBallRadius;
  c.offset_max_fraction = kSmallBallOffsetMax;
  c.spread_fraction = kSmallBallSpread;
  SimScanner& s = c.scanner;
  s.height_convention = false;  // range convention
  s.fov_x = kSmallBallFov;
  s.noise_sigma = kSmallBallNoise;
  s.dropout_prob = kSmallBallDropout;
  s.dropout_end_prob = kSmallBallEndDropout;
  s.end_cluster_prob = 0.0;
  s.spike_prob = 0.0;
  s.ramp_amplitude = 0.0;
  // Scanner on a bracket unlike eye-in-hand's: 35 mm off the flange axis, 150 mm along it,
  // turned -30 deg about it and tilted 3 deg; the ball on a table at p_B.
  c.transform.setIdentity();
  c.transform.linear() = (Eigen::AngleAxisd(rad(-30.0), Eigen::Vector3d::UnitZ()) *
                          Eigen::AngleAxisd(rad(3.0), Eigen::Vector3d::UnitX()))
                             .toRotationMatrix();
  c.transform.translation() = Eigen::Vector3d(40.0, -35.0, 150.0);
  c.sphere_center = Eigen::Vector3d(900.0, -250.0, 150.0);
  return c;
}

SimConfig paperCellFromText() {
  SimConfig c = paperCell();
  c.preset = "paper-cell";
  c.offset_min_fraction = std::sqrt(1 - kPaperCellBandHigh * kPaperCellBandHigh);
  c.offset_max_fraction = std::sqrt(1 - kPaperCellBandLow * kPaperCellBandLow);
  c.near_equator = 0;
  SimScanner& s = c.scanner;
  s.noise_sigma = kPaperCellNoise;
  s.spike_band_deg = kPaperCellSpikeBand;
  s.spike_prob = kPaperCellSpikeProb;
  s.spike_amplitude = kPaperCellSpikeAmplitude;
  s.end_cluster_points = kPaperCellEndPoints;
  s.end_cluster_amplitude = kPaperCellEndAmplitude;
  s.ramp_amplitude = 0.0;  // the paper shows no one-sided drift
  s.linearity_z = kPaperCellLinearityZ;
  s.linearity_x = kPaperCellLinearityX;
  s.bow = kPaperCellBow;
  c.robot.systematic_mm = kPaperCellSystematic;
  c.robot.gross_errors = kPaperCellGross;
  c.robot.gross_position_mm = kPaperCellGrossMm;
  c.robot.gross_rotation_deg = kPaperCellGrossDeg;
  return c;
}

// The depth-camera presets (docs/simulator.md, "Depth camera (sensor cloud)"): a QVGA
// structured-light camera, an 80 mm ball; the cells are assumed, not described anywhere.
constexpr double kDepthBallRadius = 40.0;  // mm: an 80 mm calibration ball
constexpr double kDepthStem = 150.0;       // mm, flange to sphere centre (eye-to-hand)

/// depth-camera: the camera fixed in the cell, 1.5 m in front of the robot and 0.9 m up,
/// looking back at it 20 deg down and turned 10 deg; the ball on a stem on the flange.
SimConfig depthCameraCell() {
  SimConfig c;
  c.preset = "depth-camera";
  c.sensor = SensorKind::Cloud;
  c.setup = Setup::EyeToHand;
  c.scanner.height_convention = false;
  c.write_sides = false;  // a cloud's centre has no side to state
  c.sphere_radius = kDepthBallRadius;
  const Eigen::Vector3d view =
      Eigen::AngleAxisd(rad(10.0), Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-std::cos(rad(20.0)), 0, -std::sin(rad(20.0)));
  const Eigen::Vector3d x = view.cross(Eigen::Vector3d::UnitZ()).normalized();  // image right
  c.transform.setIdentity();
  c.transform.linear().col(0) = x;
  c.transform.linear().col(1) = view.cross(x);  // image down
  c.transform.linear().col(2) = view;
  c.transform.translation() = Eigen::Vector3d(1500.0, 100.0, 900.0);
  c.sphere_center = Eigen::Vector3d(0.0, 0.0, kDepthStem);
  return c;
}

/// depth-camera-in-hand: the camera on a bracket (80 mm off the flange axis, 60 mm along it,
/// turned 30 deg about it), looking down at the ball on a stand on the table.
SimConfig depthCameraInHandCell() {
  SimConfig c = depthCameraCell();
  c.preset = "depth-camera-in-hand";
  c.setup = Setup::EyeInHand;
  c.transform.setIdentity();
  c.transform.linear() = Eigen::AngleAxisd(rad(30.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  c.transform.translation() = Eigen::Vector3d(0.0, 80.0, 60.0);
  c.sphere_center = Eigen::Vector3d(900.0, 200.0, 100.0);  // p_B
  return c;
}

/// clean: the paper cell with little noise, no outliers.
SimConfig cleanCell() {
  SimConfig c = paperCell();
  c.preset = "clean";
  c.scanner.noise_sigma = 0.002;
  c.scanner.dropout_prob = 0.005;
  c.scanner.dropout_end_prob = 0.1;
  c.scanner.end_cluster_prob = 0.0;
  c.scanner.spike_prob = 0.0;
  c.scanner.ramp_amplitude = 0.0;
  return c;
}

/// hard: the paper cell with more noise, outliers, a background, gross poses.
SimConfig hardCell() {
  SimConfig c = paperCell();
  c.preset = "hard";
  c.scanner.noise_sigma = 0.008;
  c.scanner.end_cluster_points = 25;
  c.scanner.end_cluster_amplitude = 0.8;
  c.scanner.spike_prob = 0.45;
  c.scanner.spike_amplitude = 0.6;
  c.scanner.ramp_amplitude = 0.03;
  c.scanner.dropout_prob = 0.03;
  c.scanner.background = true;
  c.robot.gross_errors = 2;
  c.radius_certificate_error = 0.005;
  return c;
}

/// eye-in-hand: the paper cell's scanner on the flange, the sphere on a table.
SimConfig eyeInHandCell() {
  SimConfig c = paperCell();
  c.preset = "eye-in-hand";
  c.setup = Setup::EyeInHand;
  c.scanner.height_convention = false;  // a range-convention head, to exercise both signs
  // Scanner on a bracket: emitter 60 mm off the flange axis, 120 mm along it, looking along
  // the flange z axis and turned 15 deg about it. T_EC = T_ES here (C = S).
  c.transform.setIdentity();
  c.transform.linear() = Eigen::AngleAxisd(rad(15.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  c.transform.translation() = Eigen::Vector3d(0.0, 60.0, 120.0);
  c.sphere_center = Eigen::Vector3d(1400.0, 300.0, 350.0);  // p_B, sphere on a table
  return c;
}

/// real-noise: the paper cell with the noise of real arcs, fitted from the 2,255 labelled real
/// profiles of the Standard Sphere Seg Dataset V1 (bench/results/simulator_noise.md; each
/// value's source in docs/simulator.md).
SimConfig realNoiseCell() {
  SimConfig c = paperCell();
  c.preset = "real-noise";
  SimScanner& s = c.scanner;
  s.points = kRealNoisePoints;
  s.fov_x = kRealNoiseFov;
  s.noise_sigma = kRealNoiseWhite;
  s.smooth_noise_sigma = kRealNoiseSmooth;
  s.smooth_noise_pixels = kRealNoiseSmoothPixels;
  s.correlated_sigma = kRealNoiseOu;
  s.correlation_length = kRealNoiseOuLength;
  s.noise_profile_spread = kRealNoiseSpread;
  s.end_ramp_prob = kRealRampProb;
  s.end_ramp_height = kRealRampHeight;
  s.end_ramp_height_p90 = kRealRampHeightP90;
  s.end_ramp_outward = kRealRampOutward;
  s.end_ramp_deg_min = kRealRampDegMin;
  s.end_ramp_deg_max = kRealRampDegMax;
  s.end_bump_prob = kRealBumpProb;
  s.end_bump_deg = kRealBumpDeg;
  s.end_bump_height = kRealBumpHeight;
  s.end_bump_outward = kRealBumpOutward;
  s.dropout_end_cos = kRealEndCos;
  s.dropout_end_prob = 1.0;
  s.dropout_prob = kRealDropout;
  s.end_cluster_prob = 0.0;  // no outliers beyond max(0.1 mm, 6 sigma) on real arcs
  s.spike_prob = 0.0;
  s.ramp_amplitude = 0.0;    // the two-sided end ramps replace the one-sided ramp
  s.background = true;
  s.background_gap = kRealBackgroundGap;
  s.background_half_width = kRealBackgroundHalfWidth;
  s.depth_clip_prob = kRealDepthClipProb;
  s.fov_cut_prob = kRealFovCutProb;
  return c;
}

}  // namespace

namespace detail {

std::optional<SimConfig> depthCameraPreset(const std::string& name) {
  if (name == "depth-camera") return depthCameraCell();
  if (name == "depth-camera-in-hand") return depthCameraInHandCell();
  return std::nullopt;
}

}  // namespace detail

std::vector<std::string> simCloudPresetNames() { return {"depth-camera", "depth-camera-in-hand"}; }

std::vector<std::string> simPresetNames() {
  return {"paper", "clean", "hard", "eye-in-hand", "real-noise", "small-ball", "clutter", "robot-error", "paper-cell"};
}

SimConfig simPreset(const std::string& name) {
  if (std::optional<SimConfig> cloud = detail::depthCameraPreset(name)) return *cloud;
  if (name == "paper") return paperCell();
  if (name == "clean") return cleanCell();
  if (name == "hard") return hardCell();
  if (name == "eye-in-hand") return eyeInHandCell();
  if (name == "real-noise") return realNoiseCell();
  if (name == "small-ball") return smallBallCell(name);
  if (name == "clutter") {
    SimConfig c = smallBallCell(name);
    c.scanner.clutter_prob = kClutterProb;
    c.scanner.clutter_ratio_min = kClutterRatioMin;
    c.scanner.clutter_ratio_max = kClutterRatioMax;
    return c;
  }
  if (name == "robot-error") {
    SimConfig c = smallBallCell(name);
    c.robot.position_sigma = kRobotErrorWhite;
    c.robot.rotation_sigma_deg = kRobotErrorRotation;
    c.robot.systematic_mm = kRobotErrorSystematic;
    c.robot.gross_errors = kRobotErrorGross;
    c.robot.gross_position_mm = kRobotErrorGrossMm;
    c.robot.gross_rotation_deg = kRobotErrorGrossDeg;
    return c;
  }
  if (name == "paper-cell") return paperCellFromText();
  std::string names;
  for (const std::string& n : simPresetNames()) names += (names.empty() ? "" : ", ") + n;
  for (const std::string& n : simCloudPresetNames()) names += ", " + n;
  throw InvalidInput("unknown simulator preset '" + name + "', expected one of " + names);
}

SimTruth simTruthHeader(const SimConfig& cfg, std::uint64_t seed) {
  SimTruth truth;
  truth.setup = cfg.setup;
  truth.preset = cfg.preset;
  truth.seed = seed;
  truth.T_true = cfg.transform;
  truth.sphere_center = cfg.sphere_center;
  truth.sphere_radius_true = cfg.sphere_radius + cfg.radius_certificate_error;
  truth.sphere_radius_nominal = cfg.sphere_radius;
  return truth;
}

}  // namespace spherecal
