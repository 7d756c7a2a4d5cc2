// SPDX-License-Identifier: BSD-3-Clause
// Simulator core: presets, determinism, ground truth consistency, scanner model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "spherecal/error.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

const std::uint64_t kSeeds[] = {1, 7, 42, 1234567};

/// Double rounding of mm coordinates of a few thousand mm: the model equations hold to this.
constexpr double kModelTolMm = 1e-9;
/// Float storage of point coordinates (|coord| < ~200 mm in frame C): half an ulp at 256.
const double kFloatTolMm = 256.0 * std::numeric_limits<float>::epsilon();

double maxNoiseSigma(const SimScanner& s) {
  return s.noise_sigma / std::pow(s.noise_cos_floor, s.noise_incidence_power);
}

TEST(SimPreset, EveryPresetSimulatesWithRolesAndCounts) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    EXPECT_EQ(cfg.preset, name);
    const SimulatedDataset sim = simulate(cfg, 3);
    const std::size_t n = static_cast<std::size_t>(cfg.n_calibrate + cfg.n_verify);
    ASSERT_EQ(sim.dataset.samples.size(), n);
    ASSERT_EQ(sim.profiles.size(), n);
    ASSERT_EQ(sim.truth.samples.size(), n);
    EXPECT_EQ(sim.dataset.setup, cfg.setup);
    EXPECT_EQ(sim.dataset.sphere_radius, cfg.sphere_radius);
    EXPECT_FALSE(sim.dataset.sphere_center.has_value());
    for (std::size_t i = 0; i < n; ++i) {
      const Role expected = i < static_cast<std::size_t>(cfg.n_calibrate) ? Role::Calibrate : Role::Verify;
      EXPECT_EQ(sim.dataset.samples[i].role, expected) << i;
      EXPECT_EQ(sim.truth.samples[i].role, expected) << i;
      EXPECT_EQ(sim.dataset.samples[i].scan, sim.truth.samples[i].scan);
      EXPECT_EQ(sim.dataset.samples[i].side, sim.truth.samples[i].side);
      // One point per pixel, plus the scattered points of a cluttered profile.
      const auto clutter = std::count(sim.labels[i].begin(), sim.labels[i].end(), SimLabel::Clutter);
      EXPECT_EQ(sim.profiles[i]->width, static_cast<std::uint32_t>(cfg.scanner.points + clutter));
      EXPECT_EQ(sim.profiles[i]->height, 1u);
      EXPECT_FALSE(sim.profiles[i]->is_dense);
    }
    EXPECT_EQ(sim.dataset.samples.front().scan, "scans/000.pcd");
  }
}

TEST(SimPreset, UnknownNameIsNamedInTheError) {
  try {
    simPreset("paperr");
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("paperr"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("eye-in-hand"), std::string::npos) << e.what();
  }
}

TEST(SimConfigValidation, BadFieldsThrowNamingTheField) {
  SimConfig cfg = simPreset("paper");
  cfg.n_calibrate = -1;
  try {
    simulate(cfg, 1);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("n_calibrate"), std::string::npos) << e.what();
  }
  cfg = simPreset("paper");
  cfg.scanner.fov_x = 0;
  try {
    simulate(cfg, 1);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("fov_x"), std::string::npos) << e.what();
  }
  cfg = simPreset("paper");
  cfg.robot.gross_errors = cfg.n_calibrate + 1;
  EXPECT_THROW(simulate(cfg, 1), InvalidInput);
}

bool samePoint(const pcl::PointXYZI& a, const pcl::PointXYZI& b) {
  auto same = [](float x, float y) { return (std::isnan(x) && std::isnan(y)) || x == y; };
  return same(a.x, b.x) && same(a.y, b.y) && same(a.z, b.z) && same(a.intensity, b.intensity);
}

