// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file `spherecal import`: profiles and robot positions as a cell stores them -> a dataset
/// of formats.md (dataset.yaml + poses.csv + scans/*.pcd) that `calibrate` and `batch` read.
///
/// All-or-nothing: every input is read and checked first, the dataset is written into a
/// temporary folder beside the output and renamed into place at the end; on any error the
/// temporary folder is removed and nothing is left behind.
///
/// \code
///   spherecal::cell_io::ImportOptions o;
///   o.profiles = {"data/Experiments/Sphere"};          // p1.yml .. p15.yml
///   o.poses = "data/Experiments/Sphere/calib_sph.ls";  // Fanuc P[1] .. P[15]
///   o.pairing = spherecal::cell_io::Pairing::Name;
///   o.setup = spherecal::Setup::EyeInHand;
///   o.sphere_radius = 40;
///   o.side = Side::Minus;
///   o.output = "sphere-dataset";
///   spherecal::cell_io::ImportReport r = spherecal::cell_io::importDataset(o);
/// \endcode
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spherecal/io/poses.h"
#include "spherecal/io/profile.h"
#include "spherecal/types.h"
#include "spherecal/cell_io/profile_text.h"
#include "spherecal/cell_io/robot_program.h"

namespace spherecal::cell_io {

/// How profile files find their robot position.
enum class Pairing {
  Index,  ///< the i-th profile (natural file-name order: p2 before p10, also for files given
          ///< one by one) with the i-th position
  Name,   ///< the position whose name equals the file stem (case-insensitive), else whose
          ///< number (last integer: P[12], p12, XP12) equals the stem's last integer
};
/// "index" or "name". \throws InvalidInput naming `what`.
Pairing parsePairing(const std::string& name, const std::string& what);

/// How messages name the settings of ImportOptions (the CLI passes its options: "--units").
struct ImportSettingNames {
  std::string units = "units", profile_units = "profile_units", radius = "sphere_radius",
              center = "sphere_center", keep_label = "keep_label";
};

struct ImportOptions {
  /// Profile files, or folders (their files with a profile extension, .yml .yaml .json
  /// .csv .txt .xyz .asc, not recursive). All are taken in natural file-name order, whatever
  /// the order given (ImportReport::notes says when it differed under Pairing::Index).
  std::vector<std::filesystem::path> profiles;
  ProfileTextOptions profile;
  std::optional<long> keep_label;  ///< keep only points of this label (needs a label column)
  std::filesystem::path poses;  ///< empty: profiles only (scans/*.pcd, no manifest), e.g. for `fit`
  std::optional<RobotProgramFormat> poses_format;  ///< none: from the file's extension
  PoseConvention csv_convention = PoseConvention::Quaternion;  ///< for RobotProgramFormat::PoseCsv
  Pairing pairing = Pairing::Index;
  /// Frames (docs/import.md, "Frames"). `tool`: the TCP of the tool the positions are of, in
  /// the flange, as x, y, z and the rotation of the program's convention (Fanuc w, p, r; KUKA
  /// a, b, c; ABB q1..q4; a CSV's --convention), mm: removed, the poses become the flange's.
  /// `user_frame`: the user frame / work object / base they are in, in the robot base, the
  /// same layout: removed, the poses become the base's. Empty: not given.
  std::vector<double> tool, user_frame;
  /// Tools and frames given by the name the program uses ("UTOOL 2", "tWeld", "TOOL_DATA[3]";
  /// a bare number n is Fanuc's UTOOL n / UFRAME n), case-insensitive, the same layout:
  /// positions of several frames are converted when each is given (or defined).
  std::map<std::string, std::vector<double>> named_tools, named_frames;
  /// A KUKA $config.dat whose TOOL_DATA[n] / BASE_DATA[n] define the tools and bases the
  /// points' FDATs name (the program's own ABB tooldata / wobjdata are used without it).
  std::filesystem::path config;
  /// Keep frames the program defines instead of removing them (the result is then relative to
  /// the TCP / user frame); frames given in `tool` / `user_frame` are always removed.
  bool keep_frames = false;
  Setup setup = Setup::EyeToHand;
  double sphere_radius = 0;                      ///< in `units`, > 0
  std::optional<Eigen::Vector3d> sphere_center;  ///< in `units`; p_E or p_B
  Side side = kSideAuto;                         ///< manifest center_side
  /// Length unit of the poses and of the dataset written ("mm" or "m"). Fanuc, ABB and KUKA
  /// programs are in mm, so they need "mm".
  std::string units = "mm";
  std::string profile_units;  ///< of the profiles; empty: same as `units` (scaled on write)
  PcdEncoding encoding = PcdEncoding::Binary;
  std::filesystem::path output;  ///< a folder that does not exist yet, or an empty one
  /// Called before each profile is read (index from 0, total, file); may be empty.
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
  ImportSettingNames names;  ///< in messages
};

struct ImportReport {
  std::filesystem::path manifest;        ///< output/dataset.yaml (empty: profiles only)
  std::size_t samples = 0;
  std::size_t points = 0;                ///< written to the PCDs
  std::size_t invalid_points = 0;        ///< of those, NaN (the file marked them invalid)
  std::size_t dropped_by_label = 0;      ///< left out by keep_label
  std::vector<std::string> unused_poses; ///< positions no profile was paired with (Name)
  PoseConvention convention = PoseConvention::Quaternion;  ///< of the poses.csv written
  /// One line each for the user (the CLI prints them on stderr), about choices the import
  /// made that were not asked for: "profiles taken in natural name order, not the order
  /// given (1_a.yml sorts before 10_a.yml), ..." when pairing by index.
  std::vector<std::string> notes;
  /// What the written poses are: the TCP of `tool` in `frame` (the manifest's poses.tool /
  /// poses.frame); empty: the flange / the base.
  std::string tool, frame;
  /// The frames of the positions read (all of them, paired or not), one line per distinct
  /// tool / frame: "UTOOL 4 / UFRAME 0: 36 positions (P[1] .. P[36])"; "unstated" when
  /// the file does not say.
  std::vector<std::string> frames_found;
  std::vector<std::string> removed;  ///< "tool UTOOL 4 (--tool)", "frame wobj1 (line 12 of the program)"
  /// inspectPoses only: why importDataset would refuse these positions' frames (mixed frames,
  /// an external TCP, a frame that cannot be removed); empty when it would not.
  std::string refusal;
};

/// Reads the positions and frames of `options.poses` (and `options.config`) and resolves them
/// as importDataset does, without profiles or output: samples = positions, frames_found,
/// tool / frame, removed, notes; a refusal of the frames is returned in `refusal`. For
/// inspecting a program. \throws InvalidInput, IoError (unreadable or malformed files).
ImportReport inspectPoses(const ImportOptions& options);

/// The profile files of `inputs`: folders expanded, and the whole list in natural file-name
/// order (naturalLess on the file names; files given one by one too, so that a shell glob's
/// lexical `10_a.yml 1_a.yml` becomes `1_a.yml 10_a.yml`). \throws IoError (missing input,
/// empty folder), InvalidInput (two files with the same stem).
std::vector<std::filesystem::path> expandProfileInputs(const std::vector<std::filesystem::path>& inputs);

/// Natural order of names: digit runs compare as numbers ("p2" < "p10"), letters case-insensitively
/// ("scan2" < "Scan3"); names equal but for case or leading zeros in byte order.
bool naturalLess(const std::string& a, const std::string& b);

/// Reads, pairs, checks and writes. \throws IoError, InvalidInput (messages name file and
/// line), DegenerateData never (the dataset is not solved here).
ImportReport importDataset(const ImportOptions& options);

}  // namespace spherecal::cell_io
