// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Robot position lists as cells store them: Fanuc TP listings (`.ls`, /POS section),
/// ABB RAPID modules (`robtarget` declarations), KUKA KRL data lists (`E6POS`, `POS`,
/// `FRAME` declarations) and plain CSV. One grammar per format, shared by its reader and its
/// writer (the writers serve pose planners and the round-trip tests).
///
/// A target is the TCP of a tool in a user frame (Fanuc UT / UF of the position, ABB the tool
/// and work object of the moves that use the robtarget, KUKA TOOL_NO / BASE_NO of the point's
/// FDAT). RobotTarget::tool and ::frame name them as the program does ("UT 4", "tWeld",
/// "TOOL_DATA[1]"), empty when the file does not say; formats.md's T_BE is the flange (Fanuc
/// UT 0, ABB tool0, KUKA TOOL_NO 0) in the base (UF 0, wobj0, BASE_NO 0). RobotProgram also
/// holds the tools and frames the file defines (ABB tooldata / wobjdata, KUKA TOOL_DATA[n] /
/// BASE_DATA[n] of a $config.dat), with which import converts to T_BE (docs/import.md).
///
/// \code
///   using namespace spherecal::cell_io;
///   std::vector<RobotTarget> t = readRobotTargets("calib.ls", RobotProgramFormat::FanucLs);
///   Eigen::Isometry3d T_BE = t[0].pose();          // mm
///   std::string abb = formatAbbRapid(t, "Calib");  // the same poses as a RAPID module
/// \endcode
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/io/poses.h"

namespace spherecal::cell_io {

enum class RobotProgramFormat {
  FanucLs,   ///< Fanuc TP listing: P[i]{ GP1: UF, UT, X..Z mm, W, P, R deg }
  AbbRapid,  ///< RAPID: [CONST|PERS|VAR] robtarget name := [[x,y,z],[q1,q2,q3,q4],...];
  KukaDat,   ///< KRL: DECL E6POS|POS|FRAME name={X ..,Y ..,Z ..,A ..,B ..,C ..}
  PoseCsv,   ///< header row naming name (optional), x, y, z and a convention's rotation
             ///< columns; or no header: x, y, z and the rotation columns in that order
};

/// "fanuc-ls", "abb-rapid", "kuka-krl", "csv". \throws InvalidInput naming `what`.
RobotProgramFormat parseRobotProgramFormat(const std::string& name, const std::string& what);
std::string toString(RobotProgramFormat format);
/// From the file name: .ls; .mod, .modx, .prg, .sys; .dat, .src; .csv, .txt.
std::optional<RobotProgramFormat> robotProgramFormatFromPath(const std::filesystem::path& path);

/// One robot position of a program.
struct RobotTarget {
  std::string name;                ///< "P[3]", "p10", "XP3"; pairing by name uses it
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< x, y, z as written (mm for vendors)
  /// How `rotation` reads: Fanuc (w, p, r), Kuka (a, b, c) or Quaternion (q1..q4, ABB).
  PoseConvention convention = PoseConvention::Quaternion;
  std::vector<double> rotation;
  int line = 0;                    ///< 1-based line where it starts in its file (0: made here)
  /// The tool whose TCP the target is and the user frame / work object / base it is in, as the
  /// program names them ("UTOOL 4" / "UFRAME 1", "tWeld" / "wobj1", "TOOL_DATA[1]" / "BASE_DATA[2]");
  /// empty: the file does not say. isNullFrame() tells the flange and the base.
  std::string tool, frame;
  /// KUKA IPO_FRAME #TCP (external TCP: the tool stands in the cell, the base moves with the
  /// robot); the pose is then not a TCP in a frame and cannot be converted.
  bool external_tcp = false;

