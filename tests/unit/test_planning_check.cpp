// SPDX-License-Identifier: BSD-3-Clause
// planning: `check` flags the degenerate and weak patterns with the words of docs/planning.md
// and passes good sets.
#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "spherecal/planning/check.h"
#include "spherecal/planning/plan.h"

namespace spherecal {
namespace {

/// The flange pose with orientation R_BE that puts the sphere centre at c (scanner frame)
/// under the cell's nominal transform.
Eigen::Isometry3d poseFor(const CellDescription& cell, const Eigen::Matrix3d& R_BE, const Eigen::Vector3d& c) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_BE;
  T.translation() = cell.setup == Setup::EyeToHand ? Eigen::Vector3d(cell.T_nominal * c - R_BE * cell.sphere_center)
                                                   : Eigen::Vector3d(cell.sphere_center - R_BE * (cell.T_nominal * c));
  return T;
}

/// Sphere centres spread over the middle of the field of view, |y| = offset.
Eigen::Vector3d centreAt(const CellDescription& cell, int i, int n, double offset) {
  const FieldOfView& f = cell.scanner.fov;
  const double u = (i + 0.5) / n;
  // Deep in the field, where it is widest: a section of radius up to R fits across it.
  const double z = f.z_near + (f.z_far - f.z_near) * (0.68 + 0.06 * std::sin(7.0 * u));
  double x0, x1;
  f.xRange(z, x0, x1);
  const double x = 0.5 * (x0 + x1) + 0.03 * (x1 - x0) * std::cos(5.0 * u);
  return {x, (i % 2 ? 1 : -1) * offset, z};
}

Eigen::Matrix3d rot(const Eigen::Vector3d& deg) {
  const Eigen::Vector3d w = deg * (3.14159265358979323846 / 180);
  return w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

bool mentions(const PoseSetCheck& c, const std::string& words) {
  for (const CheckFinding& f : c.findings)
    if (f.message.find(words) != std::string::npos) return true;
  return false;
}

std::string all(const PoseSetCheck& c) {
  std::string s;
  for (const CheckFinding& f : c.findings) s += f.message + "\n";
  return s;
}

/// The verdict and findings, as bench/results/planning.md quotes them.
void info(const std::string& pattern, const PoseSetCheck& c) {
  const char* v = c.verdict == CheckVerdict::Good ? "good" : c.verdict == CheckVerdict::Weak ? "weak" : "degenerate";
  std::cout << "[ info ] " << ::testing::UnitTest::GetInstance()->current_test_info()->value_param() << " | "
            << pattern << " | " << v << " | predicted " << c.prediction.working_volume_rms_mm << " mm | "
            << c.usable << " in view | " << (c.findings.empty() ? std::string("-") : all(c)) << "\n";
}

class CheckPatterns : public ::testing::TestWithParam<const char*> {
protected:
  CellDescription cell = cellFromSimConfig(simPreset(GetParam()));
};

TEST_P(CheckPatterns, RandomFeasibleAndPlannedSetsPass) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    AlignedVector<Eigen::Isometry3d> poses;
    for (const PoseGeometry& g : randomFeasiblePoses(cell, 20, seed)) poses.push_back(g.T_BE);
    // Random feasible sets' predicted errors spread about 2x (0.030-0.055 mm on paper with the
    // receiver's visibility): nothing but the error limit may flag one, so it is raised here.
    CheckOptions loose;
    loose.max_error_mm = 0.1;
    const PoseSetCheck c = checkPoseSet(cell, poses, true, loose);
    info("random feasible 20, seed " + std::to_string(seed), c);
    EXPECT_EQ(c.verdict, CheckVerdict::Good) << all(c);
    EXPECT_EQ(c.usable, 20);
    EXPECT_TRUE(c.prediction.valid);
  }
  PlanOptions small;
  small.candidates = 600;
  // A nominal known to 1 mm / 0.3 deg (e.g. from a first calibration) leaves the planner the
  // whole band; with 3 mm / 1 deg the sections it can guarantee crowd one quarter of it.
  CellDescription known = cell;
  known.nominal_translation_mm = 1;
  known.nominal_rotation_deg = 0.3;
  AlignedVector<Eigen::Isometry3d> planned;
  for (const PoseGeometry& g : planPoses(known, 5, small).poses) planned.push_back(g.T_BE);
  const PoseSetCheck c = checkPoseSet(cell, planned, true, {});
  info("planned 20", c);
  EXPECT_EQ(c.verdict, CheckVerdict::Good) << all(c);
}

