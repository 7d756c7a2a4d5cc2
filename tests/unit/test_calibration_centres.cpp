// SPDX-License-Identifier: BSD-3-Clause
// calibrate() on a centres-only dataset with known truth: centres from a known transform plus
// Gaussian noise; the recovered transform and the estimated noise within tolerances derived
// from the injected noise.
#include <cmath>
#include <random>
#include <string>

#include <pcl/memory.h>

#include <gtest/gtest.h>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"

namespace spherecal {
namespace {

constexpr int kPoses = 30;
constexpr int kUnknowns = 9;  // rotation, translation, sphere centre

struct Truth {
  Eigen::Isometry3d T_EC = Eigen::Isometry3d::Identity();
  Eigen::Vector3d p_B{700, -200, 150};
  AlignedVector<Eigen::Vector3d> centres;  // noise-free, sensor frame
};

/// Eye-in-hand, the sphere about 350 mm in front of the sensor. `sd` is the noise per sensor
/// axis; `state` writes it as the rows' stated covariance.
Dataset centresDataset(std::uint64_t seed, const Eigen::Vector3d& sd, bool state, Truth& truth) {
  std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> ua(-0.7, 0.7), ut(-60, 60);
  truth.T_EC.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(2, 1, -1).normalized()).toRotationMatrix();
  truth.T_EC.translation() = Eigen::Vector3d(-20, 45, 90);
  Dataset ds;
  ds.manifest_path = "centres.yaml";
  ds.setup = Setup::EyeInHand;
  ds.sphere_radius = 20;
  ds.centres_only = true;
  for (int i = 0; i < kPoses; ++i) {
    DatasetSample s;
    s.line = i + 2;
    s.scan = "row " + std::to_string(i);
    s.T_BE.linear() = (Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitX()) *
                       Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(3 * ua(rng), Eigen::Vector3d::UnitZ())).toRotationMatrix();
    const Eigen::Vector3d c(ut(rng), ut(rng), 350 + ut(rng));
    s.T_BE.translation() = truth.p_B - s.T_BE.linear() * (truth.T_EC * c);
    truth.centres.push_back(c);
    s.centre = c + Eigen::Vector3d(sd.x() * n01(rng), sd.y() * n01(rng), sd.z() * n01(rng));
    if (state) {
      s.centre_covariance = sd.cwiseAbs2().asDiagonal();
      s.centre_covariance_given = true;
    }
    ds.samples.push_back(s);
  }
  return ds;
}

/// RMS over the poses of the fitted model's error, |T_BE (T_hat - T) c_i - (p_hat - p)|.
/// For least squares with n points of isotropic sd sigma per axis and k unknowns its
/// expectation is sigma sqrt(k / n) (trace of the hat matrix k over 3 n observations, 3 axes).
double fittedRms(const Dataset& ds, const Truth& truth, const CalibrationResult& r) {
  double sum = 0;
  for (std::size_t i = 0; i < ds.samples.size(); ++i) {
    const Eigen::Vector3d c = truth.centres[i];
    const Eigen::Vector3d e = ds.samples[i].T_BE * r.transform.apply(c) - ds.samples[i].T_BE * (truth.T_EC * c) -
                              (r.sphere_center - truth.p_B);
    sum += e.squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(ds.samples.size()));
}

TEST(CentresKnownTruth, IsotropicNoiseWithoutStatedCovariance) {
  const double sigma = 0.05;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    Truth truth;
    const Dataset ds = centresDataset(seed, Eigen::Vector3d::Constant(sigma), false, truth);
    const CalibrationResult r = calibrate(ds, {});
    EXPECT_TRUE(r.centres_only);
    EXPECT_EQ(r.model, "rigid");
    EXPECT_LT(fittedRms(ds, truth, r), 5 * sigma * std::sqrt(double(kUnknowns) / kPoses));
    // The one isotropic component is the centres' noise: its estimate from 3 n - k degrees
    // of freedom has a relative sd of 1 / sqrt(2 (3 n - k)).
    ASSERT_TRUE(r.robot_noise.has_value());
    EXPECT_TRUE(r.robot_noise->estimated);
    EXPECT_NEAR(r.robot_noise->sigma_mm / sigma, 1.0, 5 / std::sqrt(2.0 * (3 * kPoses - kUnknowns)));
  }
}

TEST(CentresKnownTruth, StatedAnisotropicCovariance) {
  const Eigen::Vector3d sd(0.02, 0.02, 0.15);  // a depth camera: depth worst
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    Truth truth;
    const Dataset ds = centresDataset(seed, sd, true, truth);
    const CalibrationResult r = calibrate(ds, {});
    // Weighted by the stated covariance the fit does no worse than the isotropic bound of its
    // largest sd.
    EXPECT_LT(fittedRms(ds, truth, r), 5 * sd.maxCoeff() * std::sqrt(double(kUnknowns) / kPoses));
  }
}

TEST(CentresKnownTruth, PaperMethodsSolveTheAffineOnCentres) {
  Truth truth;
  const double sigma = 0.05;
  const Dataset ds = centresDataset(7, Eigen::Vector3d::Constant(sigma), false, truth);
  for (const HandEyeMethod m : {HandEyeMethod::Paper, HandEyeMethod::PaperBaseline}) {
    SCOPED_TRACE(toString(m));
    CalibrationOptions o;
    o.method = m;
    const CalibrationResult r = calibrate(ds, o);
    // 12 affine unknowns + 3 for the sphere centre.
    EXPECT_LT(fittedRms(ds, truth, r), 5 * sigma * std::sqrt(15.0 / kPoses));
    for (const SampleResult& s : r.samples) EXPECT_FALSE(s.in_band.has_value());
  }
}

TEST(CentresKnownTruth, PaperNeedsTwiceItsUnknownsInEquations) {
  Truth truth;
  Dataset ds = centresDataset(8, Eigen::Vector3d::Constant(0.05), false, truth);
  ds.samples.resize(9);  // 27 equations < 2 x 15 unknowns
  CalibrationOptions o;
  o.method = HandEyeMethod::Paper;
  try {
    calibrate(ds, o);
    ADD_FAILURE() << "no exception";
  } catch (const DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("9 calibrate centres"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("use method best"), std::string::npos) << e.what();
  }
}

TEST(MeasureCentres, AutoSideAndFailedProfilesAreListedNotDropped) {
  Dataset ds;
  ds.manifest_path = "d.yaml";
  ds.sphere_radius = 15;
  for (int i = 0; i < 2; ++i) {
    DatasetSample s;
    s.scan = "scans/00" + std::to_string(i) + ".pcd";
    s.side = i == 0 ? Side::Plus : kSideAuto;
    ds.samples.push_back(s);
  }
  const auto empty = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  const MeasuredCentres m = measureCentres(ds, [&](std::size_t) { return empty; }, {});
  EXPECT_TRUE(m.dataset.centres_only);
  EXPECT_TRUE(m.dataset.samples.empty());
  ASSERT_EQ(m.rejected.size(), 2u);
  EXPECT_EQ(m.rejected[0], "scans/000.pcd: no finite point");
  EXPECT_NE(m.rejected[1].find("scans/001.pcd: "), std::string::npos);
}

}  // namespace
}  // namespace spherecal
