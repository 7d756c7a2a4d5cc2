// SPDX-License-Identifier: BSD-3-Clause
// Robot position lists (vendor/robot_program.h): each vendor's Euler/quaternion definition
// against rotations composed here, write -> read round trips, and every bad-input case
// (message naming file and line).
#include <sys/stat.h>

#include <cmath>
#include <random>
#include <sstream>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/cell_io/robot_program.h"
#include "spherecal/cell_io/text_input.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace spherecal::cell_io {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kEps = 500 * std::numeric_limits<double>::epsilon();

Eigen::Matrix3d rot(double deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(deg * kDeg, axis).toRotationMatrix();
}
const Eigen::Vector3d kX = Eigen::Vector3d::UnitX(), kY = Eigen::Vector3d::UnitY(), kZ = Eigen::Vector3d::UnitZ();

using test::invalidInputOf;

std::string fanucPosition(int n, const std::string& gp1) {
  return "P[" + std::to_string(n) + "]{\n   GP1:\n\tUF : 0, UT : 0,\t\tCONFIG : 'N U T, 0, 0, -1',\n" + gp1 + "};\n";
}
const std::string kXyz = "\tX =   411.912  mm,\tY =   331.036  mm,\tZ =   331.032  mm,\n";
const std::string kWpr = "\tW =  -177.169 deg,\tP =    -1.812 deg,\tR =   176.443 deg\n";
std::string fanucProgram(const std::string& positions) {
  return "/PROG  CALIB\n/ATTR\nOWNER\t\t= MNEDITOR;\n/MN\n   1:J P[1] 100% FINE    ;\n/POS\n" + positions + "/END\n";
}

/// A program's notes, one a line.
std::string allNotes(const RobotProgram& p) {
  std::string out;
  for (const std::string& n : p.notes) out += n + "\n";
  return out;
}

// --- conventions, against each vendor's definition --------------------------------------

TEST(VendorFanuc, WprIsRzRyRxAsTheController) {
  // Fanuc: W, P, R about the fixed X, Y, Z axes in that order: R = Rz(r) Ry(p) Rx(w).
  const auto t = parseFanucLs(fanucProgram(fanucPosition(1, "\tX = 1 mm, Y = 2 mm, Z = 3 mm,\n\tW = 10 deg, P = 20 deg, R = 30 deg\n")), "a.ls");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].name, "P[1]");
  EXPECT_EQ(t[0].line, 7);
  const Eigen::Isometry3d T = t[0].pose();
  EXPECT_LT((T.linear() - rot(30, kZ) * rot(20, kY) * rot(10, kX)).cwiseAbs().maxCoeff(), kEps);
  EXPECT_EQ(T.translation(), Eigen::Vector3d(1, 2, 3));
}

TEST(VendorFanuc, ReadsTheHandEyeSyncLayout) {
  // As calib_0.ls: a comment in P[..], leading-dot numbers, an extended-axis group GP2.
  const std::string p = "P[2:\"sphere\"]{\n   GP1:\n\tUF : 0, UT : 0,\t\tCONFIG : 'N U T, 0, 0, 0',\n"
                        "\tX =  -333.868  mm,\tY =  1579.294  mm,\tZ =   356.614  mm,\n"
                        "\tW =  -175.389 deg,\tP =   -39.284 deg,\tR =     -.384 deg\n"
                        "   GP2:\n\tUF : 0, UT : 0,\t\n\tJ1=     6.378 deg\n};\n";
  const auto t = parseFanucLs(fanucProgram(p), "calib_0.ls");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].name, "P[2]");
  EXPECT_DOUBLE_EQ(t[0].rotation[2], -0.384);
  EXPECT_DOUBLE_EQ(t[0].position.x(), -333.868);
}

TEST(VendorKuka, AbcIsRzRyRx) {
  // KUKA: A about Z, then B about the new Y, then C about the new X: R = Rz(a) Ry(b) Rx(c).
  const auto t = parseKukaDat("DEFDAT X\nDECL E6POS XP1={X 1.5,Y -2,Z 3,A 30,B 20,C 10,S 6,T 27,E1 0.0}\nENDDAT\n", "x.dat");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].line, 2);
  EXPECT_LT((t[0].pose().linear() - rot(30, kZ) * rot(20, kY) * rot(10, kX)).cwiseAbs().maxCoeff(), kEps);
}

TEST(VendorKuka, FramePosArraysAndOtherStructures) {
  const std::string dat =
      "&ACCESS RVP\nDEFDAT  CAL\n;FOLD positions\nDECL GLOBAL FRAME f1={x 1,y 2,z 3,a 0,b 0,c 0} ; base\n"
      "DECL FDAT FP1={TOOL_NO 1,BASE_NO 0,IPO_FRAME #BASE,POINT2[] \" \"}\nDECL E6AXIS XHOME={A1 0,A2 -90}\n"
      "DECL POS p[2]\np[1]={X 4,Y 5,Z 6,A 90,B 0,C 0}\nDECL POS XP2={X 7,Y 8,Z 9,A 0,B 90,C 0}\n"
      "$BASE={X 0,Y 0,Z 0,A 0,B 0,C 0}\nPTP {X 1,Y 2,Z 3,A 0,B 0,C 0}\nENDDAT\n";
  const auto t = parseKukaDat(dat, "cal.dat");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].name, "f1");
  EXPECT_EQ(t[1].name, "p[1]");
  EXPECT_EQ(t[2].name, "XP2");
  EXPECT_LT((t[1].pose().linear() - rot(90, kZ)).cwiseAbs().maxCoeff(), kEps);
}

