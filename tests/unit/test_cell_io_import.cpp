// SPDX-License-Identifier: BSD-3-Clause
// importDataset (vendor/import.h): natural order, pairing by name and its ambiguities, units,
// labels, and that a failure leaves nothing behind.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/cell_io/import.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace spherecal::cell_io {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;
using test::invalidInputOf;

const std::string kArc = "x,z,label\n-5,10,1\n0,8,1\n5,10,1\n9,14,0\n";

ImportOptions options(const test::TempDir& dir, const std::string& poses_csv) {
  ImportOptions o;
  o.poses = dir.write("poses.csv", poses_csv);
  o.poses_format = RobotProgramFormat::PoseCsv;
  o.csv_convention = PoseConvention::Kuka;
  o.setup = Setup::EyeToHand;
  o.sphere_radius = 10;
  o.profiles = {dir / "in"};
  o.output = dir / "out";
  return o;
}

std::vector<std::string> names(const fs::path& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

TEST(VendorImport, NaturalOrder) {
  EXPECT_TRUE(naturalLess("p2", "p10"));
  EXPECT_FALSE(naturalLess("p10", "p2"));
  EXPECT_TRUE(naturalLess("p02", "p3"));
  EXPECT_TRUE(naturalLess("m_4_2", "m_4_10"));
  EXPECT_TRUE(naturalLess("a", "b"));
  // Case aside, as Windows Explorer sorts: byte order put Scan3 before scan1 and paired it with
  // the first position. Names equal but for case keep one order (a strict total order).
  EXPECT_TRUE(naturalLess("scan2.csv", "Scan3.csv"));
  EXPECT_TRUE(naturalLess("Scan1.csv", "scan2.csv"));
  EXPECT_TRUE(naturalLess("P9", "p10"));
  EXPECT_NE(naturalLess("p1", "P1"), naturalLess("P1", "p1"));
  EXPECT_NE(naturalLess("p01", "p1"), naturalLess("p1", "p01"));
  EXPECT_FALSE(naturalLess("p1", "p1"));
  test::TempDir dir;
  for (const char* f : {"p10.csv", "p2.csv", "p1.csv", "notes.md"}) dir.write(std::string("in/") + f, kArc);
  const auto files = expandProfileInputs({dir / "in"});
  ASSERT_EQ(files.size(), 3u);  // notes.md is not a profile
  EXPECT_EQ(files[0].filename(), "p1.csv");
  EXPECT_EQ(files[1].filename(), "p2.csv");
  EXPECT_EQ(files[2].filename(), "p10.csv");
  dir.write("other/p2.yml", "profile: [0, 0, 1]\n");
  EXPECT_THAT(invalidInputOf([&] { expandProfileInputs({dir / "in", dir / "other"}); }),
              HasSubstr("p2.yml: same file stem as"));
}

TEST(VendorImport, ExplicitFilesTakeTheFoldersNaturalOrder) {
  // A shell glob sorts lexically: 10_x before 1_x. Pairing by index must not follow it.
  test::TempDir dir;
  for (const char* f : {"1_x.csv", "2_x.csv", "10_x.csv"}) dir.write(std::string("in/") + f, kArc);
  const std::vector<fs::path> lexical = {dir / "in/10_x.csv", dir / "in/1_x.csv", dir / "in/2_x.csv"};
  const auto files = expandProfileInputs(lexical);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].filename(), "1_x.csv");
  EXPECT_EQ(files[1].filename(), "2_x.csv");
  EXPECT_EQ(files[2].filename(), "10_x.csv");
  // A folder and a file after it are one list in natural order too.
  dir.write("more/0_x.csv", kArc);
  EXPECT_EQ(expandProfileInputs({dir / "in", dir / "more/0_x.csv"})[0].filename(), "0_x.csv");

  ImportOptions o = options(dir, "x,y,z,a,b,c\n1,0,0,0,0,0\n2,0,0,0,0,0\n3,0,0,0,0,0\n");
  o.profile.columns.columns = {"x", "z", "label"};
  o.profiles = lexical;
  const ImportReport r = importDataset(o);
  EXPECT_THAT(r.notes, ElementsAre("profiles taken in natural name order, not the order given (1_x.csv sorts "
                                   "before 10_x.csv), and paired by index in that order"));
  const Dataset ds = loadDataset(r.manifest);
  ASSERT_EQ(ds.samples.size(), 3u);
  const std::vector<std::string> scans = {"scans/1_x.pcd", "scans/2_x.pcd", "scans/10_x.pcd"};
  for (std::size_t i = 0; i < scans.size(); ++i) {
    SCOPED_TRACE(scans[i]);
    EXPECT_EQ(ds.samples[i].scan, scans[i]);
    EXPECT_DOUBLE_EQ(ds.samples[i].T_BE.translation().x(), static_cast<double>(i + 1));  // 1_x <-> pose 1
  }
}