TEST(SimDeterminism, SameSeedSameDataDifferentSeedDifferentData) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    const SimulatedDataset a = simulate(cfg, 99), b = simulate(cfg, 99), c = simulate(cfg, 100);
    bool any_pose_differs = false;
    for (std::size_t i = 0; i < a.profiles.size(); ++i) {
      EXPECT_TRUE(a.dataset.samples[i].T_BE.isApprox(b.dataset.samples[i].T_BE, 0.0));
      EXPECT_EQ(a.dataset.samples[i].T_BE.matrix(), b.dataset.samples[i].T_BE.matrix());
      any_pose_differs |= a.dataset.samples[i].T_BE.matrix() != c.dataset.samples[i].T_BE.matrix();
      ASSERT_EQ(a.profiles[i]->size(), b.profiles[i]->size());
      for (std::size_t k = 0; k < a.profiles[i]->size(); ++k)
        ASSERT_TRUE(samePoint((*a.profiles[i])[k], (*b.profiles[i])[k])) << i << ":" << k;
    }
    EXPECT_TRUE(any_pose_differs);
  }
}

TEST(SimTruth, TrueCentresSatisfyTheModelWithTruePoses) {
  for (const std::string& name : simPresetNames()) {
    for (std::uint64_t seed : kSeeds) {
      SCOPED_TRACE(name + " seed " + std::to_string(seed));
      const SimulatedDataset sim = simulate(simPreset(name), seed);
      const SimTruth& t = sim.truth;
      EXPECT_NEAR(t.T_true.linear().determinant(), 1.0, 1e-12);
      EXPECT_TRUE((t.T_true.linear().transpose() * t.T_true.linear()).isIdentity(1e-12));
      for (const SimTruth::Sample& s : t.samples) {
        const Eigen::Vector3d lhs = t.setup == Setup::EyeToHand
                                        ? Eigen::Vector3d(t.T_true * s.center_scanner)
                                        : Eigen::Vector3d(s.T_BE_true * t.T_true * s.center_scanner);
        const Eigen::Vector3d rhs =
            t.setup == Setup::EyeToHand ? Eigen::Vector3d(s.T_BE_true * t.sphere_center) : t.sphere_center;
        EXPECT_LT((lhs - rhs).norm(), kModelTolMm) << s.scan;
        // Section radius and side follow from the true centre's y (formats.md, c_i).
        const double R = t.sphere_radius_true;
        EXPECT_NEAR(s.section_radius, std::sqrt(R * R - s.center_scanner.y() * s.center_scanner.y()),
                    kModelTolMm);
        EXPECT_EQ(s.side, s.center_scanner.y() >= 0 ? Side::Plus : Side::Minus) << s.scan;
      }
    }
  }
}

TEST(SimRobot, ReportedPosesDifferFromTrueByRepeatabilityOrGrossError) {
  for (const std::string& name : {std::string("paper"), std::string("hard")}) {
    SimConfig cfg = simPreset(name);
    cfg.robot.systematic_mm = 0;  // repeatability alone: its statistics are known exactly
    for (std::uint64_t seed : kSeeds) {
      SCOPED_TRACE(name + " seed " + std::to_string(seed));
      const SimulatedDataset sim = simulate(cfg, seed);
      int gross = 0;
      for (std::size_t i = 0; i < sim.truth.samples.size(); ++i) {
        const Eigen::Isometry3d& tr = sim.truth.samples[i].T_BE_true;
        const Eigen::Isometry3d& rep = sim.dataset.samples[i].T_BE;
        const Eigen::Vector3d dt = rep.translation() - tr.translation();
        const double dr = Eigen::AngleAxisd(rep.linear() * tr.linear().transpose()).angle();
        const double sigma_rot = cfg.robot.rotation_sigma_deg * M_PI / 180.0;
        if (sim.truth.samples[i].gross_pose_error) {
          ++gross;
          EXPECT_EQ(sim.truth.samples[i].role, Role::Calibrate);
          EXPECT_NEAR(dt.norm(), cfg.robot.gross_position_mm, 6 * cfg.robot.position_sigma);
          EXPECT_NEAR(dr, cfg.robot.gross_rotation_deg * M_PI / 180.0, 6 * sigma_rot);
        } else {
          // 3-D Gaussian norm: beyond 6 sigma has probability ~1e-7.
          EXPECT_LT(dt.norm(), 6 * cfg.robot.position_sigma);
          EXPECT_LT(dr, 6 * sigma_rot);
          EXPECT_GT(dt.norm(), 0.0);
        }
      }
      EXPECT_EQ(gross, cfg.robot.gross_errors);
    }
  }
}

