// SPDX-License-Identifier: BSD-3-Clause
// apply: profile transform (both point types, both setups), dataset cloud against the
// simulator's truth, PCD output.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "spherecal/calibration/apply.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"

namespace {

using spherecal::CalibrationResult;
using spherecal::Setup;

Eigen::Isometry3d randomPose(std::mt19937& rng, double translation_mm) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = translation_mm * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

/// Float storage of a coordinate of magnitude `m` (mm) rounds by up to m * eps / 2, per
/// coordinate, on input and output; 4x covers both plus the rotation's mixing of axes.
double floatTolerance(double magnitude_mm) {
  return 4.0 * magnitude_mm * std::numeric_limits<float>::epsilon();
}

template <typename PointT>
class TransformProfileTest : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(TransformProfileTest, PointTypes);

template <typename PointT>
void setIntensity(PointT&, float) {}
void setIntensity(pcl::PointXYZI& p, float v) { p.intensity = v; }

TYPED_TEST(TransformProfileTest, MapsScannerPointsIntoTheTargetFrame) {
  using PointT = TypeParam;
  constexpr double kTranslation = 800.0;  // mm, cell scale
  for (unsigned seed = 1; seed <= 5; ++seed) {
    for (Setup setup : {Setup::EyeToHand, Setup::EyeInHand}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " " + spherecal::toString(setup));
      std::mt19937 rng(seed);
      const Eigen::Isometry3d M = randomPose(rng, kTranslation);     // T_BC or T_EC
      const Eigen::Isometry3d T_BE = randomPose(rng, kTranslation);
      // Expected target-frame point of a scanner point c, from the model of formats.md.
      auto expected = [&](const Eigen::Vector3d& c) -> Eigen::Vector3d {
        return setup == Setup::EyeToHand ? Eigen::Vector3d(T_BE.inverse() * (M * c))
                                         : Eigen::Vector3d(T_BE * (M * c));
      };
      pcl::PointCloud<PointT> profile;
      std::uniform_real_distribution<double> u(-50.0, 50.0);
      for (int i = 0; i < 50; ++i) {
        PointT p;
        p.x = static_cast<float>(u(rng));
        p.y = 0.f;
        p.z = static_cast<float>(100.0 + u(rng));
        setIntensity(p, static_cast<float>(i));
        profile.push_back(p);
      }
      PointT invalid;
      invalid.x = invalid.y = invalid.z = std::numeric_limits<float>::quiet_NaN();
      profile.push_back(invalid);
      profile.is_dense = false;
      profile.header.frame_id = "scanner";

      CalibrationResult cal;
      cal.setup = setup;
      cal.transform = spherecal::ScannerTransform::rigid(M);
      const pcl::PointCloud<PointT> out = spherecal::transformProfile(profile, cal, T_BE);
      ASSERT_EQ(out.size(), profile.size());
      EXPECT_EQ(out.width, profile.width);
      EXPECT_EQ(out.height, profile.height);
      EXPECT_FALSE(out.is_dense);
      EXPECT_EQ(out.header.frame_id, "scanner");
      const double tol = floatTolerance(3 * kTranslation);
      for (std::size_t i = 0; i + 1 < profile.size(); ++i) {
        const Eigen::Vector3d c(profile[i].x, profile[i].y, profile[i].z);
        const Eigen::Vector3d e = expected(c);
        EXPECT_NEAR(out[i].x, e.x(), tol);
        EXPECT_NEAR(out[i].y, e.y(), tol);
        EXPECT_NEAR(out[i].z, e.z(), tol);
        if constexpr (std::is_same_v<PointT, pcl::PointXYZI>) {
          EXPECT_EQ(out[i].intensity, profile[i].intensity);
        }
      }
      EXPECT_TRUE(std::isnan(out.back().x));
    }
  }
}