// KRL aggregates may name their type: {POS: X 100, ...}. The prefix was read as the first key
// ("no X component"), and {AXIS: A1 0, ...} was skipped without the joint position note.
TEST(VendorKuka, AggregatesMayNameTheirType) {
  const RobotProgram p = parseRobotProgram(
      "DEFDAT T\nDECL GLOBAL FRAME tA={FRAME: X 0,Y 0,Z 220,A 0,B 0,C 0}\n"
      "DECL AXIS HOME={AXIS: A1 0,A2 -90,A3 90,A4 0,A5 0,A6 0}\nDECL E6AXIS XH={ E6AXIS :A1 0,A2 -90}\n"
      "DECL POS P1={POS: X 100,Y 0,Z 0,A 0,B 0,C 0,S 2,T 10}\nDECL E6POS XP1={E6POS: X 1,Y 2,Z 3,A 4,B 5,C 6}\n"
      "XP2={E6POS: X 7,Y 8,Z 9,A 0,B 0,C 0}\nENDDAT\n",
      "t.dat", RobotProgramFormat::KukaDat);
  ASSERT_EQ(p.targets.size(), 4u);
  EXPECT_EQ(p.targets[0].name, "tA");
  EXPECT_EQ(p.targets[0].position, Eigen::Vector3d(0, 0, 220));
  EXPECT_EQ(p.targets[1].name, "P1");
  EXPECT_EQ(p.targets[1].line, 5);
  EXPECT_EQ(p.targets[1].position, Eigen::Vector3d(100, 0, 0));
  EXPECT_EQ(p.targets[2].position, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(p.targets[3].name, "XP2");
  EXPECT_THAT(allNotes(p), HasSubstr("2 joint positions (E6AXIS/AXIS) skipped"));
  EXPECT_THAT(invalidInputOf([] { parseKukaDat("DEFDAT T\nDECL POS P1={E6POS: X 1,Y 2,Z 3,A 0,B 0,C 0}\nENDDAT\n", "t.dat"); }),
              HasSubstr("t.dat:2: P1: declared POS, but its value is of type E6POS ({E6POS: ...})"));
  EXPECT_THAT(invalidInputOf([] { parseKukaDat("DEFDAT T\nDECL E6POS XP1={AXIS: A1 0,A2 1}\nENDDAT\n", "t.dat"); }),
              HasSubstr("t.dat:2: XP1: declared E6POS, but its value is of type AXIS ({AXIS: ...})"));
}

// In a .src routine, xTmp={X 0,...} is an assignment (run again in a FOR loop), not a taught
// point: it was read as one, and the second refused as "position xTmp defined twice".
TEST(VendorKuka, AssignmentsInARoutineBodyAreNoPositions) {
  const std::string src =
      "&ACCESS RVP\nDEF calib( )\n;FOLD INI;%{PE}\n  BAS (#INITMOV,0 )\n;ENDFOLD (INI)\nDECL E6POS xTmp\n"
      "xTmp={X 0,Y 0,Z 0,A 0,B 0,C 0}\nPTP {A1 0,A2 -90,A3 90,A4 0,A5 0,A6 0}\n$BASE={X 0,Y 0,Z 0,A 0,B 0,C 0}\n"
      "LIN {X 100,Y 200,Z 300,A 0,B 90,C 0} C_DIS\nFOR I=1 TO 3\n  xTmp={X 10,Y 20,Z 30,A 0,B 90,C 0}\n  LIN xTmp\n"
      "ENDFOR\nEND\n";
  EXPECT_THAT(invalidInputOf([&] { parseKukaDat(src, "calib.src"); }), HasSubstr("calib.src: KRL: no Cartesian position"));
  const RobotProgram p = parseRobotProgram(src, "calib.src", RobotProgramFormat::KukaDat, PoseConvention::Kuka, false);
  EXPECT_TRUE(p.targets.empty());
  EXPECT_THAT(allNotes(p), HasSubstr("2 assignments in routine bodies (NAME={...} without a type) skipped"));
  // Declared positions of a routine and of a function are read, and so are a data list's.
  const auto t = parseKukaDat("GLOBAL DEF a()\nDECL E6POS p1={X 1,Y 2,Z 3,A 0,B 0,C 0}\np1={X 5,Y 2,Z 3,A 0,B 0,C 0}\n"
                              "END\nDEFFCT INT f()\nf1={X 1,Y 2,Z 3,A 0,B 0,C 0}\nENDFCT\n"
                              "DEFDAT D\nq[1]={X 4,Y 5,Z 6,A 0,B 0,C 0}\nq2={X 7,Y 8,Z 9,A 0,B 0,C 0}\nENDDAT\n",
                              "a.src");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].name, "p1");
  EXPECT_EQ(t[0].position.x(), 1);
  EXPECT_EQ(t[1].name, "q[1]");
  EXPECT_EQ(t[2].name, "q2");
}

TEST(VendorFanuc, FramesRxKeysExtraGroupsAndJointPositionsAsControllersWriteThem) {
  // A position with a tool and user frame, RX..RR keys, E1 in GP1 and groups GP2..GP4 (a
  // cell with a rail and positioners), then a joint position: the first is read with its
  // frames, the second skipped with a note.
  const std::string gp = "   GP2:\n\tUF : 1, UT : 4,\t\n\tJ1=     0.000  mm\n   GP3:\n\tUF : 1, UT : 4,\t\n\tJ1= 2 deg\n";
  const std::string p1 = "P[1:\"approach\"]{\n   GP1:\n\tUF : 1, UT : 4,\t\tCONFIG : 'N U T, 0, 0, 0',\n"
                         "\tRX =   10.000  mm,\tRY =  -20.500  mm,\tRZ =   30.000  mm,\n"
                         "\tRW =   90.000 deg,\tRP =      .000 deg,\tRR =     .000 deg,\n\tE1=  -345.000  mm\n" + gp + "};\n";
  const std::string p2 = "P[2]{\n   GP1:\n\tUF : 1, UT : 4,\n\tJ1=  1.0 deg,\tJ2= 2.0 deg,\tJ3= 3.0 deg,\n"
                         "\tJ4=  1.0 deg,\tJ5= 2.0 deg,\tJ6= 3.0 deg\n};\n";
  const RobotProgram p = parseRobotProgram(fanucProgram(p1 + p2), "a.ls", RobotProgramFormat::FanucLs);
  ASSERT_EQ(p.targets.size(), 1u);
  EXPECT_EQ(p.targets[0].name, "P[1]");
  EXPECT_EQ(p.targets[0].tool, "UTOOL 4");
  EXPECT_EQ(p.targets[0].frame, "UFRAME 1");
  EXPECT_EQ(p.targets[0].position, Eigen::Vector3d(10, -20.5, 30));
  EXPECT_LT((p.targets[0].pose().linear() - rot(90, kX)).cwiseAbs().maxCoeff(), kEps);
  ASSERT_EQ(p.notes.size(), 2u);
  EXPECT_THAT(p.notes[0], HasSubstr("1 joint position (J1..) skipped: P[2]"));
  EXPECT_THAT(p.notes[1], HasSubstr("RX..RR read as X..R"));
  EXPECT_TRUE(isNullFrame("UTOOL 0") && isNullFrame("uframe 0") && isNullFrame("TOOL0") && isNullFrame("$NULLFRAME"));
  EXPECT_FALSE(isNullFrame("UTOOL 4") || isNullFrame("tool1") || isNullFrame(""));
}

