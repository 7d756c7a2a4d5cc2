// SPDX-License-Identifier: BSD-3-Clause
// planning: the planner (deterministic, feasible, better than random by its own prediction),
// the plan folder, and the robot programs read back through import's parsers.
#include <gtest/gtest.h>

#include <fstream>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/planning/plan.h"
#include "spherecal/cell_io/robot_program.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

PlanOptions quick() {
  PlanOptions o;
  o.candidates = 800;
  return o;
}

double angleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * 180 / kPi;
}

class Planner : public ::testing::TestWithParam<const char*> {
protected:
  CellDescription cell = cellFromSimConfig(simPreset(GetParam()));
};

TEST_P(Planner, DeterministicFeasibleAndBetterThanRandomByItsPrediction) {
  const PosePlan a = planPoses(cell, 3, quick()), b = planPoses(cell, 3, quick()), c = planPoses(cell, 4, quick());
  ASSERT_EQ(a.poses.size(), 20u);
  for (std::size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_TRUE(a.poses[i].T_BE.isApprox(b.poses[i].T_BE, 0)) << i;
    EXPECT_TRUE(poseFeasible(cell, a.poses[i])) << i;
  }
  EXPECT_FALSE(a.poses[0].T_BE.isApprox(c.poses[0].T_BE, 1e-6));
  // Seeds were folded to 32 bits (seed ^ seed >> 32): 0 and 2^64 - 1, 3 and 2^32 + 2 gave one
  // plan (a review). Above 2^32 both halves seed the generator.
  const std::vector<AlignedVector<PoseGeometry>> draws = {randomFeasiblePoses(cell, 3, 0), randomFeasiblePoses(cell, 3, ~0ull),
                                                          randomFeasiblePoses(cell, 3, 3),
                                                          randomFeasiblePoses(cell, 3, (1ull << 32) + 2)};
  EXPECT_FALSE(draws[0][0].T_BE.isApprox(draws[1][0].T_BE, 1e-6));
  EXPECT_FALSE(draws[2][0].T_BE.isApprox(draws[3][0].T_BE, 1e-6));
  ASSERT_TRUE(a.prediction.valid);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const AccuracyPrediction r = predictAccuracy(cell, randomFeasiblePoses(cell, 20, seed), true);
    ASSERT_TRUE(r.valid);
    EXPECT_LT(a.prediction.working_volume_rms_mm, r.working_volume_rms_mm) << "random set " << seed;
  }
}

TEST_P(Planner, TooTightACellIsRefusedWithTheKeysToWiden) {
  CellDescription tight = cell;
  tight.reach_max = tight.reach_min + Eigen::Vector3d::Constant(1.0);
  try {
    planPoses(tight, 1, quick());
    FAIL() << "no exception";
  } catch (const DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("robot.reach"), std::string::npos) << e.what();
  }
}

