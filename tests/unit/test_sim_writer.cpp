// SPDX-License-Identifier: BSD-3-Clause
// Writing simulated datasets: formats.md round trip through loadDataset/loadProfile, every
// pose convention and unit, byte-identical output per seed, truth file round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

using ScratchDir = spherecal::test::TempDir;

std::string slurp(const fs::path& p) { return spherecal::test::readText(p); }

SimConfig smallConfig(const std::string& preset) {
  SimConfig cfg = simPreset(preset);
  cfg.n_calibrate = 4;
  cfg.n_verify = 2;
  cfg.robot.gross_errors = std::min(cfg.robot.gross_errors, cfg.n_calibrate);
  return cfg;
}

/// Poses are written with round-trip decimal text; the conventions' conversions (Euler angles,
/// rotation vectors) lose a few ulps of the angles: 1e-12 rad and 1e-12 relative in length
/// cover both with margin while a unit or axis mistake is orders of magnitude larger.
constexpr double kRotTol = 1e-12;
constexpr double kRelLengthTol = 1e-12;

TEST(SimWriter, EveryConventionAndUnitLoadsBackWithTheSamePoses) {
  const SimulatedDataset sim = simulate(smallConfig("paper"), 21);
  for (PoseConvention conv : allPoseConventions()) {
    for (const std::string units : {"mm", "m"}) {
      SCOPED_TRACE(toString(conv) + " " + units);
      ScratchDir dir;
      writeSimulatedDataset(sim, dir.path(), conv, PcdEncoding::Binary, units);
      const Dataset ds = loadDataset(dir.path() / "dataset.yaml");
      EXPECT_EQ(ds.setup, Setup::EyeToHand);
      EXPECT_EQ(ds.units, units);
      EXPECT_EQ(ds.convention, conv);
      EXPECT_NEAR(ds.sphere_radius, sim.dataset.sphere_radius, kRelLengthTol * sim.dataset.sphere_radius);
      EXPECT_FALSE(ds.sphere_center.has_value());
      ASSERT_EQ(ds.samples.size(), sim.dataset.samples.size());
      for (std::size_t i = 0; i < ds.samples.size(); ++i) {
        const DatasetSample& got = ds.samples[i];
        const DatasetSample& want = sim.dataset.samples[i];
        EXPECT_EQ(got.scan, want.scan);
        EXPECT_EQ(got.role, want.role);
        EXPECT_EQ(got.side, want.side);
        const double scale = want.T_BE.translation().norm();
        EXPECT_LT((got.T_BE.translation() - want.T_BE.translation()).norm(), kRelLengthTol * scale);
        EXPECT_LT(Eigen::AngleAxisd(got.T_BE.linear() * want.T_BE.linear().transpose()).angle(), kRotTol);
      }
      // Scans: same finite points, in the manifest's units (float storage: 2 ulps).
      for (std::size_t i = 0; i < ds.samples.size(); ++i) {
        const Profile prof = loadProfile(ds.samples[i].scan_path, ds.unit_scale);
        const auto& cloud = *sim.profiles[i];
        std::vector<const pcl::PointXYZI*> finite;
        for (const pcl::PointXYZI& p : cloud)
          if (std::isfinite(p.x)) finite.push_back(&p);
        ASSERT_EQ(prof.cloud->size(), finite.size()) << ds.samples[i].scan;
        EXPECT_EQ(prof.points_in_file, cloud.size());
        for (std::size_t k = 0; k < finite.size(); ++k) {
          const pcl::PointXYZI& p = (*prof.cloud)[k];
          const double tol = 4 * std::numeric_limits<float>::epsilon() * std::max(1.0f, std::abs(finite[k]->z));
          EXPECT_NEAR(p.x, finite[k]->x, 4 * std::numeric_limits<float>::epsilon() * std::max(1.0f, std::abs(finite[k]->x)));
          EXPECT_NEAR(p.z, finite[k]->z, tol);
        }
      }
    }
  }
}

