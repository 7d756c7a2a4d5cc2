// SPDX-License-Identifier: BSD-3-Clause
// End-to-end tests of `spherecal fit`.
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <pcl/io/pcd_io.h>

#include "support/arc_synth.h"
#include "support/run_cli.h"

namespace {

using spherecal::test::runCli;
using spherecal::test::TempDir;
using ::testing::HasSubstr;
using ::testing::Not;

using spherecal::test::q;

TEST(CliFit, JsonHasTheSpecKeysAndTheTruth) {
  TempDir dir;
  spherecal::test::ArcSpec s;
  s.spike_fraction = 0.05;
  const double R = 15;
  std::mt19937 rng(11);
  const auto arc = spherecal::test::makeArc(s, rng);
  auto cloud = spherecal::test::toCloud<pcl::PointXYZ>(arc);
  pcl::PointXYZ nan;
  nan.x = nan.y = nan.z = std::nanf("");
  cloud->push_back(nan);
  cloud->is_dense = false;
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "scan.pcd").string(), *cloud), 0);
  const auto run = runCli("fit " + q(dir / "scan.pcd") + " --radius 15 --side -y --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["points"].get<int>(), s.n);
  const Eigen::Matrix3d P = spherecal::test::predictedCovariance(spherecal::test::cleanPoints(arc), arc.truth, s.noise);
  // 5 sigma of the prediction over the biweight's efficiency, plus float storage.
  const double tol = 5 * std::sqrt(P.diagonal().maxCoeff() / 0.85) + 2e-6 * s.cz;
  EXPECT_NEAR(j["section_radius"].get<double>(), s.r, tol);
  EXPECT_NEAR(j["circle_center"][0].get<double>(), s.cx, tol);
  EXPECT_NEAR(j["circle_center"][1].get<double>(), s.cz, tol);
  const double d = std::sqrt(R * R - s.r * s.r);
  EXPECT_NEAR(j["center_scanner"][1].get<double>(), -d, 5 * j["center_sigma"][1].get<double>());
  EXPECT_NEAR(j["center_scanner"][0].get<double>(), s.cx, tol);
  EXPECT_GT(j["center_sigma"][1].get<double>(), j["center_sigma"][0].get<double>());
  EXPECT_LT(j["inliers"].get<int>(), s.n);
  EXPECT_GT(j["rms"].get<double>(), 0.5 * s.noise);
  EXPECT_LT(j["rms"].get<double>(), 2.0 * s.noise);
  // Best's final-fit decision: white noise, so the decisions' tuning-4 circle is reported.
  EXPECT_LT(j["residual_correlation"].get<double>(), 0.2);
  EXPECT_EQ(j["final_tuning"].get<double>(), 4.0);
  // Human summary.
  const auto human = runCli("fit " + q(dir / "scan.pcd") + " --radius 15 --method paper");
  EXPECT_EQ(human.exit_code, 0) << human.err;
  EXPECT_THAT(human.out, HasSubstr("section radius"));
  EXPECT_THAT(human.out, HasSubstr("sphere centre (+y"));
  EXPECT_THAT(human.out, Not(HasSubstr("final fit at tuning")));  // best's only
  const auto best = runCli("fit " + q(dir / "scan.pcd") + " --radius 15");
  EXPECT_THAT(best.out, HasSubstr("final fit at tuning 4.00 (residual correlation 0."));
  const auto paper = runCli("fit " + q(dir / "scan.pcd") + " --radius 15 --method paper --json");
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  const nlohmann::json pj = nlohmann::json::parse(paper.out);
  EXPECT_TRUE(pj["residual_correlation"].is_null());
  EXPECT_TRUE(pj["final_tuning"].is_null());
}

TEST(CliFit, ErrorsExitTwoWithTheCulprit) {
  TempDir dir;
  auto missing = runCli("fit " + q(dir / "nope.pcd") + " --radius 15");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("nope.pcd"));
  EXPECT_TRUE(missing.out.empty());
  // A section radius far above the sphere radius: rejected with the numbers.
  spherecal::test::ArcSpec s;
  s.r = 14;
  std::mt19937 rng(1);
  auto cloud = spherecal::test::toCloud<pcl::PointXYZ>(spherecal::test::makeArc(s, rng));
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "big.pcd").string(), *cloud), 0);
  auto big = runCli("fit " + q(dir / "big.pcd") + " --radius 10 --method least-squares");
  EXPECT_EQ(big.exit_code, 2);
  EXPECT_THAT(big.err, HasSubstr("big.pcd"));
  EXPECT_THAT(big.err, HasSubstr("exceeds sphere radius 10 mm"));
  auto method = runCli("fit " + q(dir / "big.pcd") + " --radius 15 --method magic");
  EXPECT_EQ(method.exit_code, 2);
  EXPECT_THAT(method.err, HasSubstr("--method: unknown method 'magic'"));
  auto side = runCli("fit " + q(dir / "big.pcd") + " --radius 15 --side up");
  EXPECT_EQ(side.exit_code, 2);
  EXPECT_THAT(side.err, HasSubstr("--side"));
  auto radius = runCli("fit " + q(dir / "big.pcd") + " --radius -1");
  EXPECT_EQ(radius.exit_code, 2);
  EXPECT_THAT(radius.err, HasSubstr("--radius"));
  auto help = runCli("fit --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr("Example: spherecal fit"));
}

// All points of a profile at one point of the laser plane (a fuzzing case): every method
// says so, naming the file, instead of the consensus's "distance threshold 0" setter message.
TEST(CliFit, CoincidentPointsAreNoArcInTheFilesTerms) {
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> same, cloud;
  for (int k = 0; k < 50; ++k) same.push_back(pcl::PointXYZ(1.5f, 0.0f, 100.0f));
  for (int k = 0; k < 50; ++k) cloud.push_back(pcl::PointXYZ(1.5f, 2.0f, 100.0f));
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "same.pcd").string(), same), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "same_cloud.pcd").string(), cloud), 0);
  for (const char* method : {"best", "paper", "least-squares"}) {
    SCOPED_TRACE(method);
    const auto run = runCli("fit " + q(dir / "same.pcd") + " --radius 15 --json --method " + method);
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_TRUE(run.out.empty()) << run.out;
    EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
    EXPECT_THAT(run.err, HasSubstr("same.pcd: profile fit: all 50 points coincide at (x, z) = (1.5, 100) mm: no arc"));
    EXPECT_THAT(run.err, Not(HasSubstr("threshold")));
  }
  const auto sphere = runCli("fit " + q(dir / "same_cloud.pcd") + " --radius 15 --sensor cloud");
  EXPECT_EQ(sphere.exit_code, 2);
  EXPECT_THAT(sphere.err, HasSubstr("same_cloud.pcd: all 50 points coincide at (1.5, 2, 100) mm: no sphere"));
}

}  // namespace