TEST(SimRobot, SystematicErrorIsSmoothBoundedAndSeparateFromTheNoise) {
  SimConfig cfg = simPreset("paper");
  cfg.robot.systematic_mm = 0.05;
  cfg.robot.position_sigma = 0;
  cfg.robot.rotation_sigma_deg = 0;
  SimConfig none = cfg;
  none.robot.systematic_mm = 0;
  for (std::uint64_t seed : kSeeds) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed), exact = simulate(none, seed);
    double max_dt = 0;
    for (std::size_t i = 0; i < sim.truth.samples.size(); ++i) {
      // Same true poses: the systematic field has its own random stream.
      EXPECT_EQ(sim.truth.samples[i].T_BE_true.matrix(), exact.truth.samples[i].T_BE_true.matrix());
      EXPECT_EQ(exact.dataset.samples[i].T_BE.matrix(), exact.truth.samples[i].T_BE_true.matrix());
      const double dt =
          (sim.dataset.samples[i].T_BE.translation() - sim.truth.samples[i].T_BE_true.translation()).norm();
      max_dt = std::max(max_dt, dt);
    }
    // |M w| + |w^T Q w| / 2 with unit-scale random M, Q and |w| <= ~2.5 (tilt + roll / 0.5 rad).
    EXPECT_GT(max_dt, 0.0);
    EXPECT_LT(max_dt, 20 * cfg.robot.systematic_mm);
  }
}

TEST(SimRobot, OrientationsVaryByTensOfDegreesAndOffsetsSpanTheRange) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    const SimulatedDataset sim = simulate(cfg, 5);
    double max_angle = 0, min_u = 1, max_u = 0;
    int near_eq = 0, plus = 0;
    const Eigen::Matrix3d r0 = sim.truth.samples[0].T_BE_true.linear();
    for (const SimTruth::Sample& s : sim.truth.samples) {
      max_angle = std::max(max_angle, Eigen::AngleAxisd(s.T_BE_true.linear() * r0.transpose()).angle());
      const double u = std::abs(s.center_scanner.y()) / sim.truth.sphere_radius_true;
      min_u = std::min(min_u, u);
      max_u = std::max(max_u, u);
      near_eq += u < 0.1;
      plus += s.side == Side::Plus;
    }
    EXPECT_GT(max_angle * 180 / M_PI, 30.0);
    // Stratified over [min, max]: 30 draws reach within a tenth of the range of both ends.
    const double lo = cfg.offset_min_fraction, hi = cfg.offset_max_fraction;
    EXPECT_LT(min_u, lo + 0.1 * (hi - lo));
    EXPECT_GT(max_u, hi - 0.1 * (hi - lo));
    EXPECT_GE(min_u, lo);
    EXPECT_LE(max_u, cfg.offset_max_fraction);
    EXPECT_GE(near_eq, cfg.near_equator);
    EXPECT_GT(plus, 0);
    EXPECT_LT(plus, static_cast<int>(sim.truth.samples.size()));
  }
}

