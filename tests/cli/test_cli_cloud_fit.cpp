// SPDX-License-Identifier: BSD-3-Clause
// `spherecal fit` on a 3D cloud (real binary, real PCD files): detected without --sensor, the
// centre within the injected noise's prediction, the JSON's keys; a cloud holding no sphere
// of the certified radius refused with one line and exit 2. A profile whose y is noisy or
// tilted stays a profile (formats.md: y is ignored).
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <pcl/point_types.h>

#include "spherecal/io/profile.h"
#include "support/run_cli.h"
#include "support/sphere_synth.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

TEST(CliCloudFit, FitsACloudBeforeAPlaneAndRefusesAWrongBall) {
  test::TempDir dir;
  std::mt19937 rng(4);
  const Eigen::Vector3d c(20, -10, 700);
  const double R = 37.5, sigma = 0.5;
  std::vector<Eigen::Vector3d> pts = test::sphereCap(c, R, 3000, 75, sigma, rng);
  const std::vector<Eigen::Vector3d> plane = test::backgroundPlane(900, 20, -10, 300, 15000, c, R, sigma, rng);
  pts.insert(pts.end(), plane.begin(), plane.end());
  const auto path = dir.path() / "cloud.pcd";
  writeProfile(*test::toCloud<pcl::PointXYZ>(pts), path, PcdEncoding::Binary);

  const test::CliRun run = test::runCli("fit " + test::q(path) + " --radius 37.5 --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["sensor"], "cloud");
  EXPECT_EQ(j["planes"], 1);
  // 3000 points over a 75-degree cap, sd 0.5 mm along the ray: the centre's sd is ~0.03 mm
  // across and ~0.02 mm along the view (test_fit_sphere's prediction); 5 sd of the larger.
  const double tol = 5 * 0.03 * 1.5;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["center_scanner"][k].get<double>(), c(k), tol) << k;
  EXPECT_NEAR(j["free_radius"].get<double>(), R, 5 * j["free_radius_sigma"].get<double>());

  const test::CliRun text = test::runCli("fit " + test::q(path) + " --radius 37.5 --sensor cloud");
  EXPECT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("(3D cloud)"));
  EXPECT_THAT(text.out, HasSubstr("free radius"));

  const test::CliRun wrong = test::runCli("fit " + test::q(path) + " --radius 20");
  EXPECT_EQ(wrong.exit_code, 2);
  EXPECT_THAT(wrong.err, HasSubstr("cloud.pcd: no sphere of radius 20 +- 15 %"));
  EXPECT_EQ(test::lineCount(wrong.err), 1);
  const test::CliRun bad = test::runCli("fit " + test::q(path) + " --radius 37.5 --sensor lidar");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("--sensor: unknown sensor 'lidar'"));
}

// formats.md: a scan's y "is expected to be 0 and is ignored". A bundled profile with y noise
// of 0.01 mm, a tilt of 1 deg about z and one stray point 50 mm off the plane is still a
// profile without --sensor: the section keys, and the side as given (any y off the first
// point's made it a 3D cloud, whose centre ignored --side).
TEST(CliCloudFit, AProfileWithNoisyOrTiltedYStaysAProfile) {
  test::TempDir dir;
  const std::string scan = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand/scans/004.pcd";
  const Profile p = loadCloud(scan);
  std::mt19937 rng(9);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  pcl::PointCloud<pcl::PointXYZI> cloud = *p.cloud;
  for (pcl::PointXYZI& q : cloud) q.y = noise(rng) + std::tan(1.0f * 3.14159265f / 180.0f) * q.x;
  cloud[cloud.size() / 2].y = 50.0f;
  const auto path = dir.path() / "noisy_y.pcd";
  writeProfile(cloud, path, PcdEncoding::Binary);
  for (const std::string side : {"+y", "-y"}) {
    SCOPED_TRACE(side);
    const test::CliRun run = test::runCli("fit " + test::q(path) + " --radius 15 --side " + side + " --json");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const nlohmann::json j = nlohmann::json::parse(run.out);
    EXPECT_TRUE(j.contains("section_radius")) << run.out;
    EXPECT_TRUE(j.contains("circle_center")) << run.out;
    const test::CliRun plain = test::runCli("fit " + test::q(scan) + " --radius 15 --side " + side + " --json");
    ASSERT_EQ(plain.exit_code, 0) << plain.err;
    // y is ignored: the same fit as the file with y = 0.
    EXPECT_EQ(j["center_scanner"], nlohmann::json::parse(plain.out)["center_scanner"]);
    EXPECT_EQ(j["center_scanner"][1].get<double>() > 0, side == "+y");
  }
}

}  // namespace
}  // namespace spherecal