TEST(VendorAbb, ArraysSizedByConstantsMultiLineCommentedOutAndTheFramesOfTheMoves) {
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  const std::string mod =
      "MODULE Cell\n"                                                                   // 1
      "  LOCAL CONST num nPts := 2;\n"                                                  // 2
      "  ! CONST robtarget pOld:=[[1,2,3],[1,0,0,0]" + v + ";\n"                        // 3
      "  PERS robtarget pArr{nPts} :=\n"                                                // 4
      "  [\n"                                                                           // 5
      "    [[10,0,0],[1,0,0,0]" + v + ",\n"                                             // 6
      "    [[20,0,0],[0.707106781,0,0,0.707106781]" + v + "\n"                          // 7
      "  ];\n"                                                                          // 8
      "  PERS robtarget pSlots{3}:=[[[30,0,0],[1,0,0,0]" + v + ",[[0,0,0],[0,0,0,0]" + v + ",[[0,0,0],[0,0,0,0]" + v + "];\n"  // 9
      "  CONST robtarget pOne:=\n    [[1,2,3],\n     [1,0,0,0]" + v + ";\n"           // 10-12
      "  CONST jointtarget jHome:=[[0,0,0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n"          // 13
      "  PERS tooldata tScan:=[TRUE,[[0,0,120],[1,0,0,0]],[1.5,[0,0,50],[1,0,0,0],0,0,0]];\n"  // 14
      "  PERS wobjdata wCell:=[FALSE,TRUE,\"\",[[1000,0,0],[0.707106781,0,0,0.707106781]],[[0,50,0],[1,0,0,0]]];\n"  // 15
      "  PERS robtarget pRead:=[[5,0,0],[1,0,0,0]" + v + ";\n"                         // 16
      "  CONST robtarget pOff:=[[6,0,0],[1,0,0,0]" + v + ";\n"                         // 17
      "  PROC run()\n"
      "    FOR i FROM 1 TO nPts DO\n      MoveL pArr{i}, v100, fine, tScan\\WObj:=wCell;\n    ENDFOR\n"
      "    MoveJ pOne, v100, z10, tScan\\WObj:=wCell;\n"
      "    pRead := CRobT(\\Tool:=tScan\\WObj:=wCell);\n    MoveL Offs(pOff, 0, 0, 10), v100, fine, tScan\\WObj:=wCell;\n"
      "    ! MoveJ pOne, v100, z10, tool0;\n"
      "  ENDPROC\nENDMODULE\n";
  const RobotProgram p = parseRobotProgram(mod, "cell.mod", RobotProgramFormat::AbbRapid);
  ASSERT_EQ(p.targets.size(), 6u);
  EXPECT_EQ(p.targets[0].name, "pArr{1}");
  EXPECT_EQ(p.targets[0].line, 6);
  EXPECT_EQ(p.targets[1].name, "pArr{2}");
  EXPECT_EQ(p.targets[1].line, 7);
  EXPECT_EQ(p.targets[1].position, Eigen::Vector3d(20, 0, 0));
  EXPECT_EQ(p.targets[2].name, "pSlots{1}");
  EXPECT_EQ(p.targets[3].name, "pOne");
  EXPECT_EQ(p.targets[3].line, 10);
  for (int k : {0, 1, 3, 4, 5}) {  // pRead through CRobT, pOff through Offs
    EXPECT_EQ(p.targets[k].tool, "tScan") << k;
    EXPECT_EQ(p.targets[k].frame, "wCell") << k;
  }
  EXPECT_EQ(p.targets[2].tool, "");  // moved by no instruction of the module
  ASSERT_NE(p.tool("TSCAN"), nullptr);
  EXPECT_EQ(p.tool("tScan")->line, 14);
  EXPECT_LT((p.tool("tScan")->pose.translation() - Eigen::Vector3d(0, 0, 120)).norm(), kEps);
  ASSERT_NE(p.frame("wCell"), nullptr);
  // uframe * oframe: oframe's (0, 50, 0) turned by the uframe's Rz(90) -> (-50, 0, 0).
  EXPECT_LT((p.frame("wCell")->pose.translation() - Eigen::Vector3d(950, 0, 0)).norm(), 1e-6);
  EXPECT_TRUE(p.frame("wCell")->unusable.empty());
  const std::string notes = allNotes(p);
  EXPECT_THAT(notes, HasSubstr("2 robtarget values with a zero quaternion (never assigned) skipped: pSlots{2}, pSlots{3}"));
  EXPECT_THAT(notes, HasSubstr("1 jointtarget value skipped"));
  EXPECT_THAT(notes, HasSubstr("1 robtarget is used by no move of this module (tool and work object unstated): pSlots{1}"));
}

// A tool declared in another module (tooldata in the system module, the usual set-up) is
// still the move's tool: before, such targets read as unstated, so TCP poses went into the
// calibration as flange poses without a word. Speed and zone data are not taken for one.
TEST(VendorAbb, AToolDeclaredInAnotherModuleIsTheMovesTool) {
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  const std::string mod =
      "MODULE Cell\n"
      "  CONST robtarget p1:=[[1,2,3],[1,0,0,0]" + v + ";\n"
      "  CONST robtarget p2:=[[4,5,6],[1,0,0,0]" + v + ";\n"
      "  CONST robtarget p3:=[[7,8,9],[1,0,0,0]" + v + ";\n"
      "  PROC run()\n"
      "    MoveL p1, v100, fine, tGrip;\n"
      "    MoveJ p2, v1000, z10, tGrip \\TLoad:=load1;\n"
      "  ENDPROC\nENDMODULE\n";
  const RobotProgram p = parseRobotProgram(mod, "cell.mod", RobotProgramFormat::AbbRapid);
  ASSERT_EQ(p.targets.size(), 3u);
  EXPECT_EQ(p.targets[0].tool, "tGrip");
  EXPECT_EQ(p.targets[0].frame, "wobj0");
  EXPECT_EQ(p.targets[1].tool, "tGrip");
  EXPECT_EQ(p.targets[2].tool, "");  // moved by no instruction of the module
}

// The tool is the Tool argument of each instruction's layout, not the last argument: MoveLDO's
// last is the signal's value ("high" was taken for the tool), MoveJSync's the procedure name
// (the tool was dropped and the TCP poses read as the flange's). A call of anything else only
// gives a tool it certainly names (\WObj:=, a tooldata of the module), else a note.
TEST(VendorAbb, EachMoveInstructionsToolIsItsToolArgument) {
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  std::string mod = "MODULE Cell\n  VAR robtarget pFound;\n";
  for (int i = 1; i <= 15; ++i)
    mod += "  CONST robtarget p" + std::to_string(i) + ":=[[" + std::to_string(i) + ",0,0],[1,0,0,0]" + v + ";\n";
  mod +=
      "  PROC run()\n"
      "    MoveLDO p1, v100, fine, tScanner, doTrigger, high;\n"
      "    MoveJDO p2, v100, fine \\Inpos:=inpos50, tScanner, doTrigger, 1;\n"
      "    MoveJSync p3, v100, fine, tScanner, \"TrigScan\";\n"
      "    MoveCDO p4, p5, v100 \\T:=3, z10, tScanner\\WObj:=wCell, doTrigger, 1;\n"
      "    MoveL \\Conc, p6 \\ID:=10, v100 \\V:=120, fine, tScanner \\TLoad:=load1;\n"
      "    TriggL p7, v500, trigg1 \\T2:=trigg2, z10, tScanner;\n"
      "    SearchL \\Stop, di1, pFound, p8, v100, tScanner;\n"
      "    MoveLAO p9, v100, z10, tScanner, aoSpeed, 5.5;\n"
      "    ArcL p10, v100, seam1, weld1 \\Weave:=weave1, z10, tScanner;\n"
      "    ArcL \\On, p11, v100, seam1, weld1, weave1, z10, tScanner;\n"
      "    MoveL ToPoint:=p12, Speed:=v100, Zone:=fine, Tool:=tScanner;\n"
      "    MoveSafe p13, v100;\n"
      "    MovePick p14, tScanner\\WObj:=wCell;\n"
      "    MoveCSync p15, p13, v100, fine, tScanner, \"Scan\";\n"
      "  ENDPROC\nENDMODULE\n";
  const RobotProgram p = parseRobotProgram(mod, "cell.mod", RobotProgramFormat::AbbRapid);
  ASSERT_EQ(p.targets.size(), 15u);
  for (const RobotTarget& t : p.targets) {
    const bool in_cell = t.name == "p4" || t.name == "p5" || t.name == "p14";
    EXPECT_EQ(t.tool, "tScanner") << t.name;
    EXPECT_EQ(t.frame, in_cell ? "wCell" : "wobj0") << t.name;
  }
  EXPECT_THAT(allNotes(p), Not(HasSubstr("cannot tell")));
  // Moved only by a call whose tool cannot be told: unstated, and said so.
  const RobotProgram u = parseRobotProgram(
      "MODULE Cell\n  CONST robtarget p1:=[[1,0,0],[1,0,0,0]" + v + ";\n  CONST robtarget p2:=[[2,0,0],[1,0,0,0]" + v +
          ";\n  PROC run()\n    MoveSafe p1, v100;\n    MoveL p2, v100, fine, tool0;\n  ENDPROC\nENDMODULE\n",
      "cell.mod", RobotProgramFormat::AbbRapid);
  EXPECT_EQ(u.targets[0].tool, "");
  EXPECT_EQ(u.targets[1].tool, "tool0");
  EXPECT_THAT(allNotes(u), HasSubstr("1 robtarget is moved only by calls whose tool spherecal cannot tell (MoveSafe "
                                     "(line 5): not a motion instruction whose arguments it knows, no \\WObj:= and no "
                                     "tooldata of the module named; tool and work object unstated): p1"));
}