/// The model's range-noise sigma at a point (frame C) of the true sphere: the incidence angle
/// follows from the ray (emitter at the S origin) and the surface normal.
double pointSigma(const pcl::PointXYZI& p, const SimTruth::Sample& s, const SimConfig& cfg) {
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const Eigen::Vector3d ps = T_SC * Eigen::Vector3d(p.x, p.y, p.z);
  const Eigen::Vector3d n = (ps - T_SC * s.center_scanner).normalized();
  const double cos_i = std::max(-n.dot(ps.normalized()), cfg.scanner.noise_cos_floor);
  return cfg.scanner.noise_sigma / std::pow(cos_i, cfg.scanner.noise_incidence_power);
}

/// Distance of a point (frame C) from the true section circle of a sample.
double circleDistance(const pcl::PointXYZI& p, const SimTruth::Sample& s) {
  return std::hypot(p.x - s.center_scanner.x(), p.z - s.center_scanner.z()) - s.section_radius;
}

TEST(SimScanner, CleanProfilesLieOnTheTrueSphereWithinTheNoise) {
  const SimConfig cfg = simPreset("clean");
  const double tol = 5 * maxNoiseSigma(cfg.scanner) + kFloatTolMm;
  for (std::uint64_t seed : kSeeds) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const SimTruth::Sample& s = sim.truth.samples[i];
      std::size_t finite = 0;
      for (const pcl::PointXYZI& p : *sim.profiles[i]) {
        if (!std::isfinite(p.x)) continue;
        ++finite;
        EXPECT_EQ(p.y, 0.0f);
        EXPECT_LT(std::abs(circleDistance(p, s)), tol) << s.scan;
      }
      // A section of radius r spans ~2r of the 32 mm line at ~800 points.
      EXPECT_GT(finite, 0.5 * s.section_radius / (cfg.scanner.fov_x / cfg.scanner.points)) << s.scan;
    }
  }
}

TEST(SimScanner, NoiseFreeProfilesAreExactAndOnTheLitSide) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    SimConfig cfg = simPreset(name);
    SimScanner& sc = cfg.scanner;
    sc.noise_sigma = 0;
    sc.end_cluster_prob = 0;
    sc.spike_prob = 0;
    sc.ramp_amplitude = 0;
    sc.background = false;
    sc.smooth_noise_sigma = sc.correlated_sigma = sc.undulation_amplitude = 0;  // real-noise
    sc.end_ramp_prob = sc.end_bump_prob = 0;
    sc.linearity_z = sc.linearity_x = sc.bow = sc.clutter_prob = 0;  // paper-cell, clutter
    const SimulatedDataset sim = simulate(cfg, 11);
    // The lit arc faces the sensor: z_C below the centre (range) or above it (height).
    const double toward_sensor = sc.height_convention ? +1.0 : -1.0;
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const SimTruth::Sample& s = sim.truth.samples[i];
      for (const pcl::PointXYZI& p : *sim.profiles[i]) {
        if (!std::isfinite(p.x)) continue;
        EXPECT_LT(std::abs(circleDistance(p, s)), kFloatTolMm) << s.scan;
        EXPECT_GT(toward_sensor * (p.z - s.center_scanner.z()), -kFloatTolMm) << s.scan;
      }
    }
  }
}

TEST(SimScanner, PointsStayInsideTheFieldOfViewAndZRange) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    const SimScanner& sc = cfg.scanner;
    const Eigen::Isometry3d T_SC = scannerFrameToPhysical(sc);
    for (std::uint64_t seed : kSeeds) {
      const SimulatedDataset sim = simulate(cfg, seed);
      for (const auto& cloud : sim.profiles) {
        for (const pcl::PointXYZI& p : *cloud) {
          if (!std::isfinite(p.x)) continue;
          const Eigen::Vector3d s = T_SC * Eigen::Vector3d(p.x, p.y, p.z);
          EXPECT_GE(s.z(), sc.reference_distance - sc.z_half_range - kFloatTolMm);
          EXPECT_LE(s.z(), sc.reference_distance + sc.z_half_range + kFloatTolMm);
          // The head's x linearity error moves a reported x by up to linearity_x.
          EXPECT_LE(std::abs(s.x()), s.z() * 0.5 * sc.fov_x / sc.reference_distance + sc.linearity_x + kFloatTolMm);
        }
      }
    }
  }
}

