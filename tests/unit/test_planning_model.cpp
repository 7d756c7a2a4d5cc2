// SPDX-License-Identifier: BSD-3-Clause
// planning: the prediction's model Jacobian against central differences, the cell file, the
// per-pose geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/planning/predict.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

Eigen::Isometry3d randomPose(std::mt19937& rng, double spread) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d w(n(rng), n(rng), n(rng));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * spread;
  return T;
}

Eigen::Isometry3d leftRotate(const Eigen::Isometry3d& T, const Eigen::Vector3d& w) {
  Eigen::Isometry3d out = T;
  out.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T.linear();
  return out;
}

TEST(PlanningModel, JacobianMatchesCentralDifferences) {
  for (spherecal::Setup setup : {spherecal::Setup::EyeToHand, spherecal::Setup::EyeInHand})
    for (unsigned seed = 1; seed <= 5; ++seed) {
      SCOPED_TRACE(toString(setup) + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const Eigen::Isometry3d T = randomPose(rng, 500), T_BE = randomPose(rng, 800);
      const Eigen::Vector3d p = randomPose(rng, 150).translation(), c = randomPose(rng, 50).translation();
      const Eigen::Matrix<double, 3, 9> J = modelJacobian(setup, T, p, c, T_BE);
      const double h = 1e-6;
      for (int k = 0; k < 9; ++k) {
        Eigen::Matrix<double, 9, 1> e = Eigen::Matrix<double, 9, 1>::Zero();
        e[k] = h;
        auto at = [&](double s) {
          Eigen::Isometry3d Tp = leftRotate(T, s * e.head<3>());
          Tp.translation() += s * e.segment<3>(3);
          return modelResidual(setup, Tp, p + s * e.tail<3>(), c, T_BE);
        };
        const Eigen::Vector3d fd = (at(1) - at(-1)) / (2 * h);
        // Central differences: error O(h^2 |r''|) plus rounding 1e-16 |r| / h; |r| ~ 1e3 mm.
        const double tol = 1e-16 * 2e3 / h * 10 + 1e-6;
        EXPECT_LT((fd - J.col(k)).norm(), tol) << "column " << k;
      }
    }
}

TEST(PlanningModel, ResidualIsFormatsMdResidual) {
  std::mt19937 rng(7);
  const Eigen::Isometry3d T = randomPose(rng, 500), T_BE = randomPose(rng, 800);
  const Eigen::Vector3d p = randomPose(rng, 150).translation(), c = randomPose(rng, 50).translation();
  // formats.md: e_i = |T_BC c - T_BE p_E| and |T_BE T_EC c - p_B|.
  EXPECT_NEAR(modelResidual(Setup::EyeToHand, T, p, c, T_BE).norm(), (T * c - T_BE * p).norm(), 1e-9);
  EXPECT_NEAR(modelResidual(Setup::EyeInHand, T, p, c, T_BE).norm(), (T_BE * (T * c) - p).norm(), 1e-9);
}

TEST(PlanningCell, FormatThenLoadGivesTheSameCell) {
  for (const char* preset : {"paper", "eye-in-hand"}) {
    SCOPED_TRACE(preset);
    CellDescription a = cellFromSimConfig(simPreset(preset));
    a.convention = PoseConvention::Fanuc;
    a.program = "fanuc-ls";
    test::TempDir dir;
    const auto path = dir.path() / "cell.yaml";
    std::ofstream(path) << formatCell(a);
    const CellDescription b = loadCell(path);
    EXPECT_EQ(b.setup, a.setup);
    EXPECT_EQ(b.program, "fanuc-ls");
    EXPECT_EQ(b.convention, PoseConvention::Fanuc);
    EXPECT_LT((b.T_nominal.matrix() - a.T_nominal.matrix()).norm(), 1e-9);
    EXPECT_LT((b.reference_rotation - a.reference_rotation).norm(), 1e-9);
    // Numbers are written to read back to the same doubles (the rotations pass a quaternion).
    EXPECT_EQ(b.scanner.fov.z_far, a.scanner.fov.z_far);
    EXPECT_EQ(b.scanner.fov.x_near_min, a.scanner.fov.x_near_min);
    EXPECT_EQ(b.T_nominal.translation(), a.T_nominal.translation());
    EXPECT_EQ(b.sphere_center, a.sphere_center);
    EXPECT_EQ(b.reach_max, a.reach_max);
    EXPECT_EQ(b.poses, a.poses);
    ASSERT_TRUE(a.scanner.receiver && b.scanner.receiver);
    EXPECT_EQ(*b.scanner.receiver, *a.scanner.receiver);
    EXPECT_EQ(b.scanner.min_visible, a.scanner.min_visible);
  }
}

// The program's tool and user frame, named as the program names them, the pose in
// the program's convention (as import's --tool / --user-frame).
TEST(PlanningCell, ToolAndUserFrameAreNamedAsTheProgramNamesThem) {
  const std::string good = formatCell(cellFromSimConfig(simPreset("paper")));
  test::TempDir dir;
  const auto path = dir.path() / "cell.yaml";
  auto load = [&](const std::string& program, const std::string& extra) {
    std::string text = good;
    const std::string from = "program: abb-rapid";
    text.replace(text.find(from), from.size(), "program: " + program + "\n" + extra);
    std::ofstream(path) << text;
    return loadCell(path);
  };
  const CellDescription f =
      load("fanuc-ls", "tool: {name: ut 4, pose: [1.5, 0, 182, 0, 0, 90]}\nuser_frame: {name: 1, pose: [500, -200, 30, 0, 0, 30]}");
  EXPECT_EQ(f.tool_name, "UTOOL 4");
  EXPECT_EQ(f.frame_name, "UFRAME 1");
  EXPECT_LT((f.T_tool.translation() - Eigen::Vector3d(1.5, 0, 182)).norm(), 1e-12);
  EXPECT_LT((f.T_tool.linear() - Eigen::AngleAxisd(std::acos(-1.0) / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix()).norm(), 1e-12);
  EXPECT_LT((f.T_frame.linear() - Eigen::AngleAxisd(std::acos(-1.0) / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix()).norm(), 1e-12);
  // formatCell writes them back (the pose in the program's convention).
  std::ofstream(path) << formatCell(f);
  const CellDescription g = loadCell(path);
  EXPECT_EQ(g.tool_name, "UTOOL 4");
  EXPECT_EQ(g.frame_name, "UFRAME 1");
  EXPECT_LT((g.T_tool.matrix() - f.T_tool.matrix()).norm(), 1e-9);
  EXPECT_LT((g.T_frame.matrix() - f.T_frame.matrix()).norm(), 1e-9);
  EXPECT_EQ(load("kuka-krl", "tool: {name: \"tool_data[3]\", pose: [0, 0, 100, 0, 0, 0]}").tool_name, "TOOL_DATA[3]");
  const CellDescription k = load("kuka-krl", "user_frame: {name: 2, pose: [0, 0, 100, 0, 0, 0]}");
  EXPECT_EQ(k.frame_name, "BASE_DATA[2]");
  std::ofstream(path) << formatCell(k);  // the brackets are quoted in the flow map
  EXPECT_EQ(loadCell(path).frame_name, "BASE_DATA[2]");
  EXPECT_EQ(load("abb-rapid", "tool: {name: tScanner, pose: [0, 0, 100, 1, 0, 0, 0]}").tool_name, "tScanner");
  for (const auto& [program, extra, expect] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"fanuc-ls", "tool: {name: UTOOL 0, pose: [0, 0, 0, 0, 0, 0]}", "tool.name: UTOOL 0 is the flange"},
           {"fanuc-ls", "tool: {name: tWeld, pose: [0, 0, 0, 0, 0, 0]}", "expected a Fanuc UTOOL number"},
           {"fanuc-ls", "tool: {name: 4, pose: [0, 0, 100, 1, 0, 0, 0]}", "expected 6 numbers (x, y, z, w, p, r"},
           {"fanuc-ls", "tool: {name: 4}", "tool: needs name and pose"},
           {"kuka-krl", "user_frame: {name: \"BASE_DATA[x]\", pose: [0, 0, 0, 0, 0, 0]}", "expected a KUKA BASE_DATA number"},
           // Past the controller's tables (plan_frames.dat declared TOOL_DATA[16], then wrote [17]).
           {"kuka-krl", "tool: {name: 17, pose: [0, 0, 100, 0, 0, 0]}", "expected a KUKA TOOL_DATA number 1..16"},
           {"kuka-krl", "user_frame: {name: 40, pose: [0, 0, 100, 0, 0, 0]}", "expected a KUKA BASE_DATA number 1..32"},
           {"abb-rapid", "user_frame: {name: wobj0, pose: [0, 0, 0, 1, 0, 0, 0]}", "wobj0 is the robot base"},
           {"abb-rapid", "tool: {name: t1, pose: [0, 0, 0, 0.5, 0, 0, 0]}", "tool.pose"},
           {"none", "tool: {name: t1, pose: [0, 0, 0, 1, 0, 0, 0]}", "needs a robot program"}}) {
    SCOPED_TRACE(extra);
    try {
      load(program, extra);
      ADD_FAILURE() << "accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  }
}

// The receiver as a position in C or as the triangulation baseline from the emitter.
TEST(PlanningCell, ReceiverIsAPositionOrABaseline) {
  std::string text = formatCell(cellFromSimConfig(simPreset("paper")));
  const std::size_t at = text.find("  receiver: ");
  ASSERT_NE(at, std::string::npos);
  text.erase(at, text.find('\n', at) + 1 - at);
  const std::size_t mv = text.find("  min_visible: ");
  ASSERT_NE(mv, std::string::npos);
  text.erase(mv, text.find('\n', mv) + 1 - mv);
  const std::string anchor = "  noise: ";
  auto withReceiver = [&](const std::string& line) {
    std::string t = text;
    t.insert(t.find(anchor), line + "\n");
    return t;
  };
  test::TempDir dir;
  const auto path = dir.path() / "cell.yaml";
  std::ofstream(path) << text;
  EXPECT_FALSE(loadCell(path).scanner.receiver);
  std::ofstream(path) << withReceiver("  receiver: {baseline: 60, direction: [0, -2, 0], emitter: [0, 0, 5]}");
  const CellDescription c = loadCell(path);
  ASSERT_TRUE(c.scanner.receiver);
  EXPECT_TRUE(c.scanner.receiver->isApprox(Eigen::Vector3d(0, -60, 5)));
  {
    std::string text = withReceiver("  receiver: [1, -30, 2]");
    const std::size_t at = text.find("  points: ");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, text.find('\n', at) - at, "  points: 800.5");
    std::ofstream(path) << text;
    try {
      loadCell(path);
      ADD_FAILURE() << "800.5 points accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("scanner.points: 800.5, expected a whole number"), std::string::npos) << e.what();
    }
  }
  std::ofstream(path) << withReceiver("  receiver: [1, -30, 2]\n  min_visible: 0.5");
  EXPECT_TRUE(loadCell(path).scanner.receiver->isApprox(Eigen::Vector3d(1, -30, 2)));
  EXPECT_DOUBLE_EQ(loadCell(path).scanner.min_visible, 0.5);
  for (const auto& [bad, key] : std::vector<std::pair<std::string, std::string>>{
           {"  receiver: {baseline: 0, direction: [0, 1, 0]}", "scanner.receiver.baseline"},
           {"  receiver: {baseline: 30, direction: [0, 0, 0]}", "scanner.receiver.direction"},
           {"  receiver: {baseline: 30}", "scanner.receiver"},
           {"  receiver: [0, 30]", "scanner.receiver"},
           {"  receiver: [0, 0, 0]", "scanner.receiver: [0, 0, 0] is the emitter"},  // accepted before

           {"  receiver: {baseline: 30, direction: [0, 1, 0], angle: 3}", "scanner.receiver.angle"},
           {"  min_visible: 1.5", "scanner.min_visible"}}) {
    SCOPED_TRACE(bad);
    std::ofstream(path) << withReceiver(bad);
    try {
      loadCell(path);
      ADD_FAILURE() << "accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

TEST(PlanningCell, UnknownKeyAndBadValuesNameTheKey) {
  const std::string good = formatCell(cellFromSimConfig(simPreset("paper")));
  struct Case {
    std::string from, to, expect;
  };
  const Case cases[] = {
      {"section_band:", "section_bnad:", "section_bnad"},
      {"radius: 15", "radius: -1", "sphere.radius"},
      {"radius: 15", "radius: abc", "sphere.radius"},
      {"program: abb-rapid", "program: cobol", "program"},
      {"setup: eye-to-hand", "setup: eye-on-hand", "setup"},
      {"poses: 20", "poses: 20\nposes: 12", "poses: key given twice"},
      // Each named by its own key (they said "robot: noise figures must be >= 0",
      // "nominal.uncertainty: expected >= 0", "scanner: x ranges must have min < max").
      {"position_sigma: ", "position_sigma: -", "robot.position_sigma: -"},
      {"translation_mm: ", "translation_mm: -", "nominal.uncertainty.translation_mm: -"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.to);
    std::string text = good;
    const auto at = text.find(c.from);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, c.from.size(), c.to);
    test::TempDir dir;
    const auto path = dir.path() / "cell.yaml";
    std::ofstream(path) << text;
    try {
      loadCell(path);
      FAIL() << "no exception";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cell.yaml"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(loadCell("/nonexistent/cell.yaml"), IoError);
}

TEST(PlanningGeometry, SimulatorPosesAreInViewWithTheirTrueCentres) {
  for (const char* preset : {"paper", "eye-in-hand"}) {
    SCOPED_TRACE(preset);
    const SimConfig cfg = simPreset(preset);
    const CellDescription cell = cellFromSimConfig(cfg);
    const SimulatedDataset sim = simulate(cfg, 3);
    for (const SimTruth::Sample& s : sim.truth.samples) {
      const PoseGeometry g = poseGeometry(cell, s.T_BE_true);
      EXPECT_LT((g.center_scanner - s.center_scanner).norm(), 1e-9);
      EXPECT_NEAR(g.section_radius, s.section_radius, 1e-9);
      EXPECT_TRUE(g.in_view) << s.scan << " margin " << g.view_margin;
      EXPECT_GT(g.arc_points, 50);
    }
  }
}

}  // namespace
}  // namespace spherecal