  /// T_BE in the file's length unit. \throws InvalidInput (bad rotation values).
  Eigen::Isometry3d pose() const;
  /// A target for `pose` written in `convention`.
  static RobotTarget fromPose(const std::string& name, const Eigen::Isometry3d& pose,
                              PoseConvention convention);
};

/// True for the names of the flange and of the robot base: "UTOOL 0", "UFRAME 0", "tool0", "wobj0",
/// "$NULLFRAME" (KUKA TOOL_NO 0 / BASE_NO 0); case-insensitive.
bool isNullFrame(const std::string& name);

/// A tool or user frame a program defines: ABB tooldata (tframe, T_E_TCP) and wobjdata
/// (uframe * oframe, T_B_W), KUKA TOOL_DATA[n] (T_E_TCP) and BASE_DATA[n] (T_B_W), in mm.
struct FrameDefinition {
  std::string name;   ///< as targets name it ("tWeld", "TOOL_DATA[1]")
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  int line = 0;
  /// Non-empty: why the frame cannot be used to convert (ABB tooldata robhold FALSE: a
  /// stationary tool; wobjdata moved by a mechanical unit, ufmec "ELM_X").
  std::string unusable;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// What a program file holds: its positions, the frames it defines and what the parser
/// skipped on purpose (one line each, for the user: joint positions, frame tables).
struct RobotProgram {
  std::vector<RobotTarget> targets;
  std::vector<FrameDefinition, Eigen::aligned_allocator<FrameDefinition>> tools, frames;
  std::vector<std::string> notes;
  const FrameDefinition* tool(const std::string& name) const;   ///< case-insensitive; null if absent
  const FrameDefinition* frame(const std::string& name) const;
};

/// Parsers of a whole file's text; `shown` names the file in messages (`shown:line: ...`).
/// \throws InvalidInput for anything malformed, absurd (|x| > kMaxAbsLength, |angle| >
/// kMaxAbsAngleDeg), non-finite or duplicated, and when the file holds no Cartesian position
/// at all. Joint positions (Fanuc J1.., RAPID jointtarget, KRL E6AXIS/AXIS) and unset RAPID
/// values (a zero quaternion) are skipped, with a note in RobotProgram::notes.
std::vector<RobotTarget> parseFanucLs(const std::string& text, const std::string& shown);
std::vector<RobotTarget> parseAbbRapid(const std::string& text, const std::string& shown);
std::vector<RobotTarget> parseKukaDat(const std::string& text, const std::string& shown);
/// `convention` names the rotation columns expected in the header (formats.md table). A file
/// whose first row is all numbers has no header: every row then holds exactly x, y, z and the
/// convention's rotation columns in formats.md's order (fanuc: `x y z w p r`, 6 numbers;
/// quaternion: 7; matrix: x, y, z, r11..r33, 12), named 1, 2, ... in file order; a row
/// of another count is refused (`file:line: 7 fields, expected 6 (x,y,z,w,p,r ...`).
std::vector<RobotTarget> parsePoseCsv(const std::string& text, const std::string& shown,
                                      PoseConvention convention);

/// Writers: a complete file each, readable by the parser above (and by the controller).
/// Targets in another convention are converted. Fanuc writes P[1..n] (3 decimals, the
/// controller's), CONFIG 'N U T, 0, 0, 0' (a planner must set the real one); ABB and KUKA keep
/// valid identifiers of the names (else p1.., XP1..).
std::string formatFanucLs(const std::vector<RobotTarget>& targets, const std::string& program);
std::string formatAbbRapid(const std::vector<RobotTarget>& targets, const std::string& module);
std::string formatKukaDat(const std::vector<RobotTarget>& targets, const std::string& module);
std::string formatPoseCsv(const std::vector<RobotTarget>& targets, PoseConvention convention);

/// The whole program: targets (as the parsers above), frame definitions, notes. With
/// `require_targets` false a file without positions is accepted (a KUKA $config.dat read for
/// its TOOL_DATA / BASE_DATA). \throws InvalidInput as the parsers.
RobotProgram parseRobotProgram(const std::string& text, const std::string& shown, RobotProgramFormat format,
                               PoseConvention csv_convention = PoseConvention::Quaternion,
                               bool require_targets = true);
RobotProgram readRobotProgram(const std::filesystem::path& path, RobotProgramFormat format,
                              PoseConvention csv_convention = PoseConvention::Quaternion,
                              bool require_targets = true);

/// Read and parse a file (readInputText's checks, then the format's parser).
std::vector<RobotTarget> readRobotTargets(const std::filesystem::path& path, RobotProgramFormat format,
                                          PoseConvention csv_convention = PoseConvention::Quaternion);

}  // namespace spherecal::cell_io
