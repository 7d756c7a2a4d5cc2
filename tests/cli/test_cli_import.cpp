// SPDX-License-Identifier: BSD-3-Clause
// `spherecal import` end to end: a simulated cell written in each vendor's pose format and
// each profile format is imported, the poses compared with the originals and the dataset
// calibrated; every bad input exits 2 with one message naming file and line and leaves
// nothing behind (no output folder, no temporary folder).
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/calibration/measure.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/cell_io/profile_text.h"
#include "spherecal/cell_io/robot_program.h"
#include "support/run_cli.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using ::testing::Not;
using test::runCli;

using spherecal::test::q;

/// Everything in `dir` (names), to check that a failed import left nothing.
std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

struct Cell {
  SimulatedDataset sim;
  explicit Cell(unsigned seed) {
    SimConfig c = simPreset("paper");
    c.n_calibrate = 12;
    c.n_verify = 0;
    sim = simulate(c, seed);
  }
  std::size_t size() const { return sim.dataset.samples.size(); }
  cell_io::ProfileText profile(std::size_t i) const {
    cell_io::ProfileText p;
    for (const pcl::PointXYZI& pt : *sim.profiles[i]) {
      p.x.push_back(pt.x);
      p.y.push_back(pt.y);
      p.z.push_back(pt.z);
      p.intensity.push_back(pt.intensity);
      p.line.push_back(0);
    }
    return p;
  }
  std::vector<cell_io::RobotTarget> targets(PoseConvention c) const {
    std::vector<cell_io::RobotTarget> t;
    for (std::size_t i = 0; i < size(); ++i)
      t.push_back(cell_io::RobotTarget::fromPose("p" + std::to_string(i + 1), sim.dataset.samples[i].T_BE, c));
    return t;
  }
  /// Profiles p1..pN in `dir` as OpenCV YAML, JSON or CSV columns.
  void writeProfiles(const test::TempDir& dir, const std::string& ext) const {
    for (std::size_t i = 0; i < size(); ++i) {
      const cell_io::ProfileText p = profile(i);
      const std::string text = ext == "csv" ? cell_io::formatColumnsProfile(p, {"x", "y", "z", "intensity"}, ';')
                                            : cell_io::formatOpenCvProfile(p, "profile", ext == "json");
      dir.write("profiles/p" + std::to_string(i + 1) + "." + ext, text);
    }
  }
};

struct Format {
  std::string file;
  PoseConvention convention;
  std::string text;
  double length_tol, rotation_tol;  ///< from the decimals each writer keeps (test_cell_io_*)
};

TEST(CliImport, EveryPoseFormatAndProfileFormatRoundTripsAndCalibrates) {
  const Cell cell(11);
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const std::vector<Format> formats = {
      {"calib.ls", PoseConvention::Fanuc, cell_io::formatFanucLs(cell.targets(PoseConvention::Fanuc), "CALIB"),
       0.5e-3 * (1 + 1e-9), 3 * 0.5e-3 * kDeg + 1e-12},
      {"calib.mod", PoseConvention::Quaternion, cell_io::formatAbbRapid(cell.targets(PoseConvention::Quaternion), "Calib"),
       0.5e-3 * (1 + 1e-9), 8 * 0.5e-9 + 1e-12},
      {"calib.dat", PoseConvention::Kuka, cell_io::formatKukaDat(cell.targets(PoseConvention::Kuka), "CALIB"),
       0.5e-4 * (1 + 1e-9), 3 * 0.5e-5 * kDeg + 1e-12},
      {"poses.csv", PoseConvention::Staubli, cell_io::formatPoseCsv(cell.targets(PoseConvention::Staubli), PoseConvention::Staubli),
       1e-9, 1e-12},
  };
  const std::vector<std::string> profile_exts = {"yml", "json", "csv"};
  for (std::size_t k = 0; k < formats.size(); ++k) {
    const Format& f = formats[k];
    const std::string& ext = profile_exts[k % profile_exts.size()];
    SCOPED_TRACE(f.file + " + ." + ext);
    test::TempDir dir;
    cell.writeProfiles(dir, ext);
    const fs::path poses = dir.write(f.file, f.text);
    const std::string pairing = k % 2 ? "index" : "name";  // Fanuc by number (P[i] - pi); index: p2 < p10
    const auto run = runCli("import -q -o " + q(dir / "ds") + " --poses " + q(poses) + " --convention staubli --pair " +
                            pairing + " --setup eye-to-hand --radius 15 " + q(dir / "profiles"));
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_THAT(run.out, StartsWith("imported 12 samples"));
    const Dataset ds = loadDataset(dir / "ds" / "dataset.yaml");
    EXPECT_EQ(ds.convention, f.convention);
    EXPECT_EQ(ds.center_side, kSideAuto);
    ASSERT_EQ(ds.samples.size(), cell.size());
    for (std::size_t i = 0; i < cell.size(); ++i) {
      EXPECT_EQ(ds.samples[i].scan, "scans/p" + std::to_string(i + 1) + ".pcd");
      const Eigen::Isometry3d& want = cell.sim.dataset.samples[i].T_BE;
      EXPECT_LE((ds.samples[i].T_BE.translation() - want.translation()).cwiseAbs().maxCoeff(), f.length_tol);
      EXPECT_LE((ds.samples[i].T_BE.linear() - want.linear()).cwiseAbs().maxCoeff(), f.rotation_tol);
    }
    // The profile went through with its invalid (NaN) points and intensities.
    const Profile p = loadProfile(ds.samples[3].scan_path);
    EXPECT_EQ(p.points_in_file, cell.sim.profiles[3]->size());
    const auto cal = runCli("calibrate -q " + q(dir / "ds" / "dataset.yaml") + " -o " + q(dir / "r.yaml"));
    EXPECT_EQ(cal.exit_code, 0) << cal.err;
  }
}

