// SPDX-License-Identifier: BSD-3-Clause
// `spherecal apply` end to end: a simulated dataset applied with its true calibration gives
// a binary PCD on the true sphere; roles; invalid input leaves no file.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <set>

#include <pcl/io/pcd_io.h>

#include "spherecal/calibration/apply.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::test::CliRun;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

using spherecal::test::q;

struct Fixture {
  spherecal::SimConfig config;
  spherecal::SimulatedDataset sim;
  fs::path manifest, calibration;
};

Fixture makeFixture(const TempDir& dir, const std::string& preset, std::uint64_t seed) {
  Fixture f;
  f.config = spherecal::simPreset(preset);
  f.config.n_calibrate = 6;
  f.config.n_verify = 3;
  f.config.scanner.points = 200;
  // Gaussian range noise only, so that "within noise of the sphere" has a bound.
  f.config.scanner.end_cluster_prob = 0;
  f.config.scanner.spike_prob = 0;
  f.config.scanner.ramp_amplitude = 0;
  f.config.scanner.background = false;
  f.config.robot.gross_errors = 0;
  f.sim = spherecal::simulate(f.config, seed);
  spherecal::writeSimulatedDataset(f.sim, dir / "ds", spherecal::PoseConvention::Quaternion,
                                   spherecal::PcdEncoding::Ascii);
  f.manifest = dir / "ds/dataset.yaml";
  // The TRUE calibration, as read back from truth.yaml.
  const spherecal::SimTruth truth = spherecal::readTruth(dir / "ds/truth.yaml");
  spherecal::CalibrationResult cal;
  cal.setup = truth.setup;
  cal.method = "best";
  cal.transform = spherecal::ScannerTransform::rigid(truth.T_true);
  cal.sphere_center = truth.sphere_center;
  f.calibration = dir / "true.result.yaml";
  spherecal::writeResult(cal, f.calibration);
  return f;
}

TEST(CliApply, TrueCalibrationPutsTheCloudOnTheTrueSphere) {
  for (const std::string preset : {"clean", "eye-in-hand"}) {
    SCOPED_TRACE(preset);
    TempDir dir;
    const Fixture f = makeFixture(dir, preset, 21);
    const spherecal::SimTruth& truth = f.sim.truth;
    const CliRun run = runCli("apply " + q(f.calibration) + " " + q(f.manifest) + " -o " +
                              q(dir / "cloud.pcd") + " --quiet");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.err, "");
    EXPECT_NE(run.out.find(preset == "clean" ? "flange frame" : "base frame"), std::string::npos) << run.out;
    const std::string header = readText(dir / "cloud.pcd").substr(0, 400);
    EXPECT_NE(header.find("FIELDS x y z intensity sample"), std::string::npos) << header;
    EXPECT_NE(header.find("DATA binary"), std::string::npos) << header;

    pcl::PointCloud<spherecal::PointXYZIS> cloud;
    ASSERT_EQ(pcl::io::loadPCDFile(dir.path().string() + "/cloud.pcd", cloud), 0);
    ASSERT_GT(cloud.size(), 100u);
    std::set<std::uint32_t> samples;
    for (const auto& p : cloud.points) samples.insert(p.sample);
    EXPECT_EQ(samples.size(), f.sim.dataset.samples.size());

    // Bound: 5 sigma of the largest range noise of the scanner model, of the robot's
    // position repeatability (3 axes) and of its rotation over the lever arm from the
    // flange to the points, plus the ascii PCD's and float's rounding.
    const auto& sc = f.config.scanner;
    const double range = 5 * sc.noise_sigma / std::pow(sc.noise_cos_floor, sc.noise_incidence_power);
    double lever = 0;
    for (const auto& p : cloud.points) {
      const Eigen::Vector3d v(p.x, p.y, p.z);
      lever = std::max(lever, truth.setup == spherecal::Setup::EyeToHand
                                  ? v.norm()
                                  : (truth.samples.at(p.sample).T_BE_true.inverse() * v).norm());
    }
    const double pose = 5 * std::sqrt(3.0) *
                        (f.config.robot.position_sigma + f.config.robot.rotation_sigma_deg * M_PI / 180 * lever);
    const double rounding = 1e-4 + 8 * std::numeric_limits<float>::epsilon() *
                                       (truth.T_true.translation().norm() + truth.sphere_center.norm() + 500);
    double worst = 0;
    for (const auto& p : cloud.points)
      worst = std::max(worst, std::abs((Eigen::Vector3d(p.x, p.y, p.z) - truth.sphere_center).norm() -
                                       truth.sphere_radius_true));
    EXPECT_LE(worst, range + pose + rounding);

    // --role verify: only the verify rows.
    const CliRun verify = runCli("apply " + q(f.calibration) + " " + q(f.manifest) + " -o " +
                                 q(dir / "verify.pcd") + " --role verify --quiet");
    ASSERT_EQ(verify.exit_code, 0) << verify.err;
    pcl::PointCloud<spherecal::PointXYZIS> vcloud;
    ASSERT_EQ(pcl::io::loadPCDFile(dir.path().string() + "/verify.pcd", vcloud), 0);
    ASSERT_FALSE(vcloud.empty());
    for (const auto& p : vcloud.points)
      EXPECT_EQ(f.sim.dataset.samples.at(p.sample).role, spherecal::Role::Verify) << p.sample;
  }
}

// A scan without a finite point (the sphere not seen) gives nothing to the cloud, and apply says
// which (it counted one profile fewer without naming it; found by a spec-conformance review).
TEST(CliApply, AScanWithoutAFinitePointIsNamed) {
  TempDir dir;
  const Fixture f = makeFixture(dir, "clean", 22);
  const std::string scan = f.sim.dataset.samples.at(3).scan;
  std::ofstream(f.manifest.parent_path() / scan)
      << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\nnan nan nan\nnan nan nan\n";
  const CliRun run = runCli("apply " + q(f.calibration) + " " + q(f.manifest) + " -o " + q(dir / "cloud.pcd") + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find(" from " + std::to_string(f.sim.dataset.samples.size() - 1) + " profiles"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("1 scan without a finite point, so nothing of it in the cloud: " + scan + "\n"),
            std::string::npos)
      << run.out;
}

TEST(CliApply, InvalidInputIsOneLineExitTwoAndNoFile) {
  TempDir dir;
  const Fixture f = makeFixture(dir, "clean", 3);
  const fs::path out = dir / "cloud.pcd";

  CliRun run = runCli("apply " + q(f.calibration) + " " + q(dir / "missing.yaml") + " -o " + q(out));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("missing.yaml"), std::string::npos) << run.err;
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_FALSE(fs::exists(out));

  spherecal::CalibrationResult other = spherecal::readResult(f.calibration);
  other.setup = spherecal::Setup::EyeInHand;
  spherecal::writeResult(other, dir / "other.result.yaml");
  run = runCli("apply " + q(dir / "other.result.yaml") + " " + q(f.manifest) + " -o " + q(out));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("setup"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));

  // A broken scan is named.
  std::ofstream(dir / "ds/scans/002.pcd") << "garbage\n";
  run = runCli("apply " + q(f.calibration) + " " + q(f.manifest) + " -o " + q(out) + " --quiet");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("002.pcd"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));

  run = runCli("apply " + q(f.calibration) + " " + q(f.manifest) + " -o " + q(out) + " --role both");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
