// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The dataset manifest (YAML) and its poses CSV, formats.md version 1.
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/io/poses.h"
#include "spherecal/types.h"

namespace spherecal {

/// What measured the sphere (manifest key `sensor`): a line-laser profile per scan (the
/// default), or a 3D cloud of the sphere per scan (RGB-D, structured light, stereo).
enum class SensorKind { Profile, Cloud };
/// "profile" | "cloud"; anything else throws InvalidInput naming `what`.
SensorKind parseSensorKind(const std::string& name, const std::string& what);
std::string toString(SensorKind sensor);  ///< "profile" | "cloud"

/// One row of the poses CSV.
struct DatasetSample {
  /// As written in the CSV (relative to the manifest). A centres-only row has no scan: this
  /// is its label, the CSV's `name` column or else "POSES_FILE:LINE" (e.g. "poses.csv:3").
  std::string scan;
  std::filesystem::path scan_path;   ///< resolved against the manifest's folder; empty for a centre
  Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();  ///< flange into base, mm
  Role role = Role::Calibrate;
  Side side = kSideAuto;             ///< the row's `side`, else the manifest's center_side
  int line = 0;                      ///< 1-based line number in the CSV, for messages
  /// Centres-only dataset (Dataset::centres_only): the sphere centre measured in the sensor
  /// frame (columns cx, cy, cz), mm, and its covariance, mm^2 (columns sx, sy, sz as standard
  /// deviations, or cxx, cxy, cxz, cyy, cyz, czz), when the row states one.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d centre_covariance = Eigen::Matrix3d::Zero();
  bool centre_covariance_given = false;
  /// When not empty: the pose as its source wrote it, x, y, z (the manifest's units) and the
  /// rotation columns of Dataset::convention, for writeDatasetFiles to write instead of values
  /// derived again from T_BE (an imported -2.821 stays -2.821, not -2.8209999999999997).
  std::vector<double> pose_values;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Liu 2021 sec. 2.1's optimal section radii: 13-15 mm of a 15 mm sphere (fig. 3: the mean
/// fit deviation is stable and below 0.025 mm there), as fractions of R. The default of the
/// manifest key `section_band`.
constexpr double kPaperSectionBandLow = 13.0 / 15.0;
constexpr double kPaperSectionBandHigh = 1.0;

/// A parsed, validated dataset. Every length is converted to millimetres on load.
struct Dataset {
  std::filesystem::path manifest_path;
  Setup setup = Setup::EyeToHand;
  std::string units = "mm";        ///< as written in the manifest
  double unit_scale = 1.0;         ///< file length units -> mm (1 or 1000)
  double sphere_radius = 0.0;      ///< mm, > 0 (the nominal one when estimated)
  /// Manifest `sphere: {radius: estimate, nominal: R}`: the radius is unknown; profiles are
  /// fitted with the nominal R and calibrate() estimates it (model rigid+radius).
  bool sphere_radius_estimate = false;
  std::optional<Eigen::Vector3d> sphere_center;  ///< mm; p_E or p_B, when given
  Side center_side = Side::Plus;   ///< manifest center_side (kSideAuto for auto)
  SensorKind sensor = SensorKind::Profile;  ///< manifest `sensor` (default profile)
  /// The poses CSV carries the measured centres (columns cx, cy, cz) and there are no scans:
  /// calibration skips measurement and solves on DatasetSample::centre.
  bool centres_only = false;
  std::filesystem::path poses_path;
  PoseConvention convention = PoseConvention::Quaternion;
  /// Manifest `poses.tool` / `poses.frame` (optional, spherecal import writes them): the poses
  /// are the TCP of this tool ("UTOOL 4") in this user frame ("UFRAME 1"), not the flange in
  /// the base. Empty: the flange / the base. T_BE, T_EC and p_E / p_B then refer to them.
  std::string pose_tool, pose_frame;
  AlignedVector<DatasetSample> samples;
  /// Manifest `section_band: [low, high]` (optional): the band of section radii r / R the
  /// calibration trusts (RadiusBand on the calibrate path). Method paper uses only calibrate
  /// samples inside it, as the paper did; best keeps the others with their covariance weight.
  /// Default: the paper's band.
  double section_band_low = kPaperSectionBandLow;
  double section_band_high = kPaperSectionBandHigh;
  bool section_band_given = false;  ///< the manifest set it
  /// Manifest `scanner: {bow: mm, fov_x: mm}` (optional): the head's stated laser-line bow
  /// (how far the line lies out of its plane at the field's edges) and its X field of view
  /// at the same range, from its datasheet. The uncertainty then carries what a bow of that
  /// size does to the transform (HandEyeOptions::bow_curvature_sd), which no residual shows.
  struct ScannerSpec {
    double bow_mm = 0, fov_x_mm = 0;
  };
  std::optional<ScannerSpec> scanner;
  /// Manifest `acquired` (optional): acquisition date, `YYYY-MM-DD[THH:MM[:SS]]` as written.
  std::optional<std::string> acquired;
};

/// The frame the robot rotations' axes are in, as messages name it: the flange (the TCP of
/// poses.tool) eye-to-hand, the base (poses.frame) eye-in-hand.
std::string rotationAxesFrame(const Dataset& dataset);

/// Load and validate a manifest and its poses CSV (not the scans).
/// \throws IoError (missing/unreadable file), InvalidInput (anything malformed); messages
/// name the file and the key or `file:line`.
Dataset loadDataset(const std::filesystem::path& manifest);

/// `dataset`'s files as named inputs (refuseInputAsOutput, io/atomic_file.h): its manifest,
/// poses CSV and scans.
std::vector<std::pair<std::string, std::filesystem::path>> datasetInputs(const Dataset& dataset);

/// True if `path` is a YAML file with a top-level `spherecal_dataset` key (never throws).
bool isDatasetManifest(const std::filesystem::path& path);

/// Write a dataset (manifest + poses CSV) in the given convention and units; used by the
/// simulator. Poses are given in mm and scaled to `dataset.units`. Scans are not written. A
/// centres-only dataset gets columns cx, cy, cz (and cxx ... czz when its rows state a
/// covariance: all of them or none) instead of scan; `sensor` is written when not profile.
void writeDatasetFiles(const Dataset& dataset, const std::filesystem::path& manifest_path,
                       const std::string& poses_file_name);

}  // namespace spherecal