// --- frames -------------------------------------------------------------------------------

/// A tool (T_E_TCP) and a user frame (T_B_U) of a cell, and their x,y,z,w,p,r for --tool.
struct CellFrames {
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity(), user = Eigen::Isometry3d::Identity();
  CellFrames() {
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    tool.translation() = Eigen::Vector3d(5, -10, 120);
    tool.linear() = (Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(10 * kDeg, Eigen::Vector3d::UnitX())).toRotationMatrix();
    user.translation() = Eigen::Vector3d(800, -200, 50);
    user.linear() = Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  static std::string values(const Eigen::Isometry3d& T, PoseConvention c) {
    const cell_io::RobotTarget t = cell_io::RobotTarget::fromPose("", T, c);
    std::string out;
    for (int k = 0; k < 3; ++k) out += (k ? "," : "") + std::to_string(t.position[k]);
    for (double v : t.rotation) out += "," + std::to_string(v);
    return out;
  }
  /// The cell's flange poses as the TCP of `tool` in `user` (what the controller records).
  std::vector<cell_io::RobotTarget> targets(const Cell& cell, PoseConvention c) const {
    std::vector<cell_io::RobotTarget> t;
    for (std::size_t i = 0; i < cell.size(); ++i)
      t.push_back(cell_io::RobotTarget::fromPose("p" + std::to_string(i + 1),
                                                user.inverse() * cell.sim.dataset.samples[i].T_BE * tool, c));
    return t;
  }
};

std::string replaceAll(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

/// The cell's profiles and its poses as a Fanuc listing of the TCP of UTOOL 4 in UFRAME 2, in
/// `dir`: the import arguments after `-o DIR` (eye-to-hand, R 15).
std::string writeTcpInUframe2(const Cell& cell, const CellFrames& f, const test::TempDir& dir) {
  cell.writeProfiles(dir, "yml");
  const std::string ls = replaceAll(cell_io::formatFanucLs(f.targets(cell, PoseConvention::Fanuc), "CALIB"),
                                    "UF : 0, UT : 0", "UF : 2, UT : 4");
  const fs::path poses = dir.write("calib.ls", ls);
  return " --poses " + q(poses) + " --setup eye-to-hand --radius 15 " + q(dir / "profiles");
}

TEST(CliImport, ConstantToolAndUserFrameGiveTheTcpsCalibrationAndTheFlangesOnceGiven) {
  // Fanuc positions of the TCP of UTOOL 4 in UFRAME 2: kept, the eye-to-hand calibration is
  // the scanner in UFRAME 2 and the sphere centre in the TCP frame; with --tool and
  // --user-frame the poses are the flange in the base and the calibration is the plain one.
  const Cell cell(11);
  const CellFrames f;
  test::TempDir dir;
  const std::string common = writeTcpInUframe2(cell, f, dir);
  const auto kept = runCli("import -q -o " + q(dir / "tcp") + common);
  ASSERT_EQ(kept.exit_code, 0) << kept.err;
  EXPECT_THAT(kept.out, HasSubstr("frames UTOOL 4 / UFRAME 2: 12 positions (P[1], P[2], P[3], P[4], ... P[12])"));
  EXPECT_THAT(kept.out, HasSubstr("poses are the TCP of UTOOL 4 in UFRAME 2"));
  const Dataset tcp = loadDataset(dir / "tcp" / "dataset.yaml");
  EXPECT_EQ(tcp.pose_tool, "UTOOL 4");
  EXPECT_EQ(tcp.pose_frame, "UFRAME 2");
  const auto removed = runCli("import -q -o " + q(dir / "flange") + common + " --tool " +
                              CellFrames::values(f.tool, PoseConvention::Fanuc) + " --user-frame " +
                              CellFrames::values(f.user, PoseConvention::Fanuc));
  ASSERT_EQ(removed.exit_code, 0) << removed.err;
  EXPECT_THAT(removed.out, HasSubstr("removed tool UTOOL 4 (--tool)"));
  EXPECT_THAT(removed.out, HasSubstr("poses are the flange in the base"));
  const Dataset flange = loadDataset(dir / "flange" / "dataset.yaml");
  EXPECT_TRUE(flange.pose_tool.empty() && flange.pose_frame.empty());
  // Fanuc keeps 3 decimals of mm and deg: the poses carry that rounding, through the lever of
  // the frames (|t_U| + |t_tool| + the cell's reach, < 2 m) for the angles.
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const double kRound = 0.5e-3, kLever = 2000;
  const double pose_tol = 3 * kRound + 3 * kRound * kDeg * kLever;
  for (std::size_t i = 0; i < cell.size(); ++i) {
    const Eigen::Isometry3d& want = cell.sim.dataset.samples[i].T_BE;
    EXPECT_LE((flange.samples[i].T_BE.translation() - want.translation()).norm(), pose_tol) << i;
  }
  const auto cal_tcp = runCli("calibrate -q --no-loo " + q(dir / "tcp" / "dataset.yaml") + " -o " + q(dir / "tcp.yaml"));
  ASSERT_EQ(cal_tcp.exit_code, 0) << cal_tcp.err;
  EXPECT_THAT(cal_tcp.out, HasSubstr("transform scanner -> UFRAME 2 (mm)"));
  EXPECT_THAT(cal_tcp.out, HasSubstr("sphere centre p_E in TCP of UTOOL 4"));
  const auto cal_flange = runCli("calibrate -q --no-loo " + q(dir / "flange" / "dataset.yaml") + " -o " + q(dir / "flange.yaml"));
  ASSERT_EQ(cal_flange.exit_code, 0) << cal_flange.err;
  EXPECT_THAT(cal_flange.out, HasSubstr("transform scanner -> base (mm)"));
  const auto report = runCli("report -q " + q(dir / "tcp.yaml") + " -o " + q(dir / "tcp.html"));
  ASSERT_EQ(report.exit_code, 0) << report.err;
  std::ifstream html_in(dir / "tcp.html");
  const std::string html((std::istreambuf_iterator<char>(html_in)), std::istreambuf_iterator<char>());
  EXPECT_THAT(html, HasSubstr("scanner &rarr; UFRAME 2 (T_BC)"));
  const CalibrationResult a = readResult(dir / "tcp.yaml"), b = readResult(dir / "flange.yaml");
  EXPECT_EQ(a.pose_tool, "UTOOL 4");
  EXPECT_EQ(a.pose_frame, "UFRAME 2");
  // The same calibration re-expressed: T_BC = T_BU T_UC and p_E = T_tool p_TCP, to the
  // rounding of one pose (the fits are the same; only the poses' decimals differ).
  const Eigen::Isometry3d T_BC_a = f.user * a.transform.rigidPart(), T_BC_b = b.transform.rigidPart();
  EXPECT_LE((T_BC_a.translation() - T_BC_b.translation()).norm(), pose_tol);
  EXPECT_LE((T_BC_a.linear() - T_BC_b.linear()).cwiseAbs().maxCoeff(), pose_tol / kLever);
  EXPECT_LE((f.tool * a.sphere_center - b.sphere_center).norm(), pose_tol);
}

TEST(CliImport, ApplyVerifyCheckAndReportNameTheTcpAndUserFrame) {
  // A result relative to the TCP of UTOOL 4 in UFRAME 2 is named so by every command
  // that shows it, and is refused on poses of another frame.
  const Cell cell(11);
  const CellFrames f;
  test::TempDir dir;
  const std::string common = writeTcpInUframe2(cell, f, dir);
  ASSERT_EQ(runCli("import -q -o " + q(dir / "tcp") + common).exit_code, 0);
  ASSERT_EQ(runCli("import -q -o " + q(dir / "flange") + common + " --tool " +
                   CellFrames::values(f.tool, PoseConvention::Fanuc) + " --user-frame " +
                   CellFrames::values(f.user, PoseConvention::Fanuc))
                .exit_code,
            0);
  const fs::path tcp = dir / "tcp" / "dataset.yaml", flange = dir / "flange" / "dataset.yaml";
  ASSERT_EQ(runCli("calibrate -q --no-loo " + q(tcp) + " -o " + q(dir / "tcp.yaml")).exit_code, 0);

  const auto apply = runCli("apply -q " + q(dir / "tcp.yaml") + " " + q(tcp) + " -o " + q(dir / "tcp.pcd"));
  ASSERT_EQ(apply.exit_code, 0) << apply.err;
  EXPECT_THAT(apply.out, HasSubstr("profiles, TCP of UTOOL 4 frame, mm"));
  const auto verify = runCli("verify -q " + q(dir / "tcp.yaml") + " " + q(tcp));
  ASSERT_EQ(verify.exit_code, 0) << verify.err;
  EXPECT_THAT(verify.out, HasSubstr("(scanner -> UFRAME 2, sphere centre in TCP of UTOOL 4):"));
  // A calibration relative to the TCP does not map flange poses (nor the reverse).
  for (const std::string& cmd : {"apply -q " + q(dir / "tcp.yaml") + " " + q(flange) + " -o " + q(dir / "bad.pcd"),
                                 "verify -q " + q(dir / "tcp.yaml") + " " + q(flange)}) {
    SCOPED_TRACE(cmd);
    const auto bad = runCli(cmd);
    EXPECT_EQ(bad.exit_code, 2);
    EXPECT_THAT(bad.err, HasSubstr("tcp.yaml: the calibration is relative to the TCP of UTOOL 4 in the UFRAME 2 "
                                   "(pose_tool / pose_frame), but "));
    EXPECT_THAT(bad.err, HasSubstr("'s poses are the flange in the base (poses.tool / poses.frame)"));
    EXPECT_EQ(test::lineCount(bad.err), 1) << bad.err;
    EXPECT_FALSE(fs::exists(dir / "bad.pcd"));
  }
  const auto check = runCli("check " + q(tcp));
  EXPECT_THAT(check.out, HasSubstr("poses: the TCP of UTOOL 4 in the UFRAME 2 (the manifest's poses.tool / poses.frame)"));
  EXPECT_THAT(check.out, HasSubstr("each principal axis of the TCP of UTOOL 4 frame"));
  EXPECT_THAT(check.out, HasSubstr("TCP of UTOOL 4 position spread"));
  EXPECT_THAT(check.out, Not(HasSubstr("flange")));
  const auto report = runCli("report -q " + q(dir / "tcp.yaml") + " --dataset " + q(tcp) + " -o " + q(dir / "tcp.html"));
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::string html = test::readText(dir / "tcp.html");
  EXPECT_THAT(html, HasSubstr("scanner &rarr; UFRAME 2 (T_BC)"));
  EXPECT_THAT(html, HasSubstr("sphere centre p_E in TCP of UTOOL 4 (mm)"));
  EXPECT_THAT(html, HasSubstr("Sphere centres in UFRAME 2"));
  EXPECT_THAT(html, HasSubstr("TCP of UTOOL 4 orientation spread (RMS about UFRAME 2 x, y, z"));
  EXPECT_THAT(html, HasSubstr("UFRAME 2 x (mm)"));
  EXPECT_THAT(html, Not(HasSubstr("robot base frame")));
}

TEST(CliImport, KukaFramesFromConfigDatAreRemoved) {
  // A KRL data list whose points' FDATs name TOOL_DATA[3] and BASE_DATA[1]; $config.dat
  // defines them: with --config the poses are the flange in the base, without, they are kept.
  const Cell cell(11);
  const CellFrames f;
  test::TempDir dir;
  cell.writeProfiles(dir, "csv");
  std::string dat = cell_io::formatKukaDat(f.targets(cell, PoseConvention::Kuka), "CALIB");
  for (std::size_t i = 1; i <= cell.size(); ++i) {
    const std::string decl = "DECL E6POS p" + std::to_string(i) + "=";
    const std::size_t at = dat.find(decl);
    ASSERT_NE(at, std::string::npos) << decl;
    const std::size_t eol = dat.find('\n', at);
    dat.insert(eol + 1, "DECL FDAT Fp" + std::to_string(i) + "={TOOL_NO 3,BASE_NO 1,IPO_FRAME #BASE,POINT2[] \" \"}\n");
  }
  dat = replaceAll(dat, "DECL E6POS p", "DECL E6POS Xp");
  const fs::path poses = dir.write("calib.dat", dat);
  auto krl = [](const Eigen::Isometry3d& T) {
    const std::string v = CellFrames::values(T, PoseConvention::Kuka);
    std::vector<std::string> n;
    std::stringstream in(v);
    for (std::string x; std::getline(in, x, ',');) n.push_back(x);
    return "{X " + n[0] + ",Y " + n[1] + ",Z " + n[2] + ",A " + n[3] + ",B " + n[4] + ",C " + n[5] + "}";
  };
  const fs::path config = dir.write("$config.dat", "DEFDAT $CONFIG\nDECL FRAME TOOL_DATA[16]\nTOOL_DATA[3]=" + krl(f.tool) +
                                                       "\nDECL FRAME BASE_DATA[32]\nBASE_DATA[1]=" + krl(f.user) + "\nENDDAT\n");
  const std::string common = " --poses " + q(poses) + " --pair name --setup eye-to-hand --radius 15 " + q(dir / "profiles");
  const auto kept = runCli("import -q -o " + q(dir / "kept") + common);
  ASSERT_EQ(kept.exit_code, 0) << kept.err;
  EXPECT_THAT(kept.out, HasSubstr("poses are the TCP of TOOL_DATA[3] in BASE_DATA[1]"));
  const auto run = runCli("import -q -o " + q(dir / "ds") + common + " --config " + q(config));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("removed tool TOOL_DATA[3] (line 3 of --config)"));
  EXPECT_THAT(run.out, HasSubstr("removed frame BASE_DATA[1] (line 5 of --config)"));
  EXPECT_THAT(run.out, HasSubstr("poses are the flange in the base"));
  const Dataset ds = loadDataset(dir / "ds" / "dataset.yaml");
  // std::to_string's 6 decimals of the frames, KUKA's 4 (mm) and 5 (deg) of the poses.
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const double tol = 3 * 0.5e-4 + 3 * 0.5e-5 * kDeg * 2000;
  for (std::size_t i = 0; i < cell.size(); ++i)
    EXPECT_LE((ds.samples[i].T_BE.translation() - cell.sim.dataset.samples[i].T_BE.translation()).norm(), tol) << i;
}

/// A valid cell of 3 profiles (CSV x,z) and a Fanuc program, for breaking one thing at a time.
struct Small {
  test::TempDir dir;
  Small() {
    for (int i = 1; i <= 3; ++i) {
      std::string csv = "x,z\n";
      for (int k = 0; k < 40; ++k) {
        const double a = 3.14159265358979323846 * (0.2 + 0.6 * k / 39.0);
        csv += std::to_string(10 * std::cos(a)) + "," + std::to_string(100 - 10 * std::sin(a)) + "\n";
      }
      dir.write("in/p" + std::to_string(i) + ".csv", csv);
    }
    std::vector<cell_io::RobotTarget> t;
    for (int i = 0; i < 3; ++i) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = Eigen::Vector3d(100.0 * i, 0, 500);
      t.push_back(cell_io::RobotTarget::fromPose("", T, PoseConvention::Fanuc));
    }
    dir.write("calib.ls", cell_io::formatFanucLs(t, "CALIB"));
  }
  fs::path poses = dir / "calib.ls";
  /// The import command; `profiles` empty: the folder in/.
  std::string args(const std::string& extra = "", const std::string& profiles = "") const {
    return "import -q -o " + q(dir / "out") + " --poses " + q(poses) + " --setup eye-in-hand --radius 12 --side -y " +
           extra + " " + (profiles.empty() ? q(dir / "in") : profiles);
  }
  void expectRefused(const test::CliRun& run, const std::string& message, const char* kind = "error") const {
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_THAT(run.err, StartsWith("spherecal: " + std::string(kind) + ": "));
    EXPECT_THAT(run.err, HasSubstr(message));
    EXPECT_EQ(test::lineCount(run.err), 1) << run.err;
    EXPECT_FALSE(fs::exists(dir / "out"));
    for (const std::string& name : listing(dir.path())) EXPECT_EQ(name.find(".import-"), std::string::npos) << name;
  }
};