TEST_P(CheckPatterns, RotationsAboutOneAxisAreRefusedInTheSolversWords) {
  AlignedVector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 20; ++i)
    poses.push_back(poseFor(cell, cell.reference_rotation * rot({0, 0, -40.0 + 4.0 * i}), centreAt(cell, i, 20, 8.0)));
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  info("rotations about one axis", c);
  EXPECT_EQ(c.usable, 20) << all(c);
  EXPECT_EQ(c.verdict, CheckVerdict::Degenerate) << all(c);
  EXPECT_TRUE(mentions(c, "the robot rotations are all about one axis")) << all(c);
}

TEST_P(CheckPatterns, TranslationsOnlyAreRefused) {
  AlignedVector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(poseFor(cell, cell.reference_rotation, centreAt(cell, i, 20, 4.0 + 0.4 * i)));
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  info("translations only", c);
  EXPECT_EQ(c.usable, 20) << all(c);
  EXPECT_EQ(c.verdict, CheckVerdict::Degenerate) << all(c);
  EXPECT_TRUE(mentions(c, "the robot rotations are all equal")) << all(c);
  // With the sphere centre given, translations alone determine the transform.
  const PoseSetCheck given = checkPoseSet(cell, poses, false, {});
  info("translations only, centre given", given);
  EXPECT_NE(given.verdict, CheckVerdict::Degenerate) << all(given);
}

/// A dataset of calibrate samples at these poses (no scans), as `check MANIFEST` reads it.
Dataset datasetOf(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses) {
  Dataset ds;
  ds.setup = cell.setup;
  ds.sphere_radius = cell.sphere_radius;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    DatasetSample s;
    s.scan = "scans/" + std::to_string(i) + ".pcd";
    s.T_BE = poses[i];
    ds.samples.push_back(s);
  }
  return ds;
}

std::string all(const PoseOnlyCheck& c) {
  std::string s;
  for (const CheckFinding& f : c.findings) s += f.message + "\n";
  return s;
}

// `check` without a cell: the poses alone. The rotation patterns calibrate refuses
// are refused in its words; a good set passes; a repeated pose is named.
TEST_P(CheckPatterns, PosesAloneJudgeTheRotationsAndRepeats) {
  AlignedVector<Eigen::Isometry3d> good;
  for (const PoseGeometry& g : randomFeasiblePoses(cell, 20, 1)) good.push_back(g.T_BE);
  const PoseOnlyCheck ok = checkPosesAlone(datasetOf(cell, good), {});
  EXPECT_EQ(ok.verdict, CheckVerdict::Good) << all(ok);
  EXPECT_EQ(ok.poses, 20);
  EXPECT_GT(ok.rotation_spread_deg(0), 1.0);

  AlignedVector<Eigen::Isometry3d> one_axis, same;
  for (int i = 0; i < 20; ++i) {
    one_axis.push_back(poseFor(cell, cell.reference_rotation * rot({0, 0, -40.0 + 4.0 * i}), centreAt(cell, i, 20, 8.0)));
    same.push_back(poseFor(cell, cell.reference_rotation, centreAt(cell, i, 20, 4.0 + 0.4 * i)));
  }
  const PoseOnlyCheck c1 = checkPosesAlone(datasetOf(cell, one_axis), {});
  EXPECT_EQ(c1.verdict, CheckVerdict::Degenerate) << all(c1);
  ASSERT_FALSE(c1.findings.empty());
  EXPECT_NE(c1.findings.front().message.find("the robot rotations are all about one axis"), std::string::npos) << all(c1);
  const PoseOnlyCheck c2 = checkPosesAlone(datasetOf(cell, same), {});
  EXPECT_EQ(c2.verdict, CheckVerdict::Degenerate) << all(c2);
  EXPECT_NE(all(c2).find("the robot rotations are all equal"), std::string::npos) << all(c2);
  Dataset given = datasetOf(cell, same);
  given.sphere_center = cell.sphere_center;  // translations alone then determine it
  EXPECT_NE(checkPosesAlone(given, {}).verdict, CheckVerdict::Degenerate);

  // Rotations +-30 deg about the flange's z and +-4 deg about its x: mostly about z, so the
  // centre along z is weak and the fix is tilts about x and y (the message said "spread 2.8
  // deg about z; add poses tilted about that axis", the opposite).
  AlignedVector<Eigen::Isometry3d> about_z;
  for (int i = 0; i < 12; ++i)
    about_z.push_back(poseFor(cell, cell.reference_rotation * rot({(i % 2 ? 4.0 : -4.0), 0, -30.0 + 60.0 * i / 11}),
                              centreAt(cell, i, 12, 8.0)));
  const PoseOnlyCheck cz = checkPosesAlone(datasetOf(cell, about_z), {});
  EXPECT_EQ(cz.verdict, CheckVerdict::Weak) << all(cz);
  EXPECT_NE(all(cz).find("the rotations are mostly about"), std::string::npos) << all(cz);
  EXPECT_NE(all(cz).find("add poses tilted about axes perpendicular to it"), std::string::npos) << all(cz);
  EXPECT_GT(std::abs(cz.rotation_axes.col(0).dot(Eigen::Vector3d::UnitZ())), 0.99) << cz.rotation_axes;

  AlignedVector<Eigen::Isometry3d> repeated = good;
  repeated[7] = repeated[3];
  const PoseOnlyCheck c3 = checkPosesAlone(datasetOf(cell, repeated), {});
  EXPECT_EQ(c3.verdict, CheckVerdict::Weak) << all(c3);
  EXPECT_NE(all(c3).find("scans/7.pcd repeats the pose of scans/3.pcd"), std::string::npos) << all(c3);
  // With a cell, the same finding (it was made without a cell only).
  const PoseSetCheck with_cell = checkPoseSet(cell, repeated, true, {});
  EXPECT_NE(all(with_cell).find("pose 8 repeats the pose of pose 4"), std::string::npos) << all(with_cell);
  EXPECT_NE(with_cell.verdict, CheckVerdict::Good);
  const PoseOnlyCheck few = checkPosesAlone(datasetOf(cell, AlignedVector<Eigen::Isometry3d>(good.begin(), good.begin() + 3)), {});
  EXPECT_EQ(few.verdict, CheckVerdict::Degenerate) << all(few);
  EXPECT_NE(all(few).find("3 calibrate poses, need at least 5"), std::string::npos) << all(few);
}