TEST(VendorImport, NoNoteWhenTheOrderGivenIsNaturalOrPairingIsByName) {
  test::TempDir dir;
  for (const char* f : {"1_x.csv", "2_x.csv", "10_x.csv"}) dir.write(std::string("in/") + f, kArc);
  const std::string poses = "name,x,y,z,a,b,c\n1,1,0,0,0,0,0\n2,2,0,0,0,0,0\n10,3,0,0,0,0,0\n";
  const std::vector<std::vector<fs::path>> natural = {
      {dir / "in"}, {dir / "in/1_x.csv", dir / "in/2_x.csv", dir / "in/10_x.csv"}};
  for (const std::vector<fs::path>& profiles : natural) {
    SCOPED_TRACE(profiles.front().string());
    ImportOptions o = options(dir, poses);
    o.profile.columns.columns = {"x", "z", "label"};
    o.profiles = profiles;
    EXPECT_THAT(importDataset(o).notes, ::testing::IsEmpty());
    fs::remove_all(dir / "out");
  }
  ImportOptions o = options(dir, poses);  // by name the order given cannot mis-pair
  o.profile.columns.columns = {"x", "z", "label"};
  o.profiles = {dir / "in/10_x.csv", dir / "in/1_x.csv", dir / "in/2_x.csv"};
  o.pairing = Pairing::Name;
  const ImportReport r = importDataset(o);
  EXPECT_THAT(r.notes, ::testing::IsEmpty());
  EXPECT_DOUBLE_EQ(loadDataset(r.manifest).samples[2].T_BE.translation().x(), 3);  // 10_x <-> 10
}

TEST(VendorImport, PairsByNameExactlyThenByNumberAndReportsUnusedPositions) {
  test::TempDir dir;
  dir.write("in/home.csv", kArc);
  dir.write("in/p3.csv", kArc);
  ImportOptions o = options(dir, "name,x,y,z,a,b,c\nXP3,3,0,0,0,0,0\napproach,9,9,9,0,0,0\nHOME,1,0,0,0,0,0\n");
  o.pairing = Pairing::Name;
  o.profile.columns.columns = {"x", "z", "label"};
  o.keep_label = 1;
  const ImportReport r = importDataset(o);
  EXPECT_EQ(r.samples, 2u);
  EXPECT_EQ(r.points, 6u);
  EXPECT_EQ(r.dropped_by_label, 2u);
  EXPECT_THAT(r.unused_poses, ElementsAre("approach"));
  const Dataset ds = loadDataset(r.manifest);
  EXPECT_EQ(ds.samples[0].scan, "scans/home.pcd");
  EXPECT_DOUBLE_EQ(ds.samples[0].T_BE.translation().x(), 1);  // HOME by name, not number
  EXPECT_DOUBLE_EQ(ds.samples[1].T_BE.translation().x(), 3);  // p3 <-> XP3 by number
  EXPECT_EQ(ds.convention, PoseConvention::Kuka);
}

// --- frames -------------------------------------------------------------------------------