// RAPID names are case-insensitive: tGrip and TGRIP are one tool. Compared as written, a
// module moving its targets with both left their frames unstated (read as the flange in the
// base) or refused them as three frames.
TEST(VendorAbb, ToolAndWorkObjectNamesAreCaseInsensitiveAndKeepTheirFirstSpelling) {
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  const std::string head = "MODULE Cell\n  CONST robtarget p10:=[[1,2,3],[1,0,0,0]" + v +
                           ";\n  CONST robtarget p20:=[[4,5,6],[1,0,0,0]" + v +
                           ";\n  CONST robtarget p30:=[[7,8,9],[1,0,0,0]" + v + ";\n  PROC run()\n";
  const std::string both = head +
                           "    MoveJ p10, v1000, z50, tGrip\\WObj:=wCell;\n    MoveL p20, v100, fine, tGrip\\WObj:=wCell;\n"
                           "    MoveL p30, v100, fine, tGrip\\WObj:=wCell;\n  ENDPROC\n  PROC back()\n"
                           "    MoveL p10, v100, fine, TGRIP\\WObj:=WCELL;\n    MoveL p20, v100, fine, tgrip\\WObj:=wcell;\n"
                           "    MoveL p30, v100, fine, TGRIP\\WObj:=wCell;\n  ENDPROC\nENDMODULE\n";
  const std::string each = head +
                           "    MoveJ p10, v1000, z50, tGrip\\WObj:=wCell;\n    MoveL p20, v100, fine, tgrip\\WObj:=wCell;\n"
                           "    MoveL p30, v100, fine, tGrip\\WObj:=WCELL;\n  ENDPROC\nENDMODULE\n";
  for (const std::string& mod : {both, each}) {
    SCOPED_TRACE(mod);
    const RobotProgram p = parseRobotProgram(mod, "cell.mod", RobotProgramFormat::AbbRapid);
    ASSERT_EQ(p.targets.size(), 3u);
    for (const RobotTarget& t : p.targets) {
      EXPECT_EQ(t.tool, "tGrip") << t.name;
      EXPECT_EQ(t.frame, "wCell") << t.name;
    }
    EXPECT_THAT(allNotes(p), Not(HasSubstr("more than one tool")));
  }
  // A tooldata declared in the module gives the spelling, whatever case the moves use.
  const std::string declared = "MODULE Cell\n  PERS tooldata TScan:=[TRUE,[[0,0,120],[1,0,0,0]],[1.5,[0,0,50],[1,0,0,0],0,0,0]];\n" +
                               head.substr(std::string("MODULE Cell\n").size()) +
                               "    MoveL p10, v100, fine, tscan;\n    MoveL p20, v100, fine, TSCAN\\WObj:=WOBJ0;\n"
                               "    MoveL p30, v100, fine, TScan;\n  ENDPROC\nENDMODULE\n";
  const RobotProgram d = parseRobotProgram(declared, "cell.mod", RobotProgramFormat::AbbRapid);
  ASSERT_EQ(d.targets.size(), 3u);
  for (const RobotTarget& t : d.targets) {
    EXPECT_EQ(t.tool, "TScan") << t.name;
    EXPECT_EQ(toLowerAscii(t.frame), "wobj0") << t.name;
  }
}

// A routine named Move* (PROC MoveToScan()) was taken for the instruction of the statement it
// heads, and the first move of its body was lost: p10 read as moved by nothing.
TEST(VendorAbb, AMoveAfterARoutineHeaderNamedMoveIsRead) {
  const std::string v = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]";
  const RobotProgram p = parseRobotProgram(
      "MODULE Cell\n  CONST robtarget p10:=[[1,0,0],[1,0,0,0]" + v + ";\n  CONST robtarget p20:=[[2,0,0],[1,0,0,0]" + v +
          ";\n  PROC MoveToScan()\n    MoveL p10, v100, fine, tGrip\\WObj:=wCell;\n  ENDPROC\n"
          "  TRAP MoveStop\n    MoveL p20, v100, fine, tGrip\\WObj:=wCell;\n  ENDTRAP\nENDMODULE\n",
      "cell.mod", RobotProgramFormat::AbbRapid);
  ASSERT_EQ(p.targets.size(), 2u);
  for (const RobotTarget& t : p.targets) {
    EXPECT_EQ(t.tool, "tGrip") << t.name;
    EXPECT_EQ(t.frame, "wCell") << t.name;
  }
}