TEST(SimWriter, SameSeedWritesIdenticalFilesInEveryEncoding) {
  for (PcdEncoding enc : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed}) {
    SCOPED_TRACE(static_cast<int>(enc));
    ScratchDir a, b;
    writeSimulatedDataset(simulate(smallConfig("hard"), 8), a.path(), PoseConvention::Kuka, enc);
    writeSimulatedDataset(simulate(smallConfig("hard"), 8), b.path(), PoseConvention::Kuka, enc);
    std::size_t files = 0;
    for (const auto& entry : fs::recursive_directory_iterator(a.path())) {
      if (!entry.is_regular_file()) continue;
      ++files;
      const fs::path rel = fs::relative(entry.path(), a.path());
      EXPECT_EQ(slurp(entry.path()), slurp(b.path() / rel)) << rel;
    }
    EXPECT_EQ(files, 3u + 6u);  // dataset.yaml, poses.csv, truth.yaml, 6 scans
  }
}

TEST(SimWriter, EyeInHandWithGivenCentreAndAutoSides) {
  SimConfig cfg = smallConfig("eye-in-hand");
  cfg.write_sphere_center = true;
  cfg.write_sides = false;
  const SimulatedDataset sim = simulate(cfg, 5);
  ScratchDir dir;
  writeSimulatedDataset(sim, dir.path(), PoseConvention::Ur, PcdEncoding::BinaryCompressed, "m");
  const Dataset ds = loadDataset(dir.path() / "dataset.yaml");
  EXPECT_EQ(ds.setup, Setup::EyeInHand);
  ASSERT_TRUE(ds.sphere_center.has_value());
  EXPECT_LT((*ds.sphere_center - cfg.sphere_center).norm(), kRelLengthTol * cfg.sphere_center.norm());
  EXPECT_EQ(ds.center_side, kSideAuto);
  for (const DatasetSample& s : ds.samples) EXPECT_EQ(s.side, kSideAuto);
  EXPECT_EQ(slurp(dir.path() / "poses.csv").find("side"), std::string::npos);
}

TEST(SimWriter, ClutteredProfilesWriteAllTheirPointsAndLoadBack) {
  // A cluttered profile has more points than pixels; the PCD keeps every one.
  SimConfig cfg = smallConfig("clutter");
  cfg.scanner.clutter_prob = 1;
  const SimulatedDataset sim = simulate(cfg, 5);
  ScratchDir dir;
  writeSimulatedDataset(sim, dir.path(), PoseConvention::Quaternion, PcdEncoding::Binary);
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    SCOPED_TRACE(i);
    const Profile p = loadProfile(dir.path() / sim.dataset.samples[i].scan);
    EXPECT_GT(p.points_in_file, static_cast<std::size_t>(cfg.scanner.points));
    EXPECT_EQ(p.points_in_file, sim.profiles[i]->size());
    std::size_t finite = 0;
    for (const pcl::PointXYZI& q : *sim.profiles[i]) finite += std::isfinite(q.x);
    EXPECT_EQ(p.cloud->size(), finite);
  }
}

TEST(SimTruthFile, RoundTripIsExact) {
  const SimulatedDataset sim = simulate(smallConfig("hard"), 13);
  ScratchDir dir;
  writeTruth(sim.truth, dir.path() / "truth.yaml");
  const SimTruth t = readTruth(dir.path() / "truth.yaml");
  EXPECT_EQ(t.setup, sim.truth.setup);
  EXPECT_EQ(t.preset, "hard");
  EXPECT_EQ(t.seed, 13u);
  EXPECT_EQ(t.T_true.matrix(), sim.truth.T_true.matrix());
  EXPECT_EQ(t.sphere_center, sim.truth.sphere_center);
  EXPECT_EQ(t.sphere_radius_true, sim.truth.sphere_radius_true);
  EXPECT_EQ(t.sphere_radius_nominal, sim.truth.sphere_radius_nominal);
  ASSERT_EQ(t.samples.size(), sim.truth.samples.size());
  int gross = 0;
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    const SimTruth::Sample &a = t.samples[i], &b = sim.truth.samples[i];
    EXPECT_EQ(a.scan, b.scan);
    EXPECT_EQ(a.role, b.role);
    EXPECT_EQ(a.T_BE_true.matrix(), b.T_BE_true.matrix());
    EXPECT_EQ(a.center_scanner, b.center_scanner);
    EXPECT_EQ(a.section_radius, b.section_radius);
    EXPECT_EQ(a.side, b.side);
    EXPECT_EQ(a.gross_pose_error, b.gross_pose_error);
    gross += a.gross_pose_error;
  }
  EXPECT_EQ(gross, 2);
}