TEST(SimScanner, PaperProfilesHaveDropoutsOutliersAndMostPointsNearTheSurface) {
  const SimConfig cfg = simPreset("paper");
  // Cluster offsets: amplitude x R/r (<= 3) x (1 + 5 x 0.2 jitter); plus spikes, ramp, noise.
  const double max_dev = 3.0 * cfg.scanner.end_cluster_amplitude * 2.0 + cfg.scanner.spike_amplitude +
                         cfg.scanner.ramp_amplitude + 5 * maxNoiseSigma(cfg.scanner);
  std::size_t finite = 0, near = 0, far = 0, nan_on_arc = 0;
  for (std::uint64_t seed : kSeeds) {
    const SimulatedDataset sim = simulate(cfg, seed);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const SimTruth::Sample& s = sim.truth.samples[i];
      float prev_x = std::numeric_limits<float>::quiet_NaN();
      for (const pcl::PointXYZI& p : *sim.profiles[i]) {
        if (!std::isfinite(p.x)) {
          nan_on_arc += std::isfinite(prev_x);
          prev_x = p.x;
          continue;
        }
        prev_x = p.x;
        ++finite;
        const double d = std::abs(circleDistance(p, s));
        const double sigma = pointSigma(p, s, cfg);
        near += d < 5 * sigma + cfg.scanner.ramp_amplitude;
        far += d > 10 * sigma + cfg.scanner.ramp_amplitude;
        EXPECT_LT(d, max_dev) << s.scan;
      }
    }
  }
  EXPECT_GT(static_cast<double>(near) / finite, 0.8);
  EXPECT_GT(far, 0u);         // outlier clusters and spikes exist
  EXPECT_GT(nan_on_arc, 0u);  // dropouts: NaN runs start inside the cloud
}

TEST(SimScanner, BackgroundPlateAppearsBehindTheSphereInHard) {
  const SimConfig cfg = simPreset("hard");
  ASSERT_TRUE(cfg.scanner.background);
  const SimulatedDataset sim = simulate(cfg, 2);
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  std::size_t behind = 0;
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    const Eigen::Vector3d c = T_SC * sim.truth.samples[i].center_scanner;
    for (const pcl::PointXYZI& p : *sim.profiles[i]) {
      if (!std::isfinite(p.x)) continue;
      const Eigen::Vector3d s = T_SC * Eigen::Vector3d(p.x, p.y, p.z);
      behind += s.z() > c.z() + sim.truth.sphere_radius_true;
    }
  }
  EXPECT_GT(behind, 0u);
}

TEST(SimScanner, CertificateErrorMakesTrueRadiusDifferFromNominal) {
  SimConfig cfg = simPreset("clean");
  cfg.radius_certificate_error = 0.02;
  const SimulatedDataset sim = simulate(cfg, 4);
  EXPECT_DOUBLE_EQ(sim.truth.sphere_radius_nominal, cfg.sphere_radius);
  EXPECT_DOUBLE_EQ(sim.truth.sphere_radius_true, cfg.sphere_radius + 0.02);
  EXPECT_DOUBLE_EQ(sim.dataset.sphere_radius, cfg.sphere_radius);
}

TEST(SimFreshPoses, CentresFallInsideTheMeasuringRange) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    const SimScanner& sc = cfg.scanner;
    const Eigen::Isometry3d T_SC = scannerFrameToPhysical(sc);
    const AlignedVector<Eigen::Isometry3d> poses = simulateFreshPoses(cfg, 200, 77);
    ASSERT_EQ(poses.size(), 200u);
    for (const Eigen::Isometry3d& T_BE : poses) {
      const Eigen::Vector3d c = cfg.setup == Setup::EyeToHand
                                    ? Eigen::Vector3d(cfg.transform.inverse() * (T_BE * cfg.sphere_center))
                                    : Eigen::Vector3d((T_BE * cfg.transform).inverse() * cfg.sphere_center);
      const Eigen::Vector3d s = T_SC * c;
      EXPECT_LT(std::abs(c.y()), cfg.sphere_radius);
      EXPECT_LE(s.z(), sc.reference_distance + sc.z_half_range);
      EXPECT_GE(s.z(), sc.reference_distance - sc.z_half_range);
    }
  }
}