TEST(VendorKuka, ConfigFrameTablesAreFramesAndTheFdatNamesAPointsToolAndBase) {
  // A $CONFIG data list: TOOL_DATA / BASE_DATA and the other FRAME variables are frames, the
  // E6POS a position; a program's points name their tool and base in the FDAT beside them.
  const std::string config =
      "DEFDAT $CONFIG\nDECL FRAME TOOL_DATA[16]\nTOOL_DATA[1]={X 0.0,Y 0.0,Z 780.0,A 0.0,B 0.0,C 0.0}\n"
      "TOOL_DATA[2]={X 10,Y 0,Z 0,A 90,B 0,C 0}\nDECL FRAME BASE_DATA[32]\nBASE_DATA[2]={X 500,Y 0,Z 0,A 0,B 0,C 0}\n"
      "DECL FRAME REF_PT[16]\nREF_PT[1]={X 1,Y 2,Z 3,A 0,B 0,C 0}\nFRAME TOOL_CORR={X 0.0,Y 0.0,Z 0.0,A 0.0,B 0.0,C 0.0}\n"
      "E6AXIS XHOME={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 0.0,A6 0.0}\nDECL E6POS Casa={X 1850.0,Y 0.0,Z 1115.0,A 180.0,B 0.0,C 180.0}\n"
      "ENDDAT\n";
  const RobotProgram c = parseRobotProgram(config, "$config.dat", RobotProgramFormat::KukaDat);
  ASSERT_EQ(c.targets.size(), 1u);
  EXPECT_EQ(c.targets[0].name, "Casa");
  ASSERT_EQ(c.tools.size(), 2u);
  EXPECT_EQ(c.tools[1].name, "TOOL_DATA[2]");
  EXPECT_EQ(c.tools[1].line, 4);
  ASSERT_NE(c.frame("base_data[2]"), nullptr);
  EXPECT_EQ(c.frame("BASE_DATA[2]")->pose.translation(), Eigen::Vector3d(500, 0, 0));
  const std::string notes = allNotes(c);
  EXPECT_THAT(notes, HasSubstr("1 joint position (E6AXIS/AXIS) skipped"));
  EXPECT_THAT(notes, HasSubstr("4 frame table elements (TOOL_DATA[n], BASE_DATA[n], ...) read as frames"));
  EXPECT_THAT(notes, HasSubstr("1 FRAME variable of a system data list skipped"));
  // Without positions, a configuration still reads when asked to.
  EXPECT_NO_THROW(parseRobotProgram("DEFDAT $CONFIG\nTOOL_DATA[1]={X 0,Y 0,Z 1,A 0,B 0,C 0}\nENDDAT\n", "c.dat",
                                    RobotProgramFormat::KukaDat, PoseConvention::Kuka, false));
  const std::string dat =
      "DEFDAT CELL\nDECL E6POS XP1={X 1,Y 2,Z 3,A 0,B 0,C 0,S 2,T 10,E1 0.0}\n"
      "DECL FDAT FP1={TOOL_NO 2,BASE_NO 0,IPO_FRAME #BASE,POINT2[] \" \"}\n"
      "DECL E6POS XP2={X 1,Y 2,Z 3,A 0,B 0,C 0}\nDECL FDAT FP2={TOOL_NO 0,BASE_NO 2,IPO_FRAME #TCP}\n"
      "DECL POS pMid={X 1,Y 2,Z 3,A 0,B 0,C 0}\nENDDAT\n";
  const RobotProgram p = parseRobotProgram(dat, "cell.dat", RobotProgramFormat::KukaDat);
  ASSERT_EQ(p.targets.size(), 3u);
  EXPECT_EQ(p.targets[0].tool, "TOOL_DATA[2]");
  EXPECT_EQ(p.targets[0].frame, "$NULLFRAME");
  EXPECT_FALSE(p.targets[0].external_tcp);
  EXPECT_EQ(p.targets[1].tool, "$NULLFRAME");
  EXPECT_EQ(p.targets[1].frame, "BASE_DATA[2]");
  EXPECT_TRUE(p.targets[1].external_tcp);
  EXPECT_EQ(p.targets[2].tool, "");
}

TEST(VendorAbb, RobtargetQuaternionIsScalarFirst) {
  // ABB: rot = [q1, q2, q3, q4], q1 the scalar part. Rz(90): q = (cos 45, 0, 0, sin 45).
  const std::string mod =
      "MODULE Calib\n  ! comment with robtarget p9:=[[0,0,0],[1,0,0,0]] inside\n"
      "  CONST robtarget p1:=[[10,20,30],[0.707106781,0,0,0.707106781],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n"
      "  PERS robtarget Target_2:=\n    [[1,2,3],[1,0,0,0],[0,-1,0,1],\n     [9E9,9E9,9E9,9E9,9E9,9E9]];\n"
      "  VAR robtarget later;\n  PROC go(robtarget t)\n  ENDPROC\nENDMODULE\n";
  const auto t = parseAbbRapid(mod, "calib.mod");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].name, "p1");
  EXPECT_EQ(t[0].line, 3);
  EXPECT_EQ(t[1].name, "Target_2");
  EXPECT_EQ(t[1].line, 4);
  // 9 decimals of sqrt(1/2): the matrix is off by ~1e-9 after renormalisation.
  EXPECT_LT((t[0].pose().linear() - rot(90, kZ)).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(t[0].pose().translation(), Eigen::Vector3d(10, 20, 30));
}

TEST(VendorCsv, PosesWithNamesInAnyConvention) {
  const auto t = parsePoseCsv("# exported\nname;x;y;z;a;b;c\nP1;1;2;3;30;20;10\nP2;4;5;6;0;0;0\n", "p.csv",
                              PoseConvention::Kuka);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].name, "P2");
  EXPECT_EQ(t[1].line, 4);
  EXPECT_LT((t[0].pose().linear() - rot(30, kZ) * rot(20, kY) * rot(10, kX)).cwiseAbs().maxCoeff(), kEps);
}

TEST(VendorCsv, HeaderlessFanucRowsAreXyzWpr) {
  // The common robot export: no header, `x y z w p r` per line (a comment line allowed).
  const auto t = parsePoseCsv("# from the pendant\n411.912 331.036 331.032 10 20 30\n\n1 2 3 0 0 0\n", "p.txt",
                              PoseConvention::Fanuc);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].name, "1");
  EXPECT_EQ(t[1].name, "2");
  EXPECT_EQ(t[1].line, 4);
  EXPECT_EQ(t[0].position, Eigen::Vector3d(411.912, 331.036, 331.032));
  EXPECT_LT((t[0].pose().linear() - rot(30, kZ) * rot(20, kY) * rot(10, kX)).cwiseAbs().maxCoeff(), kEps);
}

// --- write -> read round trips --------------------------------------------------------------

std::vector<RobotTarget> randomTargets(unsigned seed, PoseConvention convention) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-1500, 1500), unit(-1, 1);
  std::vector<RobotTarget> out;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(unit(rng), unit(rng), unit(rng), unit(rng)).normalized();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = Eigen::Vector3d(pos(rng), pos(rng), pos(rng));
    out.push_back(RobotTarget::fromPose("p" + std::to_string(i + 1), T, convention));
  }
  return out;
}

/// Largest position and rotation-matrix differences between two target lists, in order.
std::pair<double, double> maxDiff(const std::vector<RobotTarget>& a, const std::vector<RobotTarget>& b) {
  EXPECT_EQ(a.size(), b.size());
  double dp = 0, dr = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    dp = std::max(dp, (a[i].pose().translation() - b[i].pose().translation()).cwiseAbs().maxCoeff());
    dr = std::max(dr, (a[i].pose().linear() - b[i].pose().linear()).cwiseAbs().maxCoeff());
  }
  return {dp, dr};
}