TEST_P(CheckPatterns, SectionsNearTheEquatorAreWeak) {
  AlignedVector<Eigen::Isometry3d> poses;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-20, 20);
  for (int i = 0; i < 20; ++i)
    poses.push_back(poseFor(cell, cell.reference_rotation * rot({u(rng), u(rng), u(rng)}), centreAt(cell, i, 20, 0.5)));
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  info("sections near the equator", c);
  EXPECT_EQ(c.usable, 20) << all(c);
  EXPECT_EQ(c.verdict, CheckVerdict::Weak) << all(c);
  EXPECT_TRUE(mentions(c, "sections all near the equator")) << all(c);
}

TEST_P(CheckPatterns, SphereOutOfViewIsNamed) {
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : randomFeasiblePoses(cell, 20, 9)) poses.push_back(g.T_BE);
  const FieldOfView& f = cell.scanner.fov;
  // Pose 4: centre beyond the far limit; pose 7: the laser plane misses the sphere.
  poses[3] = poseFor(cell, poses[3].linear(), Eigen::Vector3d(0, 5, f.z_far + 2 * (f.z_far - f.z_near)));
  poses[6] = poseFor(cell, poses[6].linear(), Eigen::Vector3d(0, 1.5 * cell.sphere_radius, 0.5 * (f.z_near + f.z_far)));
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  info("2 of 20 out of view", c);
  EXPECT_EQ(c.verdict, CheckVerdict::Weak) << all(c);
  EXPECT_EQ(c.usable, 18);
  EXPECT_TRUE(mentions(c, "pose 4: sphere out of view")) << all(c);
  EXPECT_TRUE(mentions(c, "pose 7: sphere out of view")) << all(c);
  // All out of view: nothing to solve, refused.
  for (auto& p : poses) p = poses[3];
  EXPECT_EQ(checkPoseSet(cell, poses, true, {}).verdict, CheckVerdict::Degenerate);
}

TEST_P(CheckPatterns, NarrowTiltsNameTheWeakDirection) {
  // Tilts of +-1.5 deg (above the solver's 1 deg refusal) with the centre estimated: the
  // centre cannot be separated well from the translation.
  AlignedVector<Eigen::Isometry3d> poses;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  for (int i = 0; i < 20; ++i)
    poses.push_back(poseFor(cell, cell.reference_rotation * rot({u(rng), u(rng), 30 * u(rng)}),
                            centreAt(cell, i, 20, 3.0 + 0.45 * i)));
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  info("tilts +-2.5 deg", c);
  EXPECT_EQ(c.usable, 20) << all(c);
  EXPECT_EQ(c.verdict, CheckVerdict::Weak) << all(c);
  EXPECT_TRUE(mentions(c, "weakly determined")) << all(c);
  EXPECT_TRUE(mentions(c, "by 20 deg or more")) << all(c);
}

