// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The calibration result YAML of formats.md ("Calibration result"), plus our extras.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/geometry/scanner_transform.h"
#include "spherecal/types.h"

namespace spherecal {

struct ResidualStats {
  std::size_t count = 0;
  double rms = 0, mean = 0, max = 0;  ///< mm
};

/// One row of the result's per-sample table.
struct SampleResult {
  std::string scan;
  Role role = Role::Calibrate;
  bool used = false;              ///< took part in the solve (verify samples: false)
  std::string reason;             ///< why not used (empty when used, or "verify sample")
  double section_radius = 0;      ///< r, mm (NaN when the profile could not be fitted)
  Eigen::Vector3d center_scanner = Eigen::Vector3d::Zero();  ///< c_i, mm
  Side side = Side::Plus;         ///< sign used for c_i.y
  double residual = 0;            ///< e_i of formats.md, mm (NaN when not computed)
  double weight = 0;              ///< final solver weight (0 when rejected)
  /// Extra `residual_vector`: the residual e_i as a vector in the scanner frame (mm), i.e.
  /// the rotation part of the calibration undone; absent when no centre was measured (and
  /// in results written before it existed).
  std::optional<Eigen::Vector3d> residual_vector;
  /// Extra `threshold`: the rejection threshold this residual was held against, mm (per
  /// sample for best, whose gate is on whitened residuals); absent when none applied.
  std::optional<double> threshold;
  /// Extras `r_over_R` and `in_band`: the section radius as a fraction of the sphere radius,
  /// and whether it lies in the result's section_band (absent when the profile gave no
  /// circle, and in results written before they existed).
  std::optional<double> r_over_R;
  std::optional<bool> in_band;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Leave-one-out score of one candidate model (extra `models`, written by model selection
/// when it runs; absent otherwise).
struct ModelScore {
  std::string name;
  double loo_mean = 0, loo_max = 0;  ///< mm
  bool chosen = false;
  /// Extras of the entry: the model's R_eff (rigid+radius) and [s_x, s_z] (rigid+scale).
  std::optional<double> sphere_radius_effective = std::nullopt;
  std::optional<Eigen::Vector2d> scanner_scale = std::nullopt;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Extra `robot_noise`: the robot position noise behind the solve's whitening (method best).
struct RobotNoiseRecord {
  double sigma_mm = 0;     ///< `sigma`: per axis, one standard deviation
  bool estimated = false;  ///< `estimated`: from the residuals (false: --robot-sigma as given)
  double prior_mm = 0;     ///< `prior`: the starting value or the override
  int samples = 0, dof = 0;  ///< `samples`, `dof`: what the estimate rests on
  /// `profile_scale`: the factor on the circle fits' centre standard deviations the residuals
  /// call for (1: as the fits say; > 1: the fits' white-noise covariance reads low).
  double profile_scale = 1;
  /// `rotation_sigma` (deg per axis), written when the orientation component was estimated
  /// (calibrate --estimate-robot-rotation and the poses separate it); absent otherwise.
  std::optional<double> rotation_sigma_deg;
};

/// Extra `plausibility`: the chi-square test of the residuals against the largest plausible
/// robot error (calibrate; absent in older results).
struct PlausibilityRecord {
  double chi2 = 0, limit = 0, bound_mm = 0;  ///< `chi2`, `limit` (99.9 % quantile), `bound`
  int dof = 0;                               ///< `dof`
  bool passed = true;                        ///< `passed`
};

/// How the note on a radius estimate's rounds begins (`sphere.radius: estimate` whose estimate
/// rejected the nominal; docs/formats.md, `sphere.nominal`): what the summary looks for.
inline constexpr const char* kRadiusRoundsNote = "sphere radius estimate: ";

struct CalibrationResult {
  Setup setup = Setup::EyeToHand;
  std::string units = "mm";
  std::string method;                       ///< paper-baseline | paper | best
  /// Scanner into base (eye-to-hand) or flange (eye-in-hand), the YAML's `transform`: rigid
  /// for `best` with model rigid or rigid+radius, affine otherwise (the paper methods' 3x4,
  /// models rigid+scale and affine; scanner_transform.h says why). readResult takes the kind
  /// from `method` and `model`.
  ScannerTransform transform;
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();
  bool sphere_center_estimated = false;
  ResidualStats calibrate;
  std::optional<ResidualStats> verify;
  std::vector<SampleResult> samples;
  // Extras (readers ignore keys they don't know):
  std::optional<double> loo_mean, loo_max;  ///< leave-one-out prediction error, mm
  /// The leave-one-out's folds started from the full solutions (`--fast-loo`): written as
  /// `leave_one_out.folds: from-full`; false (no key, or `folds: cold`) for every fold solved cold.
  bool loo_folds_from_full = false;
  std::optional<Eigen::Vector3d> sigma_translation_mm;
  std::optional<Eigen::Vector3d> sigma_rotation_deg;  ///< about base/flange x, y, z
  std::optional<Eigen::Vector3d> sigma_sphere_center_mm;
  /// In memory only, not in the result file (readResult leaves it empty): the solve's 9 x 9
  /// covariance whose diagonal gives the sigma_* above, in the order rotation vector (rad,
  /// about the parent frame's axes), translation (mm), sphere centre (mm; zero rows when the
  /// centre was given). Empty when the method or the solve gives none.
  std::optional<Eigen::Matrix<double, 9, 9>> covariance;
  double condition_number = 0;              ///< observability figure of the solve
  std::string tool_version;
  std::string dataset;                      ///< manifest path as given
  std::optional<double> sphere_radius;      ///< extra: the manifest's R, mm
  /// Extra `sphere_radius_estimated: true`: the manifest's sphere.radius was `estimate`, so
  /// sphere_radius is its nominal (a start, not a certificate) and sphere_radius_effective the
  /// estimate of the sphere as the scanner saw it.
  bool sphere_radius_estimated = false;
  /// Extra `sphere_radius_solved_at`: after sphere_radius_estimated, when the estimate rejected
  /// the nominal and the calibration ran again at it, the radius of the last run: the profiles
  /// were fitted and the sections placed at it (report redoes the fits there). Absent: at
  /// sphere_radius.
  std::optional<double> sphere_radius_solved_at;
  std::string pose_convention;              ///< extra: the manifest's poses.convention
  std::optional<std::string> acquired;      ///< extra: the manifest's acquisition date
  /// Extras `pose_tool` / `pose_frame`: the manifest's poses.tool / poses.frame (the poses were
  /// the TCP of this tool in this user frame); empty: the flange / the base.
  std::string pose_tool, pose_frame;
  std::vector<std::string> notes;           ///< extra: what the solver decided on its own
  std::vector<ModelScore> models;           ///< extra: per-model leave-one-out, when present
  /// Extra `model`: the hand-eye model behind `transform` (rigid, rigid+radius, rigid+scale,
  /// affine; empty in results of the paper methods and of older versions).
  std::string model;
  /// Extra `sphere_radius_effective` (+ `_sigma`): R_eff of rigid+radius, mm; verify computes
  /// centres with it (offset from sphere_radius carried to another sphere; after
  /// sphere_radius_estimated, a certified sphere within kSeenRadiusTolerance of it is the same
  /// one, evaluated at R_eff).
  std::optional<double> sphere_radius_effective, sphere_radius_effective_sigma;
  /// Extra `scanner_scale` (+ `_sigma`): (s_x, s_z) of rigid+scale, already folded into
  /// `transform` (affine) as R diag(s_x, 1, s_z).
  std::optional<Eigen::Vector2d> scanner_scale, scanner_scale_sigma;
  /// Extra `section_band: [low, high]`: the band of r / R each sample's in_band refers to
  /// (the manifest's section_band, by default the paper's 13/15..1).
  std::optional<Eigen::Vector2d> section_band;
  /// Extra `input: centres`: solved from a centres-only dataset (measured centres, no scans,
  /// so no section radii, profiles or section band); absent for scans.
  bool centres_only = false;
  std::optional<RobotNoiseRecord> robot_noise;    ///< extra `robot_noise`
  std::optional<PlausibilityRecord> plausibility; ///< extra `plausibility`
  /// Extra `status`: "ok", or "failed" for a calibration the plausibility test refused; the
  /// file is still written so that the report can show it, with `failure` saying why.
  std::string status = "ok";
  std::string failure;  ///< extra `failure`: the refusal in words (empty when ok)
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The rigid part of a raw 4x4 (a matrix from elsewhere; a result's is
/// `transform.rigidPart()`): nearest rotation (SVD projection) and translation.
Eigen::Isometry3d rigidPart(const Eigen::Matrix4d& matrix);

/// The kind of transform a result of `method` and `model` holds: rigid for method best with
/// model rigid, rigid+radius or none (results older than models), affine for everything
/// else (paper methods, rigid+scale, affine, an unknown or absent method).
ScannerTransform::Kind resultTransformKind(const std::string& method, const std::string& model);

/// YAML text of a result (spec keys first, then extras).
std::string resultToYaml(const CalibrationResult& result);
/// Write atomically, every value as it is. \throws IoError.
void writeResult(const CalibrationResult& result, const std::filesystem::path& path);
/// \throws DegenerateData naming `shown` and the key when the solution (transform, sphere
/// centre, residual statistics, used samples, leave-one-out, uncertainty, condition number)
/// holds a NaN or an infinity. calibrate() calls it, so that no such result reaches a file;
/// writeResult itself writes any result faithfully (.nan, .inf), e.g. another tool's.
void requireFiniteSolution(const CalibrationResult& result, const std::string& shown);
/// A calibration to evaluate or apply (verify, apply; read from a file or another tool's):
/// \throws InvalidInput naming `shown` and the key when its status is not ok (a refused
/// calibration, `STEM.failed.yaml`), when transform.matrix is not finite or its
/// last row is not (0, 0, 0, 1), or its translation or sphere_center is not finite or lies
/// beyond kMaxLengthMm (formats.md, "Limits").
void requireUsableCalibration(const CalibrationResult& calibration, const std::string& shown);
struct Dataset;
/// \throws InvalidInput naming the manifest when `dataset`'s setup is not the calibration's
/// (apply, verify and the report evaluate a calibration on a dataset of its own setup only).
void requireMatchingSetup(const CalibrationResult& calibration, const Dataset& dataset);
/// What `transform` maps the scanner into, in words: "base" or "flange", or with the poses'
/// frames "UFRAME 1" (eye-to-hand) and "TCP of UTOOL 4" (eye-in-hand).
std::string transformParentName(const CalibrationResult& result);
/// The frame of `sphere_center`: "flange" / "TCP of UTOOL 4" (p_E), "base" / "UFRAME 1" (p_B).
std::string sphereCenterFrameName(const CalibrationResult& result);

/// Read a result written by writeResult (or by another tool following the spec). The
/// transform's kind is resultTransformKind(method, model); `translation` + `quaternion`
/// alone give a rigid one. \throws IoError, InvalidInput naming the file and key (among
/// them a transform.matrix that method and model say is rigid but is not a rotation).
CalibrationResult readResult(const std::filesystem::path& path);

}  // namespace spherecal
