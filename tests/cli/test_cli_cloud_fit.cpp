// SPDX-License-Identifier: BSD-3-Clause
// `spherecal fit` on a 3D cloud (real binary, real PCD files): detected without --sensor, the
// centre within the injected noise's prediction, the JSON's keys; a cloud holding no sphere
// of the certified radius refused with one line and exit 2.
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

}  // namespace
}  // namespace spherecal