TEST(ScannerToTarget, SatisfiesTheCalibrationModel) {
  // eye-to-hand: T_BC c = T_BE p_E  =>  scannerToTarget * c = p_E;
  // eye-in-hand: T_BE T_EC c = p_B  =>  scannerToTarget * c = p_B.
  std::mt19937 rng(7);
  const Eigen::Isometry3d M = randomPose(rng, 500), T_BE = randomPose(rng, 500);
  const Eigen::Vector3d c(3, 4, 120);
  const Eigen::Vector3d p_E = T_BE.inverse() * (M * c);
  const Eigen::Vector4d got_e = spherecal::scannerToTarget(Setup::EyeToHand, spherecal::ScannerTransform::rigid(M), T_BE) *
                                c.homogeneous();
  EXPECT_LT((got_e.head<3>() - p_E).norm(), 1e3 * std::numeric_limits<double>::epsilon() * 1e3);
  const Eigen::Vector3d p_B = T_BE * (M * c);
  const Eigen::Vector4d got_b = spherecal::scannerToTarget(Setup::EyeInHand, spherecal::ScannerTransform::rigid(M), T_BE) *
                                c.homogeneous();
  EXPECT_LT((got_b.head<3>() - p_B).norm(), 1e3 * std::numeric_limits<double>::epsilon() * 1e3);
  EXPECT_EQ(spherecal::applyTargetFrame(Setup::EyeToHand), "flange");
  EXPECT_EQ(spherecal::applyTargetFrame(Setup::EyeInHand), "base");
}

// transformProfile is defined in its header: a PointXYZRGB profile maps without
// PCL_NO_PRECOMPILE (it failed to link before), its colour copied.
TEST(TransformProfile, AnyPointTypeWithXYZMapsWithItsOtherFields) {
  pcl::PointCloud<pcl::PointXYZRGB> in;
  in.push_back(pcl::PointXYZRGB(1.5f, 0.0f, 100.0f, 10, 20, 30));
  in.push_back(pcl::PointXYZRGB(-2.0f, 0.0f, 99.0f, 40, 50, 60));
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topRightCorner<3, 1>() = Eigen::Vector3d(5, -1, 2);
  const pcl::PointCloud<pcl::PointXYZRGB> out = spherecal::transformProfile(in, M);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].x, 6.5f);
  EXPECT_EQ(out[1].z, 101.0f);
  EXPECT_EQ(out[1].r, 40);
  EXPECT_EQ(out[1].b, 60);
}

TEST(TransformProfile, RejectsABadMatrix) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(1, 0, 2));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = std::numeric_limits<double>::quiet_NaN();
  try {
    spherecal::transformProfile(cloud, m);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
  m = Eigen::Matrix4d::Identity();
  m(3, 0) = 1;
  try {
    spherecal::transformProfile(cloud, m);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("last row"), std::string::npos) << e.what();
  }
}

/// A simulated dataset without contaminations (Gaussian range noise only), for the
/// "points within noise of the true sphere" check.
spherecal::SimConfig noiseOnlyConfig(const std::string& preset) {
  spherecal::SimConfig c = spherecal::simPreset(preset);
  c.n_calibrate = 6;
  c.n_verify = 2;
  c.scanner.points = 200;
  c.scanner.end_cluster_prob = 0;
  c.scanner.spike_prob = 0;
  c.scanner.ramp_amplitude = 0;
  c.scanner.background = false;
  c.robot.gross_errors = 0;
  return c;
}

CalibrationResult trueCalibration(const spherecal::SimTruth& truth) {
  CalibrationResult cal;
  cal.setup = truth.setup;
  cal.transform = spherecal::ScannerTransform::rigid(truth.T_true);
  cal.sphere_center = truth.sphere_center;
  cal.method = "truth";
  return cal;
}

/// Largest | |p - centre| - R | over the cloud.
double maxSphereDistance(const pcl::PointCloud<spherecal::PointXYZIS>& cloud,
                         const Eigen::Vector3d& center, double radius) {
  double worst = 0;
  for (const auto& p : cloud.points)
    worst = std::max(worst, std::abs((Eigen::Vector3d(p.x, p.y, p.z) - center).norm() - radius));
  return worst;
}