TEST(CliImport, ValidSmallCellImports) {
  Small s;
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  EXPECT_EQ(ds.setup, Setup::EyeInHand);
  EXPECT_EQ(ds.center_side, Side::Minus);
  EXPECT_DOUBLE_EQ(ds.samples[2].T_BE.translation().x(), 200);
  EXPECT_EQ(loadProfile(ds.samples[0].scan_path).cloud->size(), 40u);
}

// --center X,Y,Z just before the profiles' folder (docs/import.md's synopsis puts options
// first): one value, not three that took the folder for a 4th. Bad values are named.
TEST(CliImport, CenterBeforeTheProfilesIsOneValue) {
  Small s;
  const auto run = runCli(s.args("--center 0,25,145"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  ASSERT_TRUE(ds.sphere_center.has_value());
  EXPECT_EQ(*ds.sphere_center, Eigen::Vector3d(0, 25, 145));
  Small bad;
  bad.expectRefused(runCli(bad.args("--center 0,25")), "--center: expected 3 numbers X,Y,Z, got '0,25'");
  bad.expectRefused(runCli(bad.args("--center 0,x,145")), "--center: 'x' is not a number (expected X,Y,Z)");
}

// A frame given by name that no position is of (a typo, another program's UTOOL) is refused
// naming the positions' frames: it was silently ignored. The same frame twice is refused too.
TEST(CliImport, ANamedFrameNoPositionIsOfIsRefused) {
  Small s;
  s.expectRefused(runCli(s.args("--tool 3=0,0,100,0,0,0")), "--tool utool 3=...: no position is of tool utool 3");
  Small twice;
  twice.expectRefused(runCli(twice.args("--tool tA=0,0,1,0,0,0 --tool ta=0,0,2,0,0,0")), "is given twice");
}

// A profile whose every point is nan (the sphere not seen) is imported, not refused: its scan
// then reads as a rejected sample with its reason, and the other profiles keep their pairing.
TEST(CliImport, AProfileWithoutAFinitePointIsKeptForCalibrateToReject) {
  Small s;
  std::string nan = "x,z\n";
  for (int k = 0; k < 40; ++k) nan += "nan,nan\n";
  s.dir.write("in/p2.csv", nan);
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  ASSERT_EQ(ds.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(ds.samples[2].T_BE.translation().x(), 200);
  const ScanProfile unseen = loadScanProfile(ds.samples[1].scan_path, 1.0);
  EXPECT_NE(unseen.unusable.find("no finite point"), std::string::npos) << unseen.unusable;
}

// -o DIR/ with a trailing slash: the folder DIR, new or empty (a new one read as a missing
// parent; an empty one failed after reading everything).
TEST(CliImport, AnOutputWithATrailingSlashIsTheFolder) {
  for (const bool exists : {false, true}) {
    SCOPED_TRACE(exists ? "empty folder" : "new folder");
    Small s;
    if (exists) fs::create_directories(s.dir / "out");
    std::string cmd = s.args();
    const std::string out = q(s.dir / "out");
    cmd.replace(cmd.find(out), out.size(), q((s.dir / "out").string() + "/"));
    const auto run = runCli(cmd);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_TRUE(fs::exists(s.dir / "out" / "dataset.yaml"));
  }
}

// The dataset reader's limits are checked on import's inputs, naming them: they were met when
// the written dataset was read back, and the message named import's temporary folder.
TEST(CliImport, LimitsAreCheckedOnTheInputsNotOnTheDatasetWritten) {
  Small big;
  std::string cmd = big.args();
  cmd.replace(cmd.find("--radius 12"), 11, "--radius 2000");
  big.expectRefused(runCli(cmd), "--radius: 2000 is above the plausible sphere radius of 1000");
  Small far;
  far.dir.write("poses.csv", "x,y,z,rx,ry,rz\n0.1,0,0.5,0,0,0\n5000,0,0.5,0,0,0\n0.3,0,0.5,0,0,0\n");
  far.poses = far.dir / "poses.csv";
  std::string ur = far.args("--convention ur --units m --profile-units mm");
  ur.replace(ur.find("--radius 12"), 11, "--radius 0.012");
  far.expectRefused(runCli(ur), "poses.csv:3: ");
  const auto run = runCli(ur);
  EXPECT_THAT(run.err, HasSubstr("is outside the plausible range +-1e+06 mm"));
  EXPECT_THAT(run.err, Not(HasSubstr(".import-")));
}

// A hidden file in the profiles' folder is no profile (it sorted first, and index pairing
// shifted every position by one).
TEST(CliImport, HiddenFilesInTheFolderAreNotProfiles) {
  Small s;
  fs::copy_file(s.dir / "in" / "p1.csv", s.dir / "in" / ".p0.csv");
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  ASSERT_EQ(ds.samples.size(), 3u);
  EXPECT_EQ(ds.samples[0].scan, "scans/p1.pcd");
}

TEST(CliImport, PairingByNameReportsPositionsWithoutProfile) {
  Small s;
  fs::remove(s.dir / "in/p2.csv");
  const auto run = runCli(s.args("--pair name"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("imported 2 samples"));
  EXPECT_THAT(run.out, HasSubstr("1 position without a profile was left out: P[2]"));
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  EXPECT_DOUBLE_EQ(ds.samples[1].T_BE.translation().x(), 200);  // p3 <-> P[3]
}

TEST(CliImport, ExplicitListInLexicalOrderPairsInNaturalOrder) {
  // `ball/*.yml` gives 10_x before 1_x; by index, 1_x must still take the first position.
  Small s;
  const std::vector<std::string> natural = {"1_x", "2_x", "10_x"};
  for (int i = 0; i < 3; ++i) fs::rename(s.dir / ("in/p" + std::to_string(i + 1) + ".csv"), s.dir / ("in/" + natural[i] + ".csv"));
  const std::string lexical = q(s.dir / "in/10_x.csv") + " " + q(s.dir / "in/1_x.csv") + " " + q(s.dir / "in/2_x.csv");
  const auto run = runCli(s.args("", lexical));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, StartsWith("imported 3 samples"));
  EXPECT_THAT(run.err, HasSubstr("profiles taken in natural name order, not the order given (1_x.csv sorts before 10_x.csv)"));
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  ASSERT_EQ(ds.samples.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    SCOPED_TRACE(natural[i]);
    EXPECT_EQ(ds.samples[i].scan, "scans/" + natural[i] + ".pcd");
    EXPECT_DOUBLE_EQ(ds.samples[i].T_BE.translation().x(), 100.0 * i);  // P[i+1] of calib.ls
  }
}

// Natural order is case-insensitive: scan1, scan2, Scan3 sorted by bytes as Scan3, scan1, scan2
// and Scan3 was silently paired with the first position.
TEST(CliImport, NaturalOrderOfProfilesIgnoresCase) {
  Small s;
  const std::vector<std::string> names = {"scan1", "scan2", "Scan3"};
  for (int i = 0; i < 3; ++i) fs::rename(s.dir / ("in/p" + std::to_string(i + 1) + ".csv"), s.dir / ("in/" + names[i] + ".csv"));
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  ASSERT_EQ(ds.samples.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(ds.samples[i].scan, "scans/" + names[i] + ".pcd") << i;
    EXPECT_DOUBLE_EQ(ds.samples[i].T_BE.translation().x(), 100.0 * i) << i;
  }
}

TEST(CliImport, HeaderlessPoseTextInTheConventionsColumnOrder) {
  Small s;
  s.poses = s.dir.write("poses.txt", "0 0 500 0 0 0\n100 0 500 0 0 90\n200 0 500 0 0 0\n");
  const auto run = runCli(s.args("--convention fanuc"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Dataset ds = loadDataset(s.dir / "out" / "dataset.yaml");
  EXPECT_EQ(ds.convention, PoseConvention::Fanuc);
  ASSERT_EQ(ds.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(ds.samples[2].T_BE.translation().x(), 200);
  EXPECT_DOUBLE_EQ(ds.samples[2].T_BE.translation().z(), 500);
  const Eigen::Matrix3d rz90 = Eigen::AngleAxisd(3.14159265358979323846 / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LE((ds.samples[1].T_BE.linear() - rz90).cwiseAbs().maxCoeff(), 1e-12);  // r is the 6th column
}

TEST(CliImport, PoseValuesAreWrittenAsTheSourceGaveThem) {
  // The rotation is not derived again from the matrix: -2.821 stays -2.821 (from the matrix it
  // reads -2.8209999999999997), and every value reads back to the same double.
  Small s;
  s.poses = s.dir.write("poses.txt", "0.1 0 500 -2.821 1.7 33.3\n100 0 500 0 0 90\n200.3 0 500 179.9 -0.01 0\n");
  const auto run = runCli(s.args("--convention fanuc"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string csv = test::readText(s.dir / "out" / "poses.csv");
  EXPECT_THAT(csv, HasSubstr("scans/p1.pcd,0.1,0,500,-2.821,1.7,33.3,calibrate\n")) << csv;
  EXPECT_THAT(csv, HasSubstr("scans/p3.pcd,200.3,0,500,179.9,-0.01,0,calibrate\n")) << csv;
}

TEST(CliImport, HeaderlessPoseTextOfTheWrongColumnCountIsRefused) {
  Small s;
  s.poses = s.dir.write("poses.txt", "0 0 500 0 0 0\n100 0 500 0 0 0\n200 0 500 0 0\n");
  s.expectRefused(runCli(s.args()),  // the default convention, quaternion: 7
                  "poses.txt:1: 6 fields, expected 7 (x,y,z,qw,qx,qy,qz of convention quaternion; the file has "
                  "no header row)");
  s.expectRefused(runCli(s.args("--convention fanuc")),
                  "poses.txt:3: 5 fields, expected 6 (x,y,z,w,p,r of convention fanuc; the file has no header row)");
}

TEST(CliImport, ProfilesOnlyWritesScansForFit) {
  // As docs/import.md does with the labelled set: CSV x,z,label -> PCDs, the sphere's label kept.
  test::TempDir dir;
  std::string csv;
  for (int k = 0; k < 60; ++k) {
    const double a = 3.14159265358979323846 * (0.2 + 0.6 * k / 59.0);
    csv += std::to_string(10 * std::cos(a)) + "," + std::to_string(100 - 10 * std::sin(a)) + ",1\n";
  }
  csv += "30,120,0\n31,120,0\n";
  dir.write("lab/16_1.csv", csv);
  const auto run = runCli("import -q --profiles-only -o " + q(dir / "out") + " --columns x,z,label --keep-label 1 " +
                          q(dir / "lab"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("60 points, 0 invalid, 2 of other labels left out"));
  EXPECT_EQ(listing(dir / "out"), std::vector<std::string>{"scans"});
  EXPECT_EQ(loadProfile(dir / "out" / "scans" / "16_1.pcd").cloud->size(), 60u);
  const auto fit = runCli("fit " + q(dir / "out" / "scans" / "16_1.pcd") + " --radius 12 --json");
  EXPECT_EQ(fit.exit_code, 0) << fit.err;
}

TEST(CliImport, MixedFramesAreRefusedWithThePositionsNamed) {
  Small s;
  std::ifstream in(s.poses);
  std::string ls((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t second = ls.find("P[2]{");
  ASSERT_NE(second, std::string::npos);
  ls = ls.substr(0, second) + replaceAll(ls.substr(second), "UF : 0, UT : 0", "UF : 0, UT : 2");
  ls = replaceAll(ls, "UF : 0, UT : 0", "UF : 0, UT : 1");
  s.poses = s.dir.write("mixed.ls", ls);
  s.expectRefused(runCli(s.args()), "mixed.ls: positions in different frames, which one calibration cannot mix: TCP of "
                                    "UTOOL 1 in the base: 1 position (P[1]); TCP of UTOOL 2 in the base: 2 positions "
                                    "(P[2], P[3])");
  s.expectRefused(runCli(s.args("--tool 0,0,100,0,0,0")),
                  "--tool gives one frame, but the positions are in several: UTOOL 1: 1 position (P[1]); UTOOL 2");
  s.expectRefused(runCli(s.args("--tool 0,0,100,0,0")), "--tool: 5 numbers, expected 6 (x,y,z,w,p,r of convention fanuc");
  // --list-poses names the frames found before the refusal.
  const auto list = runCli("import --list-poses --poses " + q(s.poses));
  EXPECT_EQ(list.exit_code, 2);
  EXPECT_THAT(list.out, HasSubstr("3 positions in "));
  EXPECT_THAT(list.out, HasSubstr("frames UTOOL 2 / UFRAME 0: 2 positions (P[2], P[3])"));
  EXPECT_THAT(list.err, HasSubstr("positions in different frames"));
}

/// A RAPID module of the three positions of Small, moved by `moves` (statements of PROC main).
std::string rapidModule(const std::string& moves) {
  const std::string v = ",[1,0,0,0],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n";
  return "MODULE CalibMod\n  CONST robtarget p10:=[[0,0,500]" + v + "  CONST robtarget p20:=[[100,0,500]" + v +
         "  CONST robtarget p30:=[[200,0,500]" + v + "  PROC main()\n" + moves + "  ENDPROC\nENDMODULE\n";
}

// RAPID names are case-insensitive: moves with tGrip\WObj:=wCell and TGRIP\WObj:=WCELL are
// one frame. Compared as written, these poses of the TCP were imported as the flange's (exit 0).
TEST(CliImport, RapidToolAndWorkObjectNamesAreCaseInsensitive) {
  Small s;
  s.poses = s.dir.write("cs.mod", rapidModule("    MoveJ p10, v1000, z50, tGrip\\WObj:=wCell;\n"
                                              "    MoveL p20, v100, fine, tgrip\\WObj:=wCell;\n"
                                              "    MoveL p30, v100, fine, tGrip\\WObj:=WCELL;\n"
                                              "    MoveL p10, v100, fine, TGRIP\\WObj:=WCELL;\n"));
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("frames tGrip / wCell: 3 positions (p10, p20, p30)"));
  EXPECT_THAT(run.out, HasSubstr("poses are the TCP of tGrip in wCell"));
  EXPECT_THAT(run.err + run.out, Not(HasSubstr("more than one tool")));
}

// MoveLDO and MoveJSync end with a signal's value and a procedure name after the Tool: the last
// argument read as the tool imported "high" as one, and with "1" or a string the TCP poses as
// the flange's (exit 0). Their Tool argument is read now.
TEST(CliImport, RapidMovesWithArgumentsAfterTheToolNameTheirTool) {
  for (const char* tail : {"doTrigger, high", "doTrigger, 1"}) {
    Small s;
    std::string moves;
    for (const char* p : {"p10", "p20", "p30"}) moves += std::string("    MoveLDO ") + p + ", v100, fine, tScanner, " + tail + ";\n";
    s.poses = s.dir.write("ldo.mod", rapidModule(moves));
    const auto run = runCli(s.args());
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_THAT(run.out, HasSubstr("poses are the TCP of tScanner in the base"));
  }
  Small s;
  s.poses = s.dir.write("sync.mod", rapidModule("    MoveJSync p10, v100, fine, tScanner, \"TrigScan\";\n"
                                                "    MoveJSync p20, v100, fine, tScanner, \"TrigScan\";\n"
                                                "    MoveJSync p30, v100, fine, tScanner, \"TrigScan\";\n"));
  const auto run = runCli(s.args());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("poses are the TCP of tScanner in the base"));
  Small bad;
  bad.poses = bad.dir.write("bad.mod", rapidModule("    MoveLDO p10, v100, fine, tScanner, doTrigger;\n"));
  bad.expectRefused(runCli(bad.args()), "bad.mod:6: MoveLDO: 5 arguments, expected 6 (ToPoint, Speed, Zone, Tool, Signal, Value)");
}

// A move of a million arguments (2 MB) is refused at once: a record per argument made 8.3
// million of them in 16.6 MB take 1.4 GB.
TEST(CliImport, ARapidMoveOfMillionsOfArgumentsIsRefused) {
  Small s;
  std::string moves = "    MoveL p10";
  for (int k = 0; k < 1000000; ++k) moves += ",p";
  s.poses = s.dir.write("hostile.mod", rapidModule(moves + ",tool0;\n"));
  s.expectRefused(runCli(s.args()), "hostile.mod:6: MoveL: more than 32 arguments (no motion instruction has as many)");
}

TEST(CliImport, BadInputsExitTwoNameFileAndLineAndWriteNothing) {
  {
    Small s;  // a pose line broken
    std::string ls = test::readText(s.dir / "calib.ls");
    ls.replace(ls.find("X = "), 4, "X = abc");
    s.dir.write("calib.ls", ls);
    s.expectRefused(runCli(s.args()), "calib.ls:32: P[1] X: 'abc0.000' is not a number");
  }
  {
    Small s;  // a profile line broken (line 8 of p2.csv)
    std::string csv = test::readText(s.dir / "in/p2.csv");
    std::size_t pos = 0;
    for (int i = 0; i < 7; ++i) pos = csv.find('\n', pos) + 1;
    csv.insert(pos, "1,2,3\n");
    s.dir.write("in/p2.csv", csv);
    s.expectRefused(runCli(s.args()), "p2.csv:8: 3 fields, expected 2 (x,z)");
  }
  {
    Small s;  // a profile with a NUL byte
    s.dir.write("in/p3.csv", std::string("x,z\n1,2\n\0", 9));
    s.expectRefused(runCli(s.args()), "p3.csv:3: NUL byte in profile");
  }
  {
    Small s;  // one profile more than positions
    s.dir.write("in/p4.csv", "x,z\n1,2\n");
    s.expectRefused(runCli(s.args()), "calib.ls: 3 positions for 4 profiles; pairing by index needs as many");
    s.expectRefused(runCli(s.args("--pair name")), "p4.csv: no position named 'p4' or numbered 4 in");
  }
  {
    Small s;  // a FIFO among the profiles
    ASSERT_EQ(::mkfifo((s.dir / "fifo.csv").c_str(), 0600), 0);
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --poses " + q(s.dir / "calib.ls") +
                           " --setup eye-in-hand --radius 12 " + q(s.dir / "in/p1.csv") + " " +
                           q(s.dir / "in/p2.csv") + " " + q(s.dir / "fifo.csv")),
                    "fifo.csv: cannot read profile: a FIFO");
  }
  {
    Small s;  // options
    s.expectRefused(runCli(s.args("--units m")), "--units m: fanuc-ls positions are in mm");
    s.expectRefused(runCli(s.args("--pair sorted")), "--pair: unknown pairing 'sorted'");
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --poses " + q(s.dir / "calib.ls") +
                           " --setup eye-in-hand --radius -1 " + q(s.dir / "in")),
                    "--radius: -1, expected a sphere radius > 0");
    s.expectRefused(runCli(s.args("--columns x,z,label")), "p1.csv:1: header has 2 columns, --columns names 3");
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --setup eye-in-hand --radius 12 " + q(s.dir / "in")),
                    "--poses: required (or --profiles-only", "usage error");
    // Options missing or excluding each other are usage errors, as CLI11's own (a review found
    // them written "spherecal: error: --output: required").
    s.expectRefused(runCli(s.args("--profiles-only")), "--profiles-only and --poses exclude each other", "usage error");
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --poses " + q(s.dir / "calib.ls") + " --radius 12 " +
                           q(s.dir / "in")),
                    "--setup: required", "usage error");
    // Left out, the radius is named as required (it read "--radius: 0, expected a sphere radius > 0").
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --poses " + q(s.dir / "calib.ls") +
                           " --setup eye-in-hand " + q(s.dir / "in")),
                    "--radius: required", "usage error");
    s.expectRefused(runCli("import -q --poses " + q(s.dir / "calib.ls") + " --setup eye-in-hand --radius 12 " +
                           q(s.dir / "in")),
                    "--output: required", "usage error");
    // A radius given as 0 is a bad value, not a missing option (formats.md's example).
    s.expectRefused(runCli("import -q -o " + q(s.dir / "out") + " --poses " + q(s.dir / "calib.ls") +
                           " --setup eye-in-hand --radius 0 " + q(s.dir / "in")),
                    "--radius: 0, expected a sphere radius > 0");
  }
  {
    Small s;  // an output folder that is not empty stays as it was
    s.dir.write("out/keep.txt", "mine");
    const auto run = runCli(s.args());
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_THAT(run.err, HasSubstr("out: folder exists and is not empty"));
    EXPECT_EQ(listing(s.dir / "out"), std::vector<std::string>{"keep.txt"});
  }
}

}  // namespace
}  // namespace spherecal