// The presets built from descriptions of cells we have not seen: each produces what
// its description promises (docs/simulator.md, "Presets from descriptions").

/// Points of the sphere's arc in profile i (every label but None, Background and Clutter).
std::size_t arcPoints(const SimulatedDataset& sim, std::size_t i) {
  std::size_t n = 0;
  for (SimLabel l : sim.labels[i])
    n += l == SimLabel::Sphere || l == SimLabel::Spike || l == SimLabel::EndCluster || l == SimLabel::EndBump;
  return n;
}

/// The q-quantile (0..1) of v by the nearest rank.
double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
}

TEST(SimPresetSmallBall, SmallSphereEyeInHandWithAbout350PointsPerArcAndCleanArcs) {
  const SimConfig cfg = simPreset("small-ball");
  EXPECT_EQ(cfg.sphere_radius, 12.7);
  EXPECT_EQ(cfg.setup, Setup::EyeInHand);
  std::vector<double> per_arc;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed);
    EXPECT_EQ(sim.truth.sphere_radius_true, 12.7);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      per_arc.push_back(static_cast<double>(arcPoints(sim, i)));
      for (SimLabel l : sim.labels[i]) EXPECT_TRUE(l == SimLabel::Sphere || l == SimLabel::None);  // clean arcs
    }
  }
  // The description: about 350 points per arc, 300-460.
  EXPECT_GT(quantile(per_arc, 0.05), 300.0);
  EXPECT_LT(quantile(per_arc, 0.95), 460.0);
  EXPECT_GT(quantile(per_arc, 0.5), 330.0);
  EXPECT_LT(quantile(per_arc, 0.5), 400.0);
}

TEST(SimPresetSmallBall, ResidualsAreWhite) {
  // Lag-1 correlation of the residuals about the true circle, pooled over the arcs: 0 for
  // independent noise, within 5 standard errors (1 / sqrt(pairs)).
  const SimConfig cfg = simPreset("small-ball");
  double sxy = 0, sxx = 0;
  std::size_t pairs = 0;
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const SimulatedDataset sim = simulate(cfg, seed);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      double prev = std::numeric_limits<double>::quiet_NaN();
      for (const pcl::PointXYZI& p : *sim.profiles[i]) {
        if (!std::isfinite(p.x)) {
          prev = std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        const double d = circleDistance(p, sim.truth.samples[i]);
        sxx += d * d;
        if (std::isfinite(prev)) {
          sxy += d * prev;
          ++pairs;
        }
        prev = d;
      }
    }
  }
  ASSERT_GT(pairs, 10000u);
  EXPECT_NEAR(sxy / sxx, 0.0, 5.0 / std::sqrt(static_cast<double>(pairs)));
}