Eigen::Isometry3d pose(double x, double y, double z, double rz_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  T.linear() = Eigen::AngleAxisd(rz_deg * 3.14159265358979323846 / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

TEST(VendorImport, MixedFramesAreConvertedWhenEveryFrameIsDefined) {
  // Two tools and a work object of the module itself: each robtarget becomes the flange in
  // the base, wobj * target * tool^-1 (the TCP of its tool in its work object).
  test::TempDir dir;
  for (int i = 1; i <= 3; ++i) dir.write("in/p" + std::to_string(i) + ".csv", kArc);
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  ImportOptions o = options(dir, "");
  o.poses = dir.write("cell.mod",
                      "MODULE Cell\n"
                      "  PERS tooldata tA:=[TRUE,[[0,0,100],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];\n"
                      "  PERS tooldata tB:=[TRUE,[[0,50,0],[0.707106781,0,0,0.707106781]],[1,[0,0,1],[1,0,0,0],0,0,0]];\n"
                      "  PERS wobjdata wT:=[FALSE,TRUE,\"\",[[1000,0,0],[1,0,0,0]],[[0,0,0],[1,0,0,0]]];\n"
                      "  CONST robtarget p1:=[[10,0,0],[1,0,0,0]" + v + ";\n"
                      "  CONST robtarget p2:=[[20,0,0],[1,0,0,0]" + v + ";\n"
                      "  CONST robtarget p3:=[[30,0,0],[1,0,0,0]" + v + ";\n"
                      "  PROC go()\n    MoveL p1, v100, fine, tA\\WObj:=wT;\n    MoveL p2, v100, fine, tB\\WObj:=wT;\n"
                      "    MoveJ p3, v100, fine, tool0;\n  ENDPROC\nENDMODULE\n");
  o.poses_format.reset();
  o.profile.columns.columns = {"x", "z", "label"};
  const ImportReport r = importDataset(o);
  EXPECT_THAT(r.removed, ElementsAre("frame wT (line 4 of the program)", "tool tA (line 2 of the program)",
                                     "tool tB (line 3 of the program)"));
  EXPECT_TRUE(r.tool.empty() && r.frame.empty());
  const Dataset ds = loadDataset(r.manifest);
  EXPECT_TRUE(ds.pose_tool.empty() && ds.pose_frame.empty());
  const Eigen::Isometry3d want[3] = {pose(1000, 0, 0, 0) * pose(10, 0, 0, 0) * pose(0, 0, 100, 0).inverse(),
                                     pose(1000, 0, 0, 0) * pose(20, 0, 0, 0) * pose(0, 50, 0, 90).inverse(),
                                     pose(30, 0, 0, 0)};
  // The module's 9 quaternion decimals: 0.5e-9 per component, over the tool's 50 mm lever.
  const double tol = 1e-9 * 100;
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    EXPECT_LE((ds.samples[i].T_BE.translation() - want[i].translation()).norm(), tol);
    EXPECT_LE((ds.samples[i].T_BE.linear() - want[i].linear()).cwiseAbs().maxCoeff(), tol);
  }
}

TEST(VendorImport, AStationaryToolIsRefusedAndInspectPosesSaysWhy) {
  test::TempDir dir;
  dir.write("in/p1.csv", kArc);
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  ImportOptions o = options(dir, "");
  o.poses = dir.write("fix.mod", "MODULE Fix\n  PERS tooldata tFix:=[FALSE,[[500,0,0],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];\n"
                                 "  CONST robtarget p1:=[[10,0,0],[1,0,0,0]" + v + ";\n"
                                 "  PROC go()\n    MoveL p1, v100, fine, tFix;\n  ENDPROC\nENDMODULE\n");
  o.poses_format.reset();
  o.profile.columns.columns = {"x", "z", "label"};
  const std::string why = "fix.mod:3: p1: tool tFix (line 2 of the program) cannot be kept or removed: robhold "
                          "FALSE: a stationary tool";
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr(why));
  EXPECT_FALSE(fs::exists(dir / "out"));
  const ImportReport listed = inspectPoses(o);
  EXPECT_EQ(listed.samples, 1u);
  EXPECT_THAT(listed.frames_found, ElementsAre("tFix / wobj0: 1 position (p1)"));
  EXPECT_THAT(listed.refusal, HasSubstr(why));
  o.keep_frames = true;  // not a constant frame of the flange either: the TCP does not move with it
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr(why));
}

TEST(VendorImport, FanucToolsGivenByNumberConvertMixedTools) {
  test::TempDir dir;
  for (int i = 1; i <= 2; ++i) dir.write("in/p" + std::to_string(i) + ".csv", kArc);
  const std::string xyzwpr = "\tX = 10.000 mm, Y = 0.000 mm, Z = 0.000 mm,\n\tW = 0.000 deg, P = 0.000 deg, R = 0.000 deg\n};\n";
  ImportOptions o = options(dir, "");
  o.poses = dir.write("two.ls", "/PROG TWO\n/MN\n/POS\nP[1]{\n   GP1:\n\tUF : 3, UT : 1,\n" + xyzwpr +
                                    "P[2]{\n   GP1:\n\tUF : 3, UT : 2,\n" + xyzwpr + "/END\n");
  o.poses_format.reset();
  o.profile.columns.columns = {"x", "z", "label"};
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }),
              HasSubstr("two.ls: positions in different frames, which one calibration cannot mix: TCP of UTOOL 1 in "
                        "UFRAME 3: 1 position (P[1]); TCP of UTOOL 2 in UFRAME 3: 1 position (P[2])"));
  EXPECT_FALSE(fs::exists(dir / "out"));
  o.named_tools = {{"1", {0, 0, 100, 0, 0, 0}}, {"UTOOL 2", {0, 0, 200, 0, 0, 0}}};
  const ImportReport r = importDataset(o);
  EXPECT_EQ(r.tool, "");
  EXPECT_EQ(r.frame, "UFRAME 3");  // the user frame stays: the result is relative to it
  const Dataset ds = loadDataset(r.manifest);
  EXPECT_EQ(ds.pose_frame, "UFRAME 3");
  EXPECT_LE((ds.samples[0].T_BE.translation() - Eigen::Vector3d(10, 0, -100)).norm(), 1e-12);
  EXPECT_LE((ds.samples[1].T_BE.translation() - Eigen::Vector3d(10, 0, -200)).norm(), 1e-12);
  o.output = dir / "out2";
  o.named_tools.clear();
  o.tool = {0, 0, 100, 0, 0};
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }),
              HasSubstr("--tool: 5 numbers, expected 6 (x,y,z,w,p,r of convention fanuc, the program's)"));
}