TEST(ApplyCalibration, TrueCalibrationPutsPointsOnTheTrueSphere) {
  for (const std::string preset : {"clean", "eye-in-hand"}) {
    for (std::uint64_t seed : {11u, 12u}) {
      SCOPED_TRACE(preset + " seed " + std::to_string(seed));
      const spherecal::SimConfig config = noiseOnlyConfig(preset);
      const spherecal::SimulatedDataset sim = spherecal::simulate(config, seed);
      const spherecal::SimTruth& truth = sim.truth;
      const CalibrationResult cal = trueCalibration(truth);
      const spherecal::ProfileSource source = [&](std::size_t i) {
        return pcl::PointCloud<pcl::PointXYZI>::ConstPtr(sim.profiles.at(i));
      };
      // Largest range noise of the scanner model (sigma / cos_floor^p), 5 sigma, plus float
      // storage of coordinates of cell scale.
      const double range_sigma_max =
          config.scanner.noise_sigma /
          std::pow(config.scanner.noise_cos_floor, config.scanner.noise_incidence_power);
      const double magnitude = truth.T_true.translation().norm() + truth.sphere_center.norm() + 500;
      const double scan_bound = 5 * range_sigma_max + floatTolerance(magnitude);

      // 1. With the TRUE robot poses only the scanner noise remains.
      spherecal::Dataset true_poses = sim.dataset;
      for (std::size_t i = 0; i < true_poses.samples.size(); ++i)
        true_poses.samples[i].T_BE = truth.samples[i].T_BE_true;
      const auto cloud = spherecal::applyCalibration(cal, true_poses, source);
      ASSERT_GT(cloud.size(), 100u);
      EXPECT_TRUE(cloud.is_dense);
      EXPECT_EQ(cloud.width, cloud.size());
      EXPECT_LE(maxSphereDistance(cloud, truth.sphere_center, truth.sphere_radius_true), scan_bound);
      // Every sample contributes, tagged with its row index.
      std::vector<int> per_sample(sim.dataset.samples.size(), 0);
      for (const auto& p : cloud.points) ++per_sample.at(p.sample);
      for (std::size_t i = 0; i < per_sample.size(); ++i) EXPECT_GT(per_sample[i], 0) << "sample " << i;

      // 2. With the REPORTED poses the robot's repeatability adds: 5 sigma of the position
      // (3 axes) and of the rotation over the lever arm from the flange to the points.
      double lever = 0;  // largest distance of a point from the flange origin
      for (const auto& p : cloud.points) {
        const Eigen::Vector3d q(p.x, p.y, p.z);
        lever = std::max(lever, truth.setup == Setup::EyeToHand
                                    ? q.norm()
                                    : (truth.samples.at(p.sample).T_BE_true.inverse() * q).norm());
      }
      const double pose_bound = 5 * (std::sqrt(3.0) * config.robot.position_sigma +
                                     std::sqrt(3.0) * config.robot.rotation_sigma_deg * M_PI / 180 * lever);
      const auto reported = spherecal::applyCalibration(cal, sim.dataset, source);
      EXPECT_LE(maxSphereDistance(reported, truth.sphere_center, truth.sphere_radius_true),
                scan_bound + pose_bound);

      // 3. The check can fail: a calibration 0.5 mm off moves the points off the sphere.
      CalibrationResult off = cal;
      Eigen::Isometry3d shifted = cal.transform.isometry();
      shifted.translation().x() += 0.5;
      off.transform = spherecal::ScannerTransform::rigid(shifted);
      const auto moved = spherecal::applyCalibration(off, true_poses, source);
      EXPECT_GT(maxSphereDistance(moved, truth.sphere_center, truth.sphere_radius_true), scan_bound);
    }
  }
}

