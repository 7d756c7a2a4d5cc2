// SPDX-License-Identifier: BSD-3-Clause
// `calibrate --robot-sigma / --gate`: the solver's knobs reach the CLI, are
// checked before any profile is read, and change what the solver does.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "spherecal/io/result.h"
#include "support/run_cli.h"

namespace {

using spherecal::test::CliRun;
using spherecal::test::lineCount;
using spherecal::test::runCli;
using spherecal::test::TempDir;

const std::string kManifest = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand/dataset.yaml";

TEST(CliSolverOptions, BadValuesAreOneLineNamingTheOptionAndWriteNothing) {
  TempDir tmp;
  for (const std::string bad : {"--robot-sigma -1", "--gate 0", "--robot-sigma nan"}) {
    const CliRun run = runCli("calibrate '" + kManifest + "' -o '" + (tmp / "r.yaml").string() + "' -q " + bad);
    EXPECT_EQ(run.exit_code, 2) << bad;
    EXPECT_EQ(lineCount(run.err), 1) << run.err;
    EXPECT_NE(run.err.find(bad.substr(0, bad.find(' '))), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(tmp / "r.yaml"));
  }
}

TEST(CliSolverOptions, RobotSigmaAndGateChangeTheSolve) {
  TempDir tmp;
  const auto run = [&](const std::string& extra, const std::string& name) {
    const CliRun r = runCli("calibrate '" + kManifest + "' --no-loo -q -o '" + (tmp / name).string() + "' " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return spherecal::readResult(tmp / name);
  };
  const spherecal::CalibrationResult def = run("", "def.yaml");
  const spherecal::CalibrationResult same = run("--gate 4.03", "same.yaml");
  EXPECT_EQ(def.transform.matrix(), same.transform.matrix()) << "the default gate is 4.03";
  // The default estimates the robot noise; --robot-sigma overrides it.
  ASSERT_TRUE(def.robot_noise && def.robot_noise->estimated);
  EXPECT_GT(def.robot_noise->sigma_mm, 0.005);  // the sample's robot: 0.02 mm per axis
  EXPECT_LT(def.robot_noise->sigma_mm, 0.04);
  const spherecal::CalibrationResult given = run("--robot-sigma 0.05", "given.yaml");
  ASSERT_TRUE(given.robot_noise);
  EXPECT_FALSE(given.robot_noise->estimated);
  EXPECT_EQ(given.robot_noise->sigma_mm, 0.05);
  EXPECT_NE(def.transform.matrix(), given.transform.matrix());
  // A much larger robot noise flattens the centre covariances' weighting: another solve.
  const spherecal::CalibrationResult loose = run("--robot-sigma 1", "loose.yaml");
  EXPECT_NE(def.transform.matrix(), loose.transform.matrix());
  // A gate so tight that most samples are rejected leaves fewer used samples.
  const spherecal::CalibrationResult tight = run("--gate 0.5", "tight.yaml");
  EXPECT_LT(tight.calibrate.count, def.calibrate.count);
}

}  // namespace

// --estimate-robot-rotation: off by default, nothing reported; on, the bundled
// sample's poses (eye-to-hand, the sphere ~147 mm off the flange) separate the orientation
// component, which the result file and the summary report; it reads back from the file.
TEST(CliSolverOptions, EstimateRobotRotationIsReportedWhenAsked) {
  TempDir tmp;
  const CliRun off = runCli("calibrate '" + kManifest + "' --no-loo -q -o '" + (tmp / "off.yaml").string() + "'");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  const spherecal::CalibrationResult r_off = spherecal::readResult(tmp / "off.yaml");
  ASSERT_TRUE(r_off.robot_noise);
  EXPECT_FALSE(r_off.robot_noise->rotation_sigma_deg);
  EXPECT_EQ(off.out.find("orientation"), std::string::npos) << off.out;
  const CliRun on = runCli("calibrate '" + kManifest + "' --no-loo --estimate-robot-rotation -o '" +
                           (tmp / "on.yaml").string() + "'");
  ASSERT_EQ(on.exit_code, 0) << on.err;
  const spherecal::CalibrationResult r_on = spherecal::readResult(tmp / "on.yaml");
  ASSERT_TRUE(r_on.robot_noise && r_on.robot_noise->rotation_sigma_deg) << on.out;
  EXPECT_GE(*r_on.robot_noise->rotation_sigma_deg, 0.0);
  EXPECT_LT(*r_on.robot_noise->rotation_sigma_deg, 1.0);  // a 0.02 mm class robot, not degrees
  EXPECT_NE(on.out.find("orientation"), std::string::npos) << on.out;
}

namespace {

// `sphere.radius: estimate` from a nominal 2 % above the bundled sample's 15 mm sphere: the
// estimate rejects it, calibrate runs again at R_eff, and the summary says both the nominal
// and the rounds (the result's note); the result still states the nominal as sphere_radius.
TEST(CliSolverOptions, ARadiusEstimateSaysItsNominalAndItsRounds) {
  TempDir tmp;
  const std::filesystem::path sample = std::filesystem::path(kManifest).parent_path();
  std::filesystem::copy(sample, tmp / "ds", std::filesystem::copy_options::recursive);
  const std::filesystem::path manifest = tmp / "ds" / "dataset.yaml";
  std::string text;
  {
    std::ifstream in(manifest);
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  const std::string given = "radius: 15\n";
  ASSERT_NE(text.find(given), std::string::npos) << text;
  text.replace(text.find(given), given.size(), "radius: estimate\n  nominal: 15.3\n");
  std::ofstream(manifest) << text;
  const CliRun run = runCli("calibrate '" + manifest.string() + "' --no-loo -o '" + (tmp / "r.yaml").string() + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("(estimated, nominal 15.3000 mm)"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find(std::string(spherecal::kRadiusRoundsNote) + "the nominal 15.3000 mm was rejected"),
            std::string::npos)
      << run.out;
  const spherecal::CalibrationResult r = spherecal::readResult(tmp / "r.yaml");
  ASSERT_TRUE(r.sphere_radius && r.sphere_radius_effective && r.sphere_radius_effective_sigma);
  EXPECT_EQ(*r.sphere_radius, 15.3);
  EXPECT_TRUE(r.sphere_radius_estimated);
  // The sample's sphere is 15 mm: the estimate lands there, not near the nominal.
  EXPECT_NEAR(*r.sphere_radius_effective, 15.0, 5 * *r.sphere_radius_effective_sigma);
}

}  // namespace