// A value written with d decimals is off by at most 0.5e-d; three angles each off by that
// turn the matrix by at most their sum (radians), which bounds every entry's change.
double anglesTol(int decimals) { return 3 * 0.5 * std::pow(10.0, -decimals) * kDeg + kEps; }
double lengthTol(int decimals) { return 0.5 * std::pow(10.0, -decimals) * (1 + 1e-9); }

TEST(VendorRoundTrip, Fanuc) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const auto in = randomTargets(seed, PoseConvention::Fanuc);
    const auto out = parseFanucLs(formatFanucLs(in, "CALIB"), "w.ls");
    const auto [dp, dr] = maxDiff(in, out);
    EXPECT_LE(dp, lengthTol(3));  // the controller's 3 decimals
    EXPECT_LE(dr, anglesTol(3));
    EXPECT_EQ(out[4].name, "P[5]");
  }
}

TEST(VendorRoundTrip, Abb) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const auto in = randomTargets(seed, PoseConvention::Quaternion);
    const auto out = parseAbbRapid(formatAbbRapid(in, "Calib"), "w.mod");
    const auto [dp, dr] = maxDiff(in, out);
    EXPECT_LE(dp, lengthTol(3));
    // Four components off by 0.5e-9 each: the rotation moves by ~4 x 2 x 0.5e-9.
    EXPECT_LE(dr, 8 * 0.5e-9 + kEps);
    EXPECT_EQ(out[4].name, "p5");
  }
}

TEST(VendorRoundTrip, Kuka) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const auto in = randomTargets(seed, PoseConvention::Kuka);
    const auto out = parseKukaDat(formatKukaDat(in, "CALIB"), "w.dat");
    const auto [dp, dr] = maxDiff(in, out);
    EXPECT_LE(dp, lengthTol(4));
    EXPECT_LE(dr, anglesTol(5));
  }
}

TEST(VendorRoundTrip, CsvInEveryConventionAndAcrossConventions) {
  for (PoseConvention c : allPoseConventions()) {
    SCOPED_TRACE(toString(c));
    const auto in = randomTargets(7, PoseConvention::Quaternion);  // converted by the writer
    const auto out = parsePoseCsv(formatPoseCsv(in, c), "w.csv", c);
    const auto [dp, dr] = maxDiff(in, out);
    EXPECT_EQ(dp, 0.0);  // shortest round-trip decimals
    EXPECT_LE(dr, 1e-12);
  }
  // A Fanuc program written from ABB targets carries the same poses.
  const auto abb = randomTargets(8, PoseConvention::Quaternion);
  EXPECT_LE(maxDiff(abb, parseFanucLs(formatFanucLs(abb, "X"), "w.ls")).second, anglesTol(3));
}

/// formatPoseCsv's rows without its header row and name column, fields separated by `sep`.
std::string headerlessRows(const std::string& csv, const std::string& sep) {
  std::string out;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    line.erase(0, line.find(',') + 1);  // the name (p1, p2, ...: no comma)
    for (std::size_t k = line.find(','); k != std::string::npos; k = line.find(',', k + sep.size()))
      line.replace(k, 1, sep);
    out += line + "\n";
  }
  return out;
}

TEST(VendorCsv, HeaderlessRowsInEveryConventionTakeItsColumnOrder) {
  const std::vector<std::string> separators = {",", " ", "\t", ";", "  "};
  const auto conventions = allPoseConventions();
  for (std::size_t k = 0; k < conventions.size(); ++k) {
    const PoseConvention c = conventions[k];
    SCOPED_TRACE(toString(c));
    const auto in = randomTargets(9, c);
    const std::string text = headerlessRows(formatPoseCsv(in, c), separators[k % separators.size()]);
    const auto out = parsePoseCsv(text, "h.txt", c);
    const auto [dp, dr] = maxDiff(in, out);
    EXPECT_EQ(dp, 0.0);
    EXPECT_LE(dr, 1e-12);
    ASSERT_EQ(out.size(), in.size());
    for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].rotation, in[i].rotation);  // no reordering
    EXPECT_EQ(out.back().name, std::to_string(in.size()));
  }
}

// --- bad input: file and line in every message --------------------------------------------

TEST(VendorFanucErrors, EachNamesFileAndLine) {
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {"not a program\n", "a.ls:1: not a Fanuc TP listing"},
      {"/PROG X\n/MN\n/END\n", "a.ls: Fanuc TP listing without a /POS section"},
      {"/PROG X\n/POS\n" + fanucPosition(1, kXyz + kWpr), "/POS section without /END"},
      {fanucProgram(""), "no Cartesian position in the /POS section"},
      {fanucProgram(fanucPosition(1, kXyz + "\tW = 1 deg, P = 2 deg\n")), "a.ls:7: P[1]: no R in group GP1"},
      // Found by fuzz_import (UBSan): a frame number beyond int was cast before the check.
      {fanucProgram("P[1]{\n   GP1:\n\tUF : 0, UT : 9e9,\n" + kXyz + kWpr + "};\n"), "a.ls:9: P[1]: UT 9e9: expected a frame number 0..999"},
      {fanucProgram("P[1]{\n   GP1:\n\tUF : -1, UT : 2,\n" + kXyz + kWpr + "};\n"), "a.ls:9: P[1]: UF -1: expected a frame number"},
      {fanucProgram("P[1]{\n   GP1:\n\tUF : 0, UT : 0,\n\tJ1 = 1.0 deg, J2 = 2 deg\n};\n"), "(only 1 joint positions J1.."},
      {fanucProgram("P[1]{\n   GP1:\n\tUF : 0, UT : 0,\n\tJ1 = 1.0 deg,\n" + kXyz + kWpr + "};\n"), "a.ls:7: P[1]: both joint (J1..) and Cartesian"},
      {fanucProgram(fanucPosition(1, "\tX = abc mm, Y = 1 mm, Z = 1 mm,\n" + kWpr)), "a.ls:10: P[1] X: 'abc' is not a number"},
      {fanucProgram(fanucPosition(1, "\tX = nan mm, Y = 1 mm, Z = 1 mm,\n" + kWpr)), "a.ls:10: P[1] X: 'nan' is not finite"},
      {fanucProgram(fanucPosition(1, "\tX = 1e9 mm, Y = 1 mm, Z = 1 mm,\n" + kWpr)), "a.ls:7: P[1]: x = 1000000000 is absurd"},
      {fanucProgram(fanucPosition(1, kXyz + "\tW = 1000 deg, P = 2 deg, R = 3 deg\n")), "a.ls:7: P[1]: w = 1000 deg is absurd"},
      {fanucProgram(fanucPosition(1, "\tX = 1 deg, Y = 1 mm, Z = 1 mm,\n" + kWpr)), "a.ls:10: P[1]: X: expected '<number> mm'"},
      {fanucProgram(fanucPosition(1, kXyz + kWpr) + fanucPosition(1, kXyz + kWpr)), "a.ls:13: position P[1] defined twice (first at line 7)"},
      {fanucProgram("P[x]{\n};\n"), "a.ls:7: position number 'x' is not an integer"},
      {fanucProgram("P[1]{\n   GP1:\n" + kXyz), "a.ls:7: P[1]: no closing '};'"},
      {fanucProgram("garbage\n"), "a.ls:7: expected 'P[n]{' or /END"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    EXPECT_THAT(invalidInputOf([&] { parseFanucLs(c.text, "a.ls"); }), HasSubstr(c.expected));
  }
}