TEST(SimPresetClutter, SomeProfilesCarryOneToTwoTimesTheArcInScatteredPoints) {
  const SimConfig cfg = simPreset("clutter");
  const SimConfig plain = simPreset("small-ball");
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const double tan_half = 0.5 * cfg.scanner.fov_x / cfg.scanner.reference_distance;
  const double z_min = cfg.scanner.reference_distance - cfg.scanner.z_half_range;
  const double z_max = cfg.scanner.reference_distance + cfg.scanner.z_half_range;
  std::size_t profiles = 0, cluttered = 0, scattered = 0, right = 0;
  double sum_z = 0, sum_z2 = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed), clean = simulate(plain, seed);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      ++profiles;
      const std::size_t arc = arcPoints(sim, i);
      std::size_t extra = 0, k_clean = 0;
      for (std::size_t k = 0; k < sim.profiles[i]->size(); ++k) {
        const pcl::PointXYZI& p = (*sim.profiles[i])[k];
        if (sim.labels[i][k] != SimLabel::Clutter) {
          // Clutter only adds points: the others are small-ball's, bit for bit.
          ASSERT_LT(k_clean, clean.profiles[i]->size());
          EXPECT_TRUE(samePoint(p, (*clean.profiles[i])[k_clean++])) << i << ":" << k;
          continue;
        }
        ++extra;
        const Eigen::Vector3d q = T_SC * Eigen::Vector3d(p.x, p.y, p.z);
        EXPECT_GE(q.z(), z_min - kFloatTolMm);
        EXPECT_LE(q.z(), z_max + kFloatTolMm);
        EXPECT_LE(std::abs(q.x()), q.z() * tan_half + kFloatTolMm);
        right += q.x() > 0;
        sum_z += q.z();
        sum_z2 += q.z() * q.z();
      }
      EXPECT_EQ(k_clean, clean.profiles[i]->size());
      if (extra == 0) continue;
      ++cluttered;
      scattered += extra;
      EXPECT_GE(extra, static_cast<std::size_t>(std::lround(cfg.scanner.clutter_ratio_min * arc))) << i;
      EXPECT_LE(extra, static_cast<std::size_t>(std::lround(cfg.scanner.clutter_ratio_max * arc))) << i;
    }
  }
  // 30 % of the profiles (binomial: 5 standard deviations).
  const double p = cfg.scanner.clutter_prob, n = static_cast<double>(profiles);
  EXPECT_NEAR(static_cast<double>(cluttered), p * n, 5 * std::sqrt(n * p * (1 - p)));
  // Uniform over the field (a trapezoid widening with z): half on each side; mean z is
  // int z^2 dz / int z dz over [z_min, z_max]; 5 standard errors.
  const double m = static_cast<double>(scattered);
  EXPECT_NEAR(static_cast<double>(right) / m, 0.5, 5 * std::sqrt(0.25 / m));
  const double mean_z = sum_z / m, sd_z = std::sqrt(sum_z2 / m - mean_z * mean_z);
  const double expected_z = (2.0 / 3.0) * (std::pow(z_max, 3) - std::pow(z_min, 3)) / (z_max * z_max - z_min * z_min);
  EXPECT_NEAR(mean_z, expected_z, 5 * sd_z / std::sqrt(m));
}

TEST(SimPresetRobotError, PositionErrorOfPointOneToPointFiveMmAndThreeGrossPoses) {
  const SimConfig cfg = simPreset("robot-error");
  // The white noise scaled to nothing but still drawn (a sigma of 0 skips the draws and
  // moves the stream): the same true poses, the configuration-dependent part alone.
  SimConfig systematic_only = cfg;
  systematic_only.robot.position_sigma = 1e-12;
  systematic_only.robot.rotation_sigma_deg = 1e-12;
  std::vector<double> error, systematic;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed), sys = simulate(systematic_only, seed);
    int gross = 0;
    for (std::size_t i = 0; i < sim.truth.samples.size(); ++i) {
      const SimTruth::Sample& t = sim.truth.samples[i];
      // Same true poses: the white noise has no say in them.
      EXPECT_EQ(t.T_BE_true.matrix(), sys.truth.samples[i].T_BE_true.matrix());
      const double dt = (sim.dataset.samples[i].T_BE.translation() - t.T_BE_true.translation()).norm();
      if (t.gross_pose_error) {
        ++gross;
        EXPECT_EQ(t.role, Role::Calibrate);
        EXPECT_GT(dt, 0.5 * cfg.robot.gross_position_mm);
        continue;
      }
      error.push_back(dt);
      systematic.push_back(
          (sys.dataset.samples[i].T_BE.translation() - sys.truth.samples[i].T_BE_true.translation()).norm());
    }
    EXPECT_EQ(gross, 3);
    EXPECT_EQ(cfg.n_calibrate, 20);
  }
  // The description: 0.1-0.5 mm per pose (10th to 90th percentile), a real part of it a
  // function of the configuration.
  EXPECT_GT(quantile(error, 0.1), 0.1);
  EXPECT_LT(quantile(error, 0.9), 0.5);
  EXPECT_GT(quantile(systematic, 0.5), 0.1);
}