TEST(SimTruthFile, NamesThatNeedQuotesReadBack) {
  SimulatedDataset sim = simulate(smallConfig("hard"), 13);
  sim.truth.preset = "my cell: #2";
  sim.truth.samples[0].scan = "scans/a, b [1].pcd";
  sim.truth.samples[1].scan = "yes";
  ScratchDir dir;
  writeTruth(sim.truth, dir.path() / "truth.yaml");
  const SimTruth t = readTruth(dir.path() / "truth.yaml");
  EXPECT_EQ(t.preset, "my cell: #2");
  EXPECT_EQ(t.samples[0].scan, "scans/a, b [1].pcd");
  EXPECT_EQ(t.samples[1].scan, "yes");
}

TEST(SimTruthFile, BadFilesThrowNamingFileAndKey) {
  ScratchDir dir;
  EXPECT_THROW(readTruth(dir.path() / "missing.yaml"), IoError);
  const SimulatedDataset sim = simulate(smallConfig("clean"), 1);
  writeTruth(sim.truth, dir.path() / "truth.yaml");
  std::string text = slurp(dir.path() / "truth.yaml");
  const std::size_t pos = text.find("sphere_radius_true:");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, std::string("sphere_radius_true").size(), "sphere_radius_tru");
  std::ofstream(dir.path() / "bad.yaml") << text;
  try {
    readTruth(dir.path() / "bad.yaml");
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sphere_radius_true"), std::string::npos) << e.what();
  }
}

TEST(DatasetWriter, AHeadWithABowStatesItInTheManifestAndItReadsBack) {
  ScratchDir dir;
  SimConfig cfg = simPreset("paper-cell");
  cfg.n_calibrate = 6;
  cfg.n_verify = 0;
  const Dataset ds = simulate(cfg, 3).dataset;
  ASSERT_TRUE(ds.scanner);
  for (const char* units : {"mm", "m"}) {
    Dataset out = ds;
    out.units = units;
    out.unit_scale = std::string(units) == "m" ? 1000.0 : 1.0;
    writeDatasetFiles(out, dir.path() / "dataset.yaml", "poses.csv");
    const Dataset back = loadDataset(dir.path() / "dataset.yaml");
    ASSERT_TRUE(back.scanner) << units;
    EXPECT_NEAR(back.scanner->bow_mm, ds.scanner->bow_mm, 1e-12) << units;
    EXPECT_NEAR(back.scanner->fov_x_mm, ds.scanner->fov_x_mm, 1e-9) << units;
  }
  EXPECT_FALSE(simulate(smallConfig("clean"), 2).dataset.scanner);  // no bow, no key
}

TEST(DatasetWriter, RejectsUnknownUnitsAndMixedSides) {
  ScratchDir dir;
  Dataset ds = simulate(smallConfig("clean"), 2).dataset;
  ds.units = "inch";
  try {
    writeDatasetFiles(ds, dir.path() / "dataset.yaml", "poses.csv");
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("units"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("inch"), std::string::npos) << e.what();
  }
  ds.units = "mm";
  ds.samples[1].side = kSideAuto;
  EXPECT_THROW(writeDatasetFiles(ds, dir.path() / "dataset.yaml", "poses.csv"), InvalidInput);
  EXPECT_FALSE(fs::exists(dir.path() / "dataset.yaml"));
}

}  // namespace
}  // namespace spherecal