// A triangulation profiler's receiver sits off the laser plane (here 70 mm along -y
// of a range-convention head, C = S), so a sphere centre on its side of the plane turns the lit
// arc away from it. The issue's pose: centre (-0.40, -10.51, 74.1) mm with R 15.
class ReceiverShadow : public ::testing::Test {
protected:
  static SimConfig scene() {
    SimConfig cfg = simPreset("clean");
    cfg.scanner.height_convention = false;
    cfg.scanner.receiver_y = -70;
    return cfg;
  }
  SimConfig cfg = scene();
  CellDescription cell = cellFromSimConfig(cfg);
  const Eigen::Vector3d shadow_centre{-0.40, -10.51, 74.1};
};

TEST_F(ReceiverShadow, TheIssuesPoseIsInTheShadowOfPlanCheckAndTheSimulator) {
  ASSERT_TRUE(cell.scanner.receiver);
  EXPECT_TRUE(cell.scanner.receiver->isApprox(Eigen::Vector3d(0, -70, 0)));
  const Eigen::Isometry3d shadow = poseFor(cell, cell.reference_rotation, shadow_centre);
  const Eigen::Vector3d mirrored_centre(shadow_centre.x(), -shadow_centre.y(), shadow_centre.z());
  const Eigen::Isometry3d mirrored = poseFor(cell, cell.reference_rotation, mirrored_centre);
  const PoseGeometry g = poseGeometry(cell, shadow);
  EXPECT_TRUE(g.shadowed);
  EXPECT_LT(g.visible_fraction, 0.05);
  EXPECT_FALSE(poseFeasible(cell, g));
  const PoseGeometry m = poseGeometry(cell, mirrored);
  EXPECT_FALSE(m.shadowed);
  EXPECT_DOUBLE_EQ(m.visible_fraction, 1.0);
  // The simulator agrees: no finite point in the shadow, the whole arc on the other side.
  const SimulatedDataset sim = simulateAtPoses(cfg, {shadow, mirrored}, 1);
  const auto finite = finiteProfiles(sim);
  EXPECT_EQ(finite[0]->size(), 0u);
  EXPECT_GT(static_cast<double>(finite[1]->size()), 0.9 * m.arc_points);
  // Without a receiver in the cell the same pose is not flagged, and check says so.
  CellDescription blind = cell;
  blind.scanner.receiver.reset();
  EXPECT_FALSE(poseGeometry(blind, shadow).shadowed);

  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& p : randomFeasiblePoses(cell, 20, 3)) poses.push_back(p.T_BE);
  poses.push_back(shadow);
  const PoseSetCheck c = checkPoseSet(cell, poses, true, {});
  EXPECT_TRUE(c.visibility_checked);
  EXPECT_EQ(c.shadowed, 1) << all(c);
  EXPECT_EQ(c.usable, 20) << all(c);
  EXPECT_TRUE(mentions(c, "pose 21: in the receiver's shadow")) << all(c);
  EXPECT_TRUE(mentions(c, "on the receiver's side of the laser plane")) << all(c);
  EXPECT_TRUE(mentions(c, "other side of the laser plane (scanner y > 0)")) << all(c);
  const PoseSetCheck b = checkPoseSet(blind, poses, true, {});
  EXPECT_FALSE(b.visibility_checked);
  EXPECT_EQ(b.shadowed, 0);
}

TEST_F(ReceiverShadow, ASceneLikeTheIssuesPlansTwentyVisiblePoses) {
  PlanOptions quick;
  quick.candidates = 800;
  const PosePlan plan = planPoses(cell, 1, quick);
  ASSERT_EQ(plan.poses.size(), 20u);
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : plan.poses) {
    EXPECT_FALSE(g.shadowed);
    EXPECT_GE(g.visible_fraction, cell.scanner.min_visible);
    poses.push_back(g.T_BE);
  }
  // Every planned pose gives the simulator a profile with most of its predicted points.
  const SimulatedDataset sim = simulateAtPoses(cfg, poses, 2);
  const auto finite = finiteProfiles(sim);
  for (std::size_t i = 0; i < poses.size(); ++i)
    EXPECT_GT(static_cast<double>(finite[i]->size()), 0.7 * plan.poses[i].arc_points) << "pose " << i + 1;
  // A planner blind to the receiver puts some of its poses in the shadow of this scene.
  CellDescription blind = cell;
  blind.scanner.receiver.reset();
  int shadowed = 0;
  for (const PoseGeometry& g : planPoses(blind, 1, quick).poses) shadowed += poseGeometry(cell, g.T_BE).shadowed;
  std::cout << "[ info ] blind plan: " << shadowed << " of 20 poses in the receiver's shadow\n";
  EXPECT_GT(shadowed, 0);
}

INSTANTIATE_TEST_SUITE_P(BothSetups, CheckPatterns, ::testing::Values("paper", "eye-in-hand"),
                         [](const auto& info) { return std::string(info.param) == "paper" ? "EyeToHand" : "EyeInHand"; });

}  // namespace
}  // namespace spherecal