TEST(SimPresetPaperCell, SectionsInTheBandSpikesEndClustersHeadErrorsAndGrossPoses) {
  const SimConfig cfg = simPreset("paper-cell");
  EXPECT_EQ(cfg.setup, Setup::EyeToHand);
  EXPECT_TRUE(cfg.scanner.height_convention);
  EXPECT_GT(cfg.scanner.linearity_z, 0.0);
  EXPECT_GT(cfg.scanner.linearity_x, 0.0);
  EXPECT_NE(cfg.scanner.bow, 0.0);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulate(cfg, seed);
    const double R = sim.truth.sphere_radius_true;
    int gross = 0;
    std::size_t spikes = 0;
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const SimTruth::Sample& t = sim.truth.samples[i];
      // Sections at 0.85-0.99 R (Liu 2021 sec. 2.1: near the largest section).
      EXPECT_GE(t.section_radius / R, 0.85 - 1e-12) << t.scan;
      EXPECT_LE(t.section_radius / R, 0.99 + 1e-12) << t.scan;
      gross += t.gross_pose_error;
      // Clusters at both ends of every arc.
      std::vector<SimLabel> arc;
      for (SimLabel l : sim.labels[i])
        if (l != SimLabel::None && l != SimLabel::Background) arc.push_back(l);
      ASSERT_FALSE(arc.empty());
      EXPECT_EQ(arc.front(), SimLabel::EndCluster) << t.scan;
      EXPECT_EQ(arc.back(), SimLabel::EndCluster) << t.scan;
      spikes += static_cast<std::size_t>(std::count(arc.begin(), arc.end(), SimLabel::Spike));
    }
    EXPECT_EQ(gross, 3);
    EXPECT_GT(spikes, 0u);
  }
}

TEST(SimPresetPaperCell, HeadErrorsMoveTheNoiseFreeArcOffItsCircle) {
  // Noise and outliers off: what is left off the true circle is linearity and bow, bounded by
  // the linearity figures plus the bow's change of the section radius.
  SimConfig cfg = simPreset("paper-cell");
  SimScanner& sc = cfg.scanner;
  sc.noise_sigma = 0;
  sc.end_cluster_prob = sc.spike_prob = 0;
  const SimulatedDataset sim = simulate(cfg, 4);
  double largest = 0;
  for (std::size_t i = 0; i < sim.profiles.size(); ++i)
    for (const pcl::PointXYZI& p : *sim.profiles[i])
      if (std::isfinite(p.x)) largest = std::max(largest, std::abs(circleDistance(p, sim.truth.samples[i])));
  EXPECT_GT(largest, 0.25 * sc.linearity_z);
  // |dr| <= |y| |dy| / r + dy^2 / (2 r) for the bow's dy <= |bow| x z_max / z_ref (the sheet
  // drifts with range), y <= 0.53 R, r >= 0.85 R.
  const double dy = std::abs(sc.bow) * (sc.reference_distance + sc.z_half_range) / sc.reference_distance;
  const double bow_bound = dy * 0.53 / 0.85 + dy * dy / (2 * 0.85 * cfg.sphere_radius);
  EXPECT_LT(largest, sc.linearity_z + sc.linearity_x + bow_bound + kFloatTolMm);
}

}  // namespace
}  // namespace spherecal