TEST(VendorAbbErrors, EachNamesFileAndLine) {
  const std::string tail = ",[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"MODULE M\nENDMODULE\n", "m.mod: RAPID: no 'robtarget name := [...]' declaration"},
      {"MODULE M\nCONST robtarget a{2}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]];\n",
       "m.mod:2: robtarget a{2}: 1 values, expected 2"},
      {"MODULE M\nCONST robtarget a{n}:=[[[1,2,3],[1,0,0,0]" + tail, "m.mod:2: robtarget a: array size 'n' is neither a number"},
      // Found by fuzz_import: the size's raw text in the message broke it over two lines.
      {"MODULE M\nCONST robtarget b{X \n={0}:=[[[1,2,3],[1,0,0,0]" + tail, "m.mod:2: robtarget b: array size 'X \\n={0' is neither"},
      {"MODULE M\nCONST robtarget a{2,2}:=[[[1,2,3],[1,0,0,0]" + tail, "m.mod:2: robtarget a: array size '2,2': arrays of more than one dimension"},
      // Found by fuzz_import: a size spanning lines was quoted raw, and the message had two.
      {"MODULE M\nPERS robtarget t{E,0,1\nT, [1]]}:=[[[1,2,3],[1,0,0,0]" + tail,
       "m.mod:2: robtarget t: array size 'E,0,1\\nT, [1]]': arrays of more than one dimension"},
      {"MODULE M\nCONST num n:=2;\nCONST robtarget a{n}:=[\n[[1,2,3],[1,0,0,0]" + tail.substr(0, tail.size() - 3) + "],\n[[1,2,3],[2,0,0,0]" + tail.substr(0, tail.size() - 3) + "]];\n",
       "m.mod:5: a{2}: quaternion norm 2, expected 1"},
      {"MODULE M\nPERS tooldata t:=[TRUE,[[0,0,1],[1,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail,
       "m.mod:2: tooldata t: tframe rot has 3 numbers, expected 4"},
      {"MODULE M\nPERS wobjdata w:=[maybe,TRUE,\"\",[[0,0,0],[1,0,0,0]],[[0,0,0],[1,0,0,0]]];\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail,
       "m.mod:2: wobjdata w: robhold: expected TRUE or FALSE, got 'maybe'"},
      {"MODULE M\nCONST robtarget a:=[[1,2],[1,0,0,0]" + tail, "m.mod:2: robtarget a: trans has 2 numbers, expected 3"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[0.5,0,0,0]" + tail, "m.mod:2: a: quaternion norm 0.5, expected 1"},
      {"MODULE M\nCONST robtarget a:=[[1,x,3],[1,0,0,0]" + tail, "m.mod:2: robtarget a trans: 'x' is not a number"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]];\n", "m.mod:2: robtarget a: expected [[x,y,z],[q1,q2,q3,q4]"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "CONST robtarget A:=[[1,2,3],[1,0,0,0]" + tail,
       "m.mod:3: position A defined twice (first at line 2)"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0],[0,0,0,0]\n", "m.mod:2: robtarget a: unbalanced"},
      {"MODULE M\nCONST robtarget a:=[[2e7,2,3],[1,0,0,0]" + tail, "m.mod:2: a: x = 20000000 is absurd"},
      {"MODULE M\n\nCONST robtarget a:=[[1,2,3],[1,0,0,0]," + std::string(5000, ' ') + "[0,0,0,0],[0]];\n",
       "m.mod:3: robtarget a: unbalanced '[' ... ']' within 4096 characters"},
      // A known instruction with another argument count has no certain Tool argument.
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "PROC r()\n  MoveL a, v100, z10;\nENDPROC\nENDMODULE\n",
       "m.mod:4: MoveL: 3 arguments, expected 4 (ToPoint, Speed, Zone, Tool)"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "PROC r()\n  MoveL a, v100,\n    z10, tool0;\n  MoveLDO a, v100,\n fine, tScan, do1;\nENDPROC\nENDMODULE\n",
       "m.mod:6: MoveLDO: 5 arguments, expected 6 (ToPoint, Speed, Zone, Tool, Signal, Value)"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "PROC r()\n  SearchL \\Stop, di1, a, v100, tool0;\nENDPROC\nENDMODULE\n",
       "m.mod:4: SearchL: 4 arguments, expected 5 (Signal, SearchPoint, ToPoint, Speed, Tool)"},
      // Hostile moves: one record per argument made 8.3 million arguments take 85 x the file.
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "PROC r()\n  MoveL a" + [] {
         std::string many;
         for (int k = 0; k < 40; ++k) many += ",a";
         return many;
       }() + ", tool0;\nENDPROC\nENDMODULE\n",
       "m.mod:4: MoveL: more than 32 arguments (no motion instruction has as many)"},
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail + "PROC r()\n  MoveL a, v100, fine, tool0" +
           std::string(80, '\\') + ";\nENDPROC\nENDMODULE\n",
       "m.mod:4: MoveL: an argument with more than 31 optional arguments"},
      // A module cut short (no ENDMODULE) was read as if whole.
      {"MODULE M\nCONST robtarget a:=[[1,2,3],[1,0,0,0]" + tail, "m.mod: RAPID: MODULE without ENDMODULE (truncated file?)"},
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    EXPECT_THAT(invalidInputOf([&, &text = text] { parseAbbRapid(text, "m.mod"); }), HasSubstr(expected));
  }
}

TEST(VendorKukaErrors, EachNamesFileAndLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"DEFDAT A\nENDDAT\n", "k.dat: KRL: no Cartesian position"},
      {"DEFDAT A\nDECL E6AXIS XH={A1 0,A2 1}\nENDDAT\n", "(only 1 joint positions E6AXIS/AXIS"},
      {"DEFDAT A\nDECL E6POS XP1={X 1,Y 2,Z 3,A 0,B 0}\n", "k.dat:2: XP1: no C component"},
      {"DEFDAT A\nDECL E6POS XP1={X 1,Y 2,Z q,A 0,B 0,C 0}\n", "k.dat:2: XP1 Z: 'q' is not a number"},
      {"DEFDAT A\nDECL E6POS XP1={X 1,Y 2,Z 3,A 0,B 0,C 0\n", "k.dat:2: XP1: no closing '}'"},
      {"DEFDAT A\nDECL E6POS XP1={X 1,Y 2,Z 3,A 0,B 0,C 0}\nDECL E6POS xp1={X 1,Y 2,Z 3,A 0,B 0,C 0}\n",
       "k.dat:3: position xp1 defined twice (first at line 2)"},
      {"DEFDAT A\nDECL FRAME F={X 1,Y 2,Z 3,A 0,B 0,C 900}\n", "k.dat:2: F: c = 900 deg is absurd"},
      // The last of two X won before; Fanuc's reader refused the same.
      {"DEFDAT A\nDECL E6POS XP1={X 100,Y 2,Z 3,A 0,B 0,C 30,X 5}\n", "k.dat:2: XP1: 'x' given twice"},
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    EXPECT_THAT(invalidInputOf([&, &text = text] { parseKukaDat(text, "k.dat"); }), HasSubstr(expected));
  }
}