TEST_P(Planner, SimulatingAtPosesPlacesTheSphereWhereTheGeometrySays) {
  const PosePlan plan = planPoses(cell, 2, quick());
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : plan.poses) poses.push_back(g.T_BE);
  const SimConfig cfg = simPreset(GetParam());
  const SimulatedDataset a = simulateAtPoses(cfg, poses, 5), b = simulateAtPoses(cfg, poses, 5);
  ASSERT_EQ(a.truth.samples.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_LT((a.truth.samples[i].center_scanner - plan.poses[i].center_scanner).norm(), 1e-9);
    EXPECT_TRUE(a.dataset.samples[i].T_BE.isApprox(b.dataset.samples[i].T_BE, 0));
    // Reported = true + repeatability noise: 0.02 mm per axis, so below 10 sigma.
    EXPECT_LT((a.dataset.samples[i].T_BE.translation() - poses[i].translation()).norm(),
              10 * cfg.robot.position_sigma * std::sqrt(3.0));
    int finite = 0;
    for (const auto& p : *a.profiles[i]) finite += std::isfinite(p.x);
    EXPECT_GT(finite, 100) << "pose " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(BothSetups, Planner, ::testing::Values("paper", "eye-in-hand"),
                         [](const auto& info) { return std::string(info.param) == "paper" ? "EyeToHand" : "EyeInHand"; });

struct ProgramCase {
  const char* program;
  PoseConvention convention;
  std::vector<std::string> files;
  cell_io::RobotProgramFormat format;
  double position_tol, angle_tol_deg;  ///< half a unit of the writer's last decimal (x 3 axes)
};

TEST(PlanFolder, ManifestPosesAndProgramsReadBackToThePlannedPoses) {
  const ProgramCase cases[] = {
      {"fanuc-ls", PoseConvention::Fanuc, {"plan.ls"}, cell_io::RobotProgramFormat::FanucLs, 0.5e-3, 3 * 0.5e-3},
      {"abb-rapid", PoseConvention::Quaternion, {"Plan.mod"}, cell_io::RobotProgramFormat::AbbRapid, 0.5e-3, 1e-6},
      {"kuka-krl", PoseConvention::Kuka, {"plan.src", "plan_poses.dat"}, cell_io::RobotProgramFormat::KukaDat, 0.5e-4,
       3 * 0.5e-5},
  };
  CellDescription cell = cellFromSimConfig(simPreset("paper"));
  cell.poses = 12;
  const PosePlan plan = planPoses(cell, 1, quick());
  for (const ProgramCase& pc : cases) {
    SCOPED_TRACE(pc.program);
    cell.program = pc.program;
    cell.convention = pc.convention;
    test::TempDir dir;
    const fs::path out = dir.path() / "plan";
    writePlan(cell, plan, out, false);
    const Dataset ds = loadDataset(out / "dataset.yaml");
    EXPECT_EQ(ds.convention, pc.convention);
    EXPECT_FALSE(ds.sphere_center.has_value());
    ASSERT_EQ(ds.samples.size(), plan.poses.size());
    for (std::size_t i = 0; i < ds.samples.size(); ++i) {
      EXPECT_LT((ds.samples[i].T_BE.translation() - plan.poses[i].T_BE.translation()).norm(), 1e-9);
      EXPECT_LT(angleDeg(ds.samples[i].T_BE.linear(), plan.poses[i].T_BE.linear()), 1e-9);
      EXPECT_EQ(ds.samples[i].side, plan.poses[i].center_scanner.y() >= 0 ? Side::Plus : Side::Minus);
    }
    // The prediction's numbers read back to the planned doubles.
    const YAML::Node prediction = YAML::LoadFile((out / "prediction.yaml").string());
    EXPECT_EQ(prediction["working_volume_rms_mm"].as<double>(), plan.prediction.working_volume_rms_mm);
    EXPECT_EQ(prediction["sigma_translation_mm"][2].as<double>(), plan.prediction.sigma_translation_mm.z());
    EXPECT_EQ(prediction["samples"][3]["incidence_deg"].as<double>(), plan.poses[3].incidence_deg);
    EXPECT_TRUE(fs::is_directory(out / "scans"));
    for (const std::string& f : pc.files) {
      SCOPED_TRACE(f);
      // The format import picks from the extension, and its parser.
      ASSERT_EQ(cell_io::robotProgramFormatFromPath(out / f), pc.format);
      const std::vector<cell_io::RobotTarget> t = cell_io::readRobotTargets(out / f, pc.format);
      ASSERT_EQ(t.size(), plan.poses.size());
      for (std::size_t i = 0; i < t.size(); ++i) {
        const Eigen::Isometry3d T = t[i].pose();
        EXPECT_LT((T.translation() - plan.poses[i].T_BE.translation()).norm(), std::sqrt(3.0) * pc.position_tol) << i;
        EXPECT_LT(angleDeg(T.linear(), plan.poses[i].T_BE.linear()), pc.angle_tol_deg) << i;
      }
    }
  }
}

// The programs are written with the cell's tool and user frame; read back and with
// those frames removed (import's T_frame P T_tool^-1) they are the planned flange poses.
TEST(PlanFolder, ProgramsInTheCellsToolAndUserFrameReadBackToThePlannedFlangePoses) {
  struct FramedCase {
    ProgramCase pc;
    std::string tool, frame, comment;
  };
  const FramedCase cases[] = {
      {{"fanuc-ls", PoseConvention::Fanuc, {"plan.ls"}, cell_io::RobotProgramFormat::FanucLs, 0.5e-3, 3 * 0.5e-3},
       "UTOOL 4", "UFRAME 1", "! TCP of UTOOL 4 in UFRAME 1 ;"},
      {{"abb-rapid", PoseConvention::Quaternion, {"Plan.mod"}, cell_io::RobotProgramFormat::AbbRapid, 0.5e-3, 1e-6},
       "tScanner", "wobjCell", "! TCP of tScanner in wobjCell:"},
      {{"kuka-krl", PoseConvention::Kuka, {"plan.src", "plan_poses.dat"}, cell_io::RobotProgramFormat::KukaDat, 0.5e-4,
        3 * 0.5e-5},
       "TOOL_DATA[4]", "BASE_DATA[2]", "TCP of TOOL_DATA[4] in BASE_DATA[2]"},
  };
  CellDescription cell = cellFromSimConfig(simPreset("paper"));
  cell.poses = 8;
  const PosePlan plan = planPoses(cell, 1, quick());
  cell.T_tool.translation() = Eigen::Vector3d(1.5, -2, 182);
  cell.T_tool.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  cell.T_frame.translation() = Eigen::Vector3d(500, -200, 30);
  cell.T_frame.linear() = Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (const FramedCase& fc : cases) {
    SCOPED_TRACE(fc.pc.program);
    cell.program = fc.pc.program;
    cell.convention = fc.pc.convention;
    cell.tool_name = fc.tool;
    cell.frame_name = fc.frame;
    test::TempDir dir;
    const fs::path out = dir.path() / "plan";
    writePlan(cell, plan, out, false);
    // The manifest stays flange in base.
    const Dataset ds = loadDataset(out / "dataset.yaml");
    EXPECT_TRUE(ds.pose_tool.empty() && ds.pose_frame.empty());
    EXPECT_LT((ds.samples[0].T_BE.translation() - plan.poses[0].T_BE.translation()).norm(), 1e-9);
    for (const std::string& f : fc.pc.files) {
      SCOPED_TRACE(f);
      EXPECT_NE(test::readText(out / f).find(fc.comment), std::string::npos) << test::readText(out / f);
      const cell_io::RobotProgram prog = cell_io::readRobotProgram(out / f, fc.pc.format);
      ASSERT_EQ(prog.targets.size(), plan.poses.size());
      Eigen::Isometry3d T_tool = cell.T_tool, T_frame = cell.T_frame;
      if (fc.pc.format == cell_io::RobotProgramFormat::KukaDat) {
        // plan_frames.dat holds them as a $config.dat does (import --config).
        const cell_io::RobotProgram frames =
            cell_io::readRobotProgram(out / "plan_frames.dat", fc.pc.format, PoseConvention::Quaternion, false);
        EXPECT_TRUE(frames.targets.empty());
        ASSERT_TRUE(frames.tool(fc.tool) && frames.frame(fc.frame));
        EXPECT_LT((frames.tool(fc.tool)->pose.translation() - cell.T_tool.translation()).norm(), 1e-4);
        EXPECT_LT(angleDeg(frames.frame(fc.frame)->pose.linear(), cell.T_frame.linear()), 1e-4);
      }
      if (fc.pc.format == cell_io::RobotProgramFormat::AbbRapid) {
        // The module declares the tool and work object: import removes them without options.
        ASSERT_TRUE(prog.tool(fc.tool) && prog.frame(fc.frame));
        EXPECT_TRUE(prog.tool(fc.tool)->unusable.empty() && prog.frame(fc.frame)->unusable.empty());
        T_tool = prog.tool(fc.tool)->pose;
        T_frame = prog.frame(fc.frame)->pose;
      }
      for (std::size_t i = 0; i < prog.targets.size(); ++i) {
        const cell_io::RobotTarget& t = prog.targets[i];
        EXPECT_EQ(t.tool, fc.tool) << i;
        EXPECT_EQ(t.frame, fc.frame) << i;
        const Eigen::Isometry3d T_BE = T_frame * t.pose() * T_tool.inverse();
        // Rounding: the target's position, its rotation times the tool's lever, and (ABB) the
        // tooldata's and wobjdata's positions (3 decimals) and quaternions (9) times the lever.
        const bool abb = fc.pc.format == cell_io::RobotProgramFormat::AbbRapid;
        const double tol = std::sqrt(3.0) * fc.pc.position_tol +
                           fc.pc.angle_tol_deg * kPi / 180 * cell.T_tool.translation().norm() +
                           (abb ? 2 * std::sqrt(3.0) * 0.5e-3 + 4 * 0.5e-9 * (t.position.norm() + 200) : 0);
        EXPECT_LT((T_BE.translation() - plan.poses[i].T_BE.translation()).norm(), tol) << i;
        EXPECT_LT(angleDeg(T_BE.linear(), plan.poses[i].T_BE.linear()), 3 * fc.pc.angle_tol_deg + 1e-6) << i;
      }
    }
  }

  // A user frame alone: the flange in that frame.
  cell.program = "fanuc-ls";
  cell.convention = PoseConvention::Fanuc;
  cell.tool_name.clear();
  cell.T_tool.setIdentity();
  cell.frame_name = "UFRAME 3";
  test::TempDir dir;
  writePlan(cell, plan, dir.path() / "plan", false);
  const std::string ls = test::readText(dir.path() / "plan" / "plan.ls");
  EXPECT_NE(ls.find("! Flange in UFRAME 3 ;"), std::string::npos) << ls;
  EXPECT_NE(ls.find("UF : 3, UT : 0,"), std::string::npos) << ls;
  const std::vector<cell_io::RobotTarget> t = cell_io::readRobotTargets(dir.path() / "plan" / "plan.ls", cell_io::RobotProgramFormat::FanucLs);
  ASSERT_EQ(t.size(), plan.poses.size());
  EXPECT_LT(((cell.T_frame * t[0].pose()).translation() - plan.poses[0].T_BE.translation()).norm(),
            std::sqrt(3.0) * 0.5e-3 + 3 * 0.5e-3 * kPi / 180 * 3000);
}

TEST(PlanFolder, KukaSrcMovesThroughItsPositionsInOrder) {
  AlignedVector<Eigen::Isometry3d> poses(3, Eigen::Isometry3d::Identity());
  for (int i = 0; i < 3; ++i) poses[i].translation() = Eigen::Vector3d(100.0 * i, 1, 2);
  const std::string src = formatKukaSrc(poses, "plan");
  EXPECT_EQ(src.find("DEF plan( )"), src.find("DEF "));
  std::size_t at = 0;
  for (int i = 1; i <= 3; ++i) {
    const std::size_t p = src.find("PTP XP" + std::to_string(i) + "\n", at);
    ASSERT_NE(p, std::string::npos) << i;
    EXPECT_GT(p, src.find("DECL E6POS XP3"));  // declarations first, as KRL requires
    at = p;
  }
  const std::vector<cell_io::RobotTarget> t = cell_io::parseKukaDat(src, "plan.src");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[2].name, "XP3");
}

TEST(PlanFolder, NonEmptyFolderIsRefusedAndLeftAloneUnlessForced) {
  CellDescription cell = cellFromSimConfig(simPreset("paper"));
  cell.poses = 8;
  const PosePlan plan = planPoses(cell, 1, quick());
  test::TempDir dir;
  const fs::path out = dir.path() / "plan";
  fs::create_directories(out);
  std::ofstream(out / "keep.txt") << "mine";
  EXPECT_THROW(writePlan(cell, plan, out, false), InvalidInput);
  EXPECT_TRUE(fs::exists(out / "keep.txt"));
  EXPECT_FALSE(fs::exists(out / "poses.csv"));
  writePlan(cell, plan, out, true);
  EXPECT_FALSE(fs::exists(out / "keep.txt"));
  EXPECT_TRUE(fs::exists(out / "poses.csv"));
  int entries = 0;
  for (auto it = fs::directory_iterator(dir.path()); it != fs::directory_iterator(); ++it) ++entries;
  EXPECT_EQ(entries, 1) << "a temporary folder was left beside the plan";
}

}  // namespace
}  // namespace spherecal
