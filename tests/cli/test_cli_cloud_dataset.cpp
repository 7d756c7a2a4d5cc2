// SPDX-License-Identifier: BSD-3-Clause
// A 3D-cloud dataset (sensor: cloud, the simulator's depth camera) through every command on
// the real binary: calibrate, verify, apply (the clouds keep their y: in the flange frame the
// ball's points lie on the sphere about p_E), check without a cell, batch and report.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/io/profile.h"
#include "support/run_cli.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

/// The number of a result's `key: value` line (NaN when absent).
double cloudDatasetNumber(const std::string& result, const std::string& key) {
  std::smatch m;
  const std::regex re("\n" + key + ": ([-0-9.eE+]+)");
  return std::regex_search(result, m, re) ? std::stod(m[1].str()) : NAN;
}

/// p_E of a result file (sphere_center: [x, y, z]).
Eigen::Vector3d cloudDatasetSphereCentre(const std::string& result) {
  std::smatch m;
  const std::regex re(R"(sphere_center: \[([^,]+), ([^,]+), ([^\]]+)\])");
  if (!std::regex_search(result, m, re)) return Eigen::Vector3d::Constant(NAN);
  return {std::stod(m[1].str()), std::stod(m[2].str()), std::stod(m[3].str())};
}

TEST(CliCloudDataset, EveryCommandRunsOnClouds) {
  test::TempDir dir;
  const auto root = dir.path() / "archive";
  const auto sim = root / "cell";
  ASSERT_EQ(test::runCli("simulate --preset depth-camera --seed 7 --calibrate 12 --verify 3 --resolution 160,120 -q -o " +
                         test::q(sim))
                .exit_code,
            0);
  const auto manifest = test::q(sim / "dataset.yaml");
  const auto result = dir.path() / "r.yaml";
  const test::CliRun cal = test::runCli("calibrate " + manifest + " -q -o " + test::q(result));
  ASSERT_EQ(cal.exit_code, 0) << cal.err;

  const test::CliRun ver = test::runCli("verify " + test::q(result) + " " + manifest);
  EXPECT_EQ(ver.exit_code, 0) << ver.err;
  EXPECT_THAT(ver.out, HasSubstr("samples evaluated"));

  // apply: every cloud into the flange frame (eye-to-hand), where the ball is fixed: a good
  // share of the points lie within 10 % of R of the sphere about p_E (the rest is the table,
  // the boxes and the mixed pixels of each view).
  const auto applied = dir.path() / "flange.pcd";
  const test::CliRun app = test::runCli("apply " + test::q(result) + " " + manifest + " -o " + test::q(applied));
  ASSERT_EQ(app.exit_code, 0) << app.err;
  EXPECT_THAT(app.out, HasSubstr(" clouds, "));
  const std::string text = test::readText(result);
  const Eigen::Vector3d p = cloudDatasetSphereCentre(text);
  const double kR = cloudDatasetNumber(text, "sphere_radius");
  ASSERT_TRUE(p.allFinite() && std::isfinite(kR));
  const Profile cloud = loadCloud(applied);
  std::size_t on_sphere = 0;
  for (const auto& q : *cloud.cloud)
    if (std::abs((q.getVector3fMap().cast<double>() - p).norm() - kR) < 0.1 * kR) ++on_sphere;
  EXPECT_GT(on_sphere, 50u * 15u) << "of " << cloud.cloud->size();  // >= 50 ball points per cloud

  const test::CliRun chk = test::runCli("check " + manifest);
  EXPECT_EQ(chk.exit_code, 0) << chk.err;
  EXPECT_THAT(chk.out, HasSubstr("verdict"));
  EXPECT_THAT(chk.out, HasSubstr("models a line scanner"));  // a cell's prediction is not a cloud's

  const auto out = dir.path() / "batch";
  const test::CliRun bat = test::runCli("batch " + test::q(root) + " -o " + test::q(out) + " --quiet --no-loo");
  ASSERT_EQ(bat.exit_code, 0) << bat.err;
  EXPECT_THAT(test::readText(out / "summary.csv"), HasSubstr("cell/dataset.yaml,ok,"));
}

/// A small depth-camera dataset (8 calibrate clouds of 120 x 90) into `dir`; the exit code.
int simulateSmallCell(const std::filesystem::path& dir) {
  return test::runCli("simulate --preset depth-camera --seed 3 --calibrate 8 --verify 0 --resolution 120,90 -q -o " +
                      test::q(dir))
      .exit_code;
}

TEST(CliCloudDataset, RigidRadiusIsRefusedInOneLineNamingTheModel) {
  test::TempDir dir;
  const auto sim = dir.path() / "cell";
  ASSERT_EQ(simulateSmallCell(sim), 0);
  const auto result = dir.path() / "r.yaml";
  const test::CliRun cal =
      test::runCli("calibrate " + test::q(sim / "dataset.yaml") + " --model rigid+radius -q -o " + test::q(result));
  EXPECT_EQ(cal.exit_code, 2);
  // Refused before any cloud is fitted, in the dataset's words.
  EXPECT_THAT(cal.err, HasSubstr("model rigid+radius needs sections (laser profiles): a 3D cloud's sphere fit carries no "
                                 "section radius"));
  EXPECT_THAT(cal.err, HasSubstr("use model rigid, rigid+scale or affine"));
  EXPECT_EQ(std::count(cal.err.begin(), cal.err.end(), '\n'), 1) << cal.err;
  EXPECT_FALSE(std::filesystem::exists(result));
}

// A depth camera's dataset without `sensor: cloud` (the default is profile) was refused as
// implausible with "none of the checked causes ... alone explains it" (a review): the sensor
// is named, as the likely cause it is.
TEST(CliCloudDataset, CloudsReadAsProfilesNameTheSensor) {
  test::TempDir dir;
  const auto sim = dir.path() / "cell";
  ASSERT_EQ(simulateSmallCell(sim), 0);
  std::string manifest = test::readText(sim / "dataset.yaml");
  const std::size_t at = manifest.find("sensor: cloud\n");
  ASSERT_NE(at, std::string::npos) << manifest;
  std::ofstream(sim / "dataset.yaml") << manifest.erase(at, 14);
  const test::CliRun cal = test::runCli("calibrate " + test::q(sim / "dataset.yaml") + " -q --no-loo -o " +
                                        test::q(dir.path() / "r.yaml"));
  EXPECT_NE(cal.exit_code, 0);
  EXPECT_EQ(std::count(cal.err.begin(), cal.err.end(), '\n'), 1) << cal.err;
  EXPECT_THAT(cal.err, HasSubstr("sensor (8 of 8 calibrate scans spread in y like 3D clouds, which a profile's do not: "
                                 "a depth camera's clouds need the manifest's sensor: cloud)"));
  EXPECT_THAT(cal.err, ::testing::Not(HasSubstr("none of the checked causes")));
}

}  // namespace
}  // namespace spherecal
