// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The cell description `spherecal plan` and `spherecal check` work from
/// (docs/planning.md): setup, sphere, scanner field of view and noise, a nominal
/// scanner-to-robot transform, the robot's reach, tilt limits and noise.
///
/// \code
///   spherecal::CellDescription cell = spherecal::loadCell("cell.yaml");
///   spherecal::PosePlan plan = spherecal::planPoses(cell, 42);
/// \endcode
#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "spherecal/io/poses.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/types.h"

namespace spherecal {

/// The measuring field in the laser plane (scanner frame C, mm): a trapezoid between the
/// near limit (the sensor's side) and the far limit, each with its x range. Sign-agnostic:
/// z_near may be larger than z_far (height convention) or smaller (range convention).
struct FieldOfView {
  double z_near = 60, z_far = 100;
  double x_near_min = -12, x_near_max = 12, x_far_min = -20, x_far_max = 20;
  /// x range at depth z (linear between the limits); empty (min > max) outside [near, far].
  void xRange(double z, double& x_min, double& x_max) const;
  /// Unit direction, in C, from the far limit toward the sensor (0, 0, +-1).
  Eigen::Vector3d towardSensor() const;
};

/// What the planner needs of the scanner.
struct PlanScanner {
  FieldOfView fov;
  int points = 800;            ///< points per profile across the fan (any depth)
  double point_sigma = 0.006;  ///< range noise at normal incidence, mm
  /// The receiver (the triangulation camera) in frame C, mm (cell key `scanner.receiver`). A
  /// point of the lit arc is seen only where the sphere's surface faces it: for a lone sphere,
  /// exactly where the line from the point to the receiver is not blocked by the sphere.
  /// Unset: visibility is not checked (and plan and check say so).
  std::optional<Eigen::Vector3d> receiver;
  /// Fraction of the lit arc the receiver must see for a pose to be used (`scanner.min_visible`).
  double min_visible = 0.8;
};

struct CellDescription {
  std::filesystem::path path;  ///< where it was read from (messages)
  Setup setup = Setup::EyeToHand;
  double sphere_radius = 15;
  /// Nominal p_E (eye-to-hand) or p_B (eye-in-hand), mm.
  Eigen::Vector3d sphere_center = Eigen::Vector3d(0, 0, 150);
  bool estimate_center = true;  ///< the manifest omits sphere.center: the solver estimates it
  /// Direction the sphere's free side faces (the stem or table points away from it):
  /// eye-to-hand in the flange frame (default p_E normalised), eye-in-hand in the base frame
  /// (default +z). The incidence of a pose is the angle between it and the way to the sensor.
  Eigen::Vector3d facing = Eigen::Vector3d::UnitZ();
  double max_incidence_deg = 60;
  /// T_BC (eye-to-hand) or T_EC (eye-in-hand), good to `nominal_translation_mm` and
  /// `nominal_rotation_deg`: the planner keeps that margin inside the field of view.
  Eigen::Isometry3d T_nominal = Eigen::Isometry3d::Identity();
  double nominal_translation_mm = 3, nominal_rotation_deg = 1;
  PlanScanner scanner;
  /// Robot: flange origin within [reach_min, reach_max] (base frame, mm); flange orientation
  /// R_ref Exp(w) with |w_k| <= tilt_max_deg[k] about the reference flange axes.
  Eigen::Vector3d reach_min = Eigen::Vector3d::Constant(-2000), reach_max = Eigen::Vector3d::Constant(2000);
  Eigen::Matrix3d reference_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d tilt_max_deg = Eigen::Vector3d(30, 30, 60);
  double position_sigma = 0.02, rotation_sigma_deg = 0.003;  ///< robot repeatability (1 sigma)
  /// robot_sigma the solver assumes (HandEyeOptions::robot_sigma), for predicting its spread.
  double solver_robot_sigma = 0.05;
  /// Section radius band as fractions of R (RadiusBand's default).
  double band_min = 0.30, band_max = 0.90;
  int poses = 20;
  PoseConvention convention = PoseConvention::Quaternion;
  /// "fanuc-ls", "abb-rapid", "kuka-krl" or "none" (default from the convention).
  std::string program = "abb-rapid";
  /// The tool and user frame the program's moves are written in (cell keys `tool` and
  /// `user_frame`; docs/planning.md): the moves are the TCP of `tool_name` (T_tool, the TCP in
  /// the flange) in `frame_name` (T_frame, the user frame / work object / base in the robot
  /// base), i.e. T_frame^-1 T_BE T_tool. Names as the program calls them ("UTOOL 4" /
  /// "UFRAME 1", "TOOL_DATA[4]" / "BASE_DATA[1]", RAPID identifiers); empty: the flange / the
  /// base. poses.csv and dataset.yaml stay flange in base.
  std::string tool_name, frame_name;
  Eigen::Isometry3d T_tool = Eigen::Isometry3d::Identity(), T_frame = Eigen::Isometry3d::Identity();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The program's name of a tool (`is_tool`) or user frame for `program` ("fanuc-ls": "4",
/// "UT 4" or "UTOOL 4" -> "UTOOL 4"; "kuka-krl": "4" or "TOOL_DATA[4]" -> "TOOL_DATA[4]",
/// "BASE_DATA[n]" for frames; "abb-rapid": a RAPID identifier). \throws InvalidInput naming
/// `what` (number 0, tool0 / wobj0: that is the flange / base, give no key).
std::string programFrameName(const std::string& program, const std::string& name, bool is_tool,
                             const std::string& what);

/// Read a cell file. \throws IoError, InvalidInput naming the file and key.
CellDescription loadCell(const std::filesystem::path& path);
/// Validate a cell built in code. \throws InvalidInput naming `what` and the field.
void validateCell(const CellDescription& cell, const std::string& what);
/// A cell file's text for `cell` (loadCell reads it back to the same cell, to 1e-9).
std::string formatCell(const CellDescription& cell);
/// The cell of a simulator configuration (its true transform as the nominal one; the field
/// of view, noise, reach and tilt limits that simulate() draws from).
CellDescription cellFromSimConfig(const SimConfig& config);

}  // namespace spherecal