TEST(VendorCsvErrors, EachNamesFileAndLine) {
  const PoseConvention q = PoseConvention::Quaternion;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "p.csv: empty, expected a header row"},
      {"x,y,z,qw,qx,qy,qz\n", "p.csv: no pose rows after the header"},
      {"x,y,z,qw,qx,qy,qz,when\n", "p.csv:1: unknown column 'when'"},
      {"x,y,z,qw,qx,qy\n", "p.csv:1: missing column 'qz'"},
      {"x,y,z,qw,qx,qy,qz\n1,2,3,1,0,0\n", "p.csv:2: 6 fields, expected 7"},
      {"x,y,z,qw,qx,qy,qz\n1,2,inf,1,0,0,0\n", "p.csv:2: column 'z': 'inf' is not finite"},
      {"x,y,z,qw,qx,qy,qz\n1,2,3,2,0,0,0\n", "p.csv:2: 1: quaternion norm 2, expected 1"},
      {"name,x,y,z,qw,qx,qy,qz\na,1,2,3,1,0,0,0\na,1,2,3,1,0,0,0\n", "p.csv:3: position a defined twice"},
      {"# only a comment\n", "p.csv: empty, expected a header row x,y,z,qw,qx,qy,qz (optional: name, or scan), "
                              "or rows of the 7 numbers x,y,z,qw,qx,qy,qz without one"},
      // Without a header: a row of all numbers is data, and must hold the convention's count.
      {"1 2 3 0 0 0\n", "p.csv:1: 6 fields, expected 7 (x,y,z,qw,qx,qy,qz of convention quaternion; the file "
                        "has no header row)"},
      {"1,2,3,1,0,0,0\n\n1,2,3,1,0,0,0,9\n", "p.csv:3: 8 fields, expected 7 (x,y,z,qw,qx,qy,qz of convention"},
      {"1,2,inf,1,0,0,0\n", "p.csv:1: column 'z': 'inf' is not finite"},
      {"1,2,3,1,0,0,0\n1,2,3,2,0,0,0\n", "p.csv:2: 2: quaternion norm 2, expected 1"},
      {"1,2,3,1,0,0,0\nx,y,z,qw,qx,qy,qz\n", "p.csv:2: column 'x': 'x' is not a number"},  // a header too late
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    EXPECT_THAT(invalidInputOf([&, &text = text] { parsePoseCsv(text, "p.csv", q); }), HasSubstr(expected));
  }
  // UR's rotation vector (radians) gets the 720 deg limit too (20 rad = 1146 deg was accepted).
  EXPECT_THAT(invalidInputOf([] { parsePoseCsv("x,y,z,rx,ry,rz\n1,2,3,20,0,0\n", "p.csv", PoseConvention::Ur); }),
              HasSubstr("rotation vector of 1145.9"));
  // A 4 x 4 homogeneous matrix (16 numbers) is not the matrix convention's x, y, z, r11..r33.
  EXPECT_THAT(invalidInputOf([] { parsePoseCsv("1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1\n", "m.txt", PoseConvention::Matrix); }),
              HasSubstr("m.txt:1: 16 fields, expected 12 (x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33 of convention "
                        "matrix; the file has no header row)"));
  // A 3 x 4 [R | t] row (here R = Rz(90), t = (100, 200, 300)) has the count but is not x, y, z first.
  EXPECT_THAT(invalidInputOf([] { parsePoseCsv("0 -1 0 100 1 0 0 200 0 0 1 300\n", "m.txt", PoseConvention::Matrix); }),
              HasSubstr("m.txt:1: 1: rotation matrix not orthonormal"));
  EXPECT_THAT(invalidInputOf([] { parsePoseCsv("411.9 331.0 331.0 -177.1 -1.8 176.4 0\n", "f.txt", PoseConvention::Fanuc); }),
              HasSubstr("f.txt:1: 7 fields, expected 6 (x,y,z,w,p,r of convention fanuc"));
}

// --- files --------------------------------------------------------------------------------

TEST(VendorFiles, RefusesNulBytesNonRegularFilesAndOversize) {
  test::TempDir dir;
  const auto nul = dir.write("nul.ls", std::string("/PROG X\n/POS\n\0\n", 16));
  EXPECT_THAT(invalidInputOf([&] { readRobotTargets(nul, RobotProgramFormat::FanucLs); }), HasSubstr("nul.ls:3: NUL byte"));
  try {
    readRobotTargets(dir.path(), RobotProgramFormat::FanucLs);
    ADD_FAILURE() << "a directory was read";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("a directory, expected a regular file"));
  }
  const auto fifo = dir / "fifo.ls";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    readRobotTargets(fifo, RobotProgramFormat::FanucLs);
    ADD_FAILURE() << "a FIFO was read";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("a FIFO (named pipe), expected a regular file"));
  }
  const auto big = dir.write("big.ls", std::string(2000, 'x'));
  try {
    readInputText(big, "poses file", 1000);
    ADD_FAILURE() << "an oversize file was read";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("poses file of 2000 bytes, larger than the 1000 byte limit"));
  }
  try {
    readRobotTargets(dir / "missing.ls", RobotProgramFormat::FanucLs);
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.ls: poses file not found"));
  }
}

TEST(VendorFiles, FormatFromExtensionAndNames) {
  EXPECT_EQ(robotProgramFormatFromPath("a/CALIB.LS"), RobotProgramFormat::FanucLs);
  EXPECT_EQ(robotProgramFormatFromPath("a.modx"), RobotProgramFormat::AbbRapid);
  EXPECT_EQ(robotProgramFormatFromPath("a.dat"), RobotProgramFormat::KukaDat);
  EXPECT_EQ(robotProgramFormatFromPath("a.csv"), RobotProgramFormat::PoseCsv);
  EXPECT_FALSE(robotProgramFormatFromPath("a.bin"));
  for (RobotProgramFormat f : {RobotProgramFormat::FanucLs, RobotProgramFormat::AbbRapid, RobotProgramFormat::KukaDat,
                               RobotProgramFormat::PoseCsv})
    EXPECT_EQ(parseRobotProgramFormat(toString(f), "--poses-format"), f);
  EXPECT_THAT(invalidInputOf([] { parseRobotProgramFormat("yaskawa-jbi", "--poses-format"); }),
              HasSubstr("--poses-format: unknown pose format 'yaskawa-jbi'"));
  EXPECT_EQ(lastInteger("P[12]"), 12);
  EXPECT_EQ(lastInteger("p7_b"), 7);
  EXPECT_EQ(lastInteger("home"), -1);
}

}  // namespace
}  // namespace spherecal::cell_io