// A source that returns a null cloud (an embedder's bug or a missing scan) ended in
// SPHERECAL_ASSERT's "internal error", a std::logic_error no catch of spherecal::Error sees
// (an embedding review). calibrate rejects that sample with the reason; apply names it.
TEST(ApplyCalibration, ANullCloudFromTheSourceIsTheCallersInputNotAnInternalError) {
  const spherecal::SimulatedDataset sim = spherecal::simulate(noiseOnlyConfig("clean"), 5);
  const spherecal::ProfileSource source = [&](std::size_t i) {
    return i == 3 ? pcl::PointCloud<pcl::PointXYZI>::ConstPtr() : pcl::PointCloud<pcl::PointXYZI>::ConstPtr(sim.profiles.at(i));
  };
  spherecal::CalibrationOptions options;
  options.leave_one_out = false;
  const CalibrationResult r = spherecal::calibrate(sim.dataset, source, options);
  ASSERT_GT(r.samples.size(), 3u);
  EXPECT_FALSE(r.samples[3].used);
  EXPECT_NE(r.samples[3].reason.find("the profile source gave no cloud (a null pointer)"), std::string::npos)
      << r.samples[3].reason;
  EXPECT_TRUE(r.samples[2].used);
  try {
    spherecal::applyCalibration(trueCalibration(sim.truth), sim.dataset, source);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("no cloud (a null pointer) for sample 3 ("), std::string::npos) << e.what();
  }
}

TEST(ApplyCalibration, RoleFilterSetupMismatchAndFiles) {
  const spherecal::SimConfig config = noiseOnlyConfig("clean");
  const spherecal::SimulatedDataset sim = spherecal::simulate(config, 5);
  spherecal::test::TempDir dir;
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion,
                                   spherecal::PcdEncoding::Binary);
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  const CalibrationResult cal = trueCalibration(sim.truth);

  // From files equals from memory (binary PCD keeps the floats).
  const auto from_files = spherecal::applyCalibration(cal, ds);
  const spherecal::ProfileSource source = [&](std::size_t i) {
    return pcl::PointCloud<pcl::PointXYZI>::ConstPtr(sim.profiles.at(i));
  };
  const auto from_memory = spherecal::applyCalibration(cal, ds, source);
  ASSERT_EQ(from_files.size(), from_memory.size());
  for (std::size_t i = 0; i < from_files.size(); ++i) {
    EXPECT_EQ(from_files[i].x, from_memory[i].x);
    EXPECT_EQ(from_files[i].sample, from_memory[i].sample);
  }

  spherecal::ApplyOptions verify_only;
  verify_only.role = spherecal::Role::Verify;
  const auto verify_cloud = spherecal::applyCalibration(cal, ds, verify_only);
  ASSERT_FALSE(verify_cloud.empty());
  for (const auto& p : verify_cloud.points)
    EXPECT_EQ(ds.samples.at(p.sample).role, spherecal::Role::Verify);
  EXPECT_LT(verify_cloud.size(), from_files.size());

  CalibrationResult wrong = cal;
  wrong.setup = Setup::EyeInHand;
  try {
    spherecal::applyCalibration(wrong, ds);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("dataset.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("setup"), std::string::npos) << e.what();
  }

  // Binary PCD with the five fields, read back identically.
  const auto pcd = dir / "cloud.pcd";
  spherecal::writeAppliedCloud(from_files, pcd);
  const std::string text = spherecal::test::readText(pcd);
  EXPECT_NE(text.find("FIELDS x y z intensity sample"), std::string::npos);
  EXPECT_NE(text.find("DATA binary"), std::string::npos);
  pcl::PointCloud<spherecal::PointXYZIS> back;
  ASSERT_EQ(pcl::io::loadPCDFile(pcd.string(), back), 0);
  ASSERT_EQ(back.size(), from_files.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].x, from_files[i].x);
    EXPECT_EQ(back[i].z, from_files[i].z);
    EXPECT_EQ(back[i].intensity, from_files[i].intensity);
    EXPECT_EQ(back[i].sample, from_files[i].sample);
  }
  EXPECT_THROW(spherecal::writeAppliedCloud({}, dir / "empty.pcd"), spherecal::InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir / "empty.pcd"));
}

}  // namespace