TEST(VendorImport, PairingErrorsLeaveNothing) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"name,x,y,z,a,b,c\nP3,0,0,0,0,0,0\nXP3,0,0,0,0,0,0\n", "positions P3 and XP3 of"},
      {"name,x,y,z,a,b,c\nP4,0,0,0,0,0,0\n", "p3.csv: no position named 'p3' or numbered 3"},
      {"name,x,y,z,a,b,c\nP3,0,0,0,0,0,0\n", "position P3 of"},  // claimed by p3 and q3
  };
  for (const auto& [poses, expected] : cases) {
    SCOPED_TRACE(poses);
    test::TempDir dir;
    dir.write("in/p3.csv", kArc);
    dir.write("in/q3.csv", kArc);
    ImportOptions o = options(dir, poses);
    o.pairing = Pairing::Name;
    o.profile.columns.columns = {"x", "z", "label"};
    EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr(expected));
    EXPECT_THAT(names(dir.path()), ElementsAre("in", "poses.csv"));
  }
}

TEST(VendorImport, UnitsCentreAndProfileScale) {
  test::TempDir dir;
  dir.write("in/a.csv", "x,z\n0.001,0.002\n0.003,0.004\n");
  ImportOptions o = options(dir, "x,y,z,a,b,c\n0.5,0,0,0,0,0\n");
  o.units = "m";
  o.sphere_radius = 0.015;
  o.sphere_center = Eigen::Vector3d(0.0031, 0, 0.15);
  o.profile_units = "m";
  o.side = Side::Minus;
  const fs::path manifest = importDataset(o).manifest;
  // Regression: the writer scaled mm to m by * 1e-3, so 0.0031 m (3.1 mm) went out as
  // 0.0031000000000000003; a value read in m must be written as the user wrote it.
  const std::string text = test::readText(manifest);
  EXPECT_THAT(text, HasSubstr("0.0031"));
  EXPECT_THAT(text, Not(HasSubstr("0000000")));
  const Dataset ds = loadDataset(manifest);
  EXPECT_EQ(ds.units, "m");
  EXPECT_DOUBLE_EQ(ds.sphere_radius, 15);  // loaded in mm
  EXPECT_EQ(ds.sphere_center->x(), 0.0031 * 1000);  // as the loader reads the user's own file
  EXPECT_DOUBLE_EQ(ds.sphere_center->z(), 150);
  EXPECT_DOUBLE_EQ(ds.samples[0].T_BE.translation().x(), 500);
  EXPECT_EQ(ds.center_side, Side::Minus);
  const Profile p = loadProfile(ds.samples[0].scan_path, ds.unit_scale);
  EXPECT_NEAR((*p.cloud)[1].z, 4.0, 1e-6);  // 0.004 m as float, read back in mm
  // Profiles in mm into a dataset in m are scaled down.
  test::TempDir dir2;
  dir2.write("in/a.csv", "x,z\n1,2\n3,4\n");
  ImportOptions o2 = options(dir2, "x,y,z,a,b,c\n0.5,0,0,0,0,0\n");
  o2.units = "m";
  o2.profile_units = "mm";
  o2.sphere_radius = 0.015;
  const Dataset ds2 = loadDataset(importDataset(o2).manifest);
  EXPECT_NEAR((*loadProfile(ds2.samples[0].scan_path, ds2.unit_scale).cloud)[1].z, 4.0, 1e-5);
}

TEST(VendorImport, OptionAndOutputErrors) {
  test::TempDir dir;
  dir.write("in/a.csv", "x,z\n1,2\n");
  ImportOptions o = options(dir, "x,y,z,a,b,c\n0,0,0,0,0,0\n");
  o.keep_label = 1;
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr("a.csv: a label is to be kept (keep_label) but the profile has no label column"));
  o.keep_label.reset();
  o.units = "inch";
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr("units: unknown units 'inch'"));
  o.units = "mm";
  o.sphere_center = Eigen::Vector3d(0, std::nan(""), 0);
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr("sphere_center: nan is not a sensible coordinate"));
  o.sphere_center.reset();
  o.output = dir / "missing" / "out";
  EXPECT_THROW(importDataset(o), IoError);
  o.output = dir / "in" / "a.csv";
  EXPECT_THROW(importDataset(o), IoError);
  o.output = dir / "out";
  o.poses_format.reset();
  o.poses = dir.write("poses.bin", "x");
  EXPECT_THAT(invalidInputOf([&] { importDataset(o); }), HasSubstr("poses.bin: cannot tell the pose format"));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace spherecal::cell_io
