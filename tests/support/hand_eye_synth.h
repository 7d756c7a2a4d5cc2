// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Synthetic hand-eye observations with ground truth, for both setups (tests, bench).
/// Centres are drawn in the scanner frame's working volume first, then the robot pose is
/// solved so that the model holds exactly; noise is added afterwards:
/// - centre (x, d, z) ~ N(truth, C_i) with C_i the realistic circle-fit covariance:
///   sigma_x = sigma_z = sigma_xz (correlated by rho_xz) and sigma_d = (r / d) sigma_r, which
///   grows without bound as the section radius r -> R (the poorly known y);
/// - robot position noise N(0, robot_sigma^2 I) on the reported flange origin;
/// - outlier samples: the measured centre moved by outlier_mm in a random direction;
/// - gross pose errors: the reported pose moved by gross_mm and rotated by gross_deg.
/// The covariance handed to the solver is C_i (the noise actually injected into the centre).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "spherecal/registration/hand_eye.h"

namespace spherecal {
namespace test {

struct SynthConfig {
  Setup setup = Setup::EyeToHand;
  int n = 30;
  double sphere_radius = 15;  ///< R, mm
  double sigma_xz = 0.02;     ///< std of the circle centre (x_c, z_c), mm
  double rho_xz = 0.3;        ///< correlation of x_c and z_c
  double sigma_r = 0.02;      ///< std of the section radius, mm (sigma_d = r/d sigma_r)
  double min_r_ratio = 0.3;   ///< section radius r drawn in [min, max] x R
  double max_r_ratio = 0.97;
  double robot_sigma = 0.0;         ///< injected isotropic robot position noise, mm
  double rotation_spread_deg = 35;  ///< robot orientations: uniform up to this about random axes
  bool random_sides = false;        ///< true side random +-1 (else +1 throughout)
  bool noise = true;                ///< false: exact measurements (covariances still reported)
  int outlier_samples = 0;          ///< centres moved by outlier_mm
  double outlier_mm = 3.0;
  int gross_poses = 0;  ///< poses off by gross_mm / gross_deg
  double gross_mm = 10.0, gross_deg = 2.0;
  /// The scanner sees the sphere with radius R + radius_offset (the probing error of size);
  /// d is computed with the nominal R, as calibrate() does (rigid+radius tests).
  double radius_offset = 0.0;
  /// The scanner reports x / scale_x and z / scale_z (rigid+scale tests).
  double scale_x = 1.0, scale_z = 1.0;
  /// Smooth pose-dependent robot position error (uncalibrated kinematics), as the simulator's
  /// robot.systematic_mm: dp = robot_systematic (M w + w^T Q w / 2), w = orientation offset
  /// / 0.5 rad, M and Q random per seed (honest-sigma tests).
  double robot_systematic = 0.0;
};

struct SynthData {
  AlignedVector<HandEyeObservation> obs;  ///< side = true side (tests set kSideAuto themselves)
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();  ///< T_BC or T_EC
  Eigen::Vector3d p_true = Eigen::Vector3d::Zero();          ///< p_E or p_B
  std::vector<Side> true_sides;
  std::vector<int> corrupted;  ///< indices of outlier samples and gross poses
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

inline Eigen::Matrix3d randomRotation(std::mt19937& rng, double max_deg) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::Vector3d axis(n(rng), n(rng), n(rng));
  axis.normalize();
  const double angle = max_deg * u(rng) * 3.14159265358979323846 / 180.0;
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

inline Eigen::Vector3d randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

/// The fixed truth of a setup (independent of the seed, so results compare across seeds).
inline void synthTruth(Setup setup, Eigen::Isometry3d& T, Eigen::Vector3d& p) {
  T = Eigen::Isometry3d::Identity();
  if (setup == Setup::EyeToHand) {  // scanner in the cell, ~1.7 m from the base (paper)
    T.linear() = (Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(-1.8, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(1667.8, 668.7, 1471.9);
    p = Eigen::Vector3d(4.0, -2.5, 152.0);  // sphere on a 150 mm stylus
  } else {                                  // scanner on the flange
    T.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(12.0, 65.0, 90.0);
    p = Eigen::Vector3d(900.0, 150.0, 250.0);
  }
}

/// One true sample: a centre in the scanner working volume and a pose satisfying the model.
inline void synthPose(const SynthConfig& cfg, const Eigen::Isometry3d& T, const Eigen::Vector3d& p,
                      std::mt19937& rng, Eigen::Vector3d& xdz, double& r, Side& side,
                      Eigen::Isometry3d& T_BE) {
  std::uniform_real_distribution<double> ux(-40, 40), uz(180, 260),
      ur(cfg.min_r_ratio, cfg.max_r_ratio), coin(0, 1);
  const double R = cfg.sphere_radius + cfg.radius_offset;  // the radius the scanner sees
  r = ur(rng) * R;
  const double d = std::sqrt(R * R - r * r);
  side = cfg.random_sides && coin(rng) < 0.5 ? Side::Minus : Side::Plus;
  xdz = Eigen::Vector3d(ux(rng), d, uz(rng));
  const Eigen::Vector3d c(xdz(0), sign(side) * d, xdz(2));
  const Eigen::Matrix3d nominal =
      (Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX())).toRotationMatrix();
  T_BE = Eigen::Isometry3d::Identity();
  T_BE.linear() = nominal * randomRotation(rng, cfg.rotation_spread_deg);
  if (cfg.setup == Setup::EyeToHand)  // T_BC c = T_BE p
    T_BE.translation() = T * c - T_BE.linear() * p;
  else  // T_BE T_EC c = p
    T_BE.translation() = p - T_BE.linear() * (T * c);
}

inline Eigen::Matrix3d synthCovariance(const SynthConfig& cfg, double r, double d) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  const double sd = (r / d) * cfg.sigma_r;
  C(0, 0) = C(2, 2) = cfg.sigma_xz * cfg.sigma_xz;
  C(0, 2) = C(2, 0) = cfg.rho_xz * cfg.sigma_xz * cfg.sigma_xz;
  C(1, 1) = sd * sd;
  return C;
}

inline SynthData makeHandEye(const SynthConfig& cfg, unsigned seed) {
  SynthData s;
  synthTruth(cfg.setup, s.T_true, s.p_true);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  // The robot's systematic error field, fixed per seed (its own stream).
  std::mt19937 cell(seed ^ 0x9e3779b9u);
  Eigen::Matrix3d sys_m, sys_q[3];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) sys_m(a, b) = n01(cell) / std::sqrt(3.0);
  for (Eigen::Matrix3d& q : sys_q) {
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) q(a, b) = n01(cell) / std::sqrt(3.0);
    q = (0.5 * (q + q.transpose())).eval();
  }
  const Eigen::Matrix3d nominal = Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int i = 0; i < cfg.n; ++i) {
    Eigen::Vector3d xdz;
    double r = 0;
    Side side = Side::Plus;
    Eigen::Isometry3d T_BE;
    synthPose(cfg, s.T_true, s.p_true, rng, xdz, r, side, T_BE);
    if (cfg.robot_systematic > 0) {
      const Eigen::AngleAxisd aa(T_BE.linear() * nominal.transpose());
      const Eigen::Vector3d w = aa.angle() * aa.axis() / 0.5;
      const Eigen::Vector3d quad(w.dot(sys_q[0] * w), w.dot(sys_q[1] * w), w.dot(sys_q[2] * w));
      T_BE.translation() += cfg.robot_systematic * (sys_m * w + 0.5 * quad);
    }
    const double R = cfg.sphere_radius;
    if (cfg.radius_offset != 0) xdz(1) = std::sqrt(std::max(R * R - r * r, 0.0));
    xdz(0) /= cfg.scale_x;
    xdz(2) /= cfg.scale_z;
    HandEyeObservation o;
    o.covariance = synthCovariance(cfg, r, xdz(1));
    if (cfg.noise) {
      const Eigen::Matrix3d L = o.covariance.llt().matrixL();
      xdz += L * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      T_BE.translation() += cfg.robot_sigma * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    }
    o.x = xdz(0);
    o.d = std::abs(xdz(1));
    o.z = xdz(2);
    o.side = side;
    o.T_BE = T_BE;
    o.r = std::sqrt(std::max(R * R - o.d * o.d, 0.0));  // the r this d came from
    o.sigma_r = cfg.sigma_r;
    o.sphere_radius = R;
    s.obs.push_back(o);
    s.true_sides.push_back(side);
  }
  // Corruptions on distinct samples, chosen after the clean draw.
  std::vector<int> idx(static_cast<std::size_t>(cfg.n));
  for (int i = 0; i < cfg.n; ++i) idx[static_cast<std::size_t>(i)] = i;
  std::shuffle(idx.begin(), idx.end(), rng);
  int k = 0;
  for (int j = 0; j < cfg.outlier_samples; ++j, ++k) {
    HandEyeObservation& o = s.obs[static_cast<std::size_t>(idx[static_cast<std::size_t>(k)])];
    const Eigen::Vector3d off = cfg.outlier_mm * randomUnit(rng);
    o.x += off(0);
    o.d = std::abs(o.d + off(1));
    o.z += off(2);
    s.corrupted.push_back(idx[static_cast<std::size_t>(k)]);
  }
  for (int j = 0; j < cfg.gross_poses; ++j, ++k) {
    HandEyeObservation& o = s.obs[static_cast<std::size_t>(idx[static_cast<std::size_t>(k)])];
    o.T_BE.translation() += cfg.gross_mm * randomUnit(rng);
    o.T_BE.linear() =
        o.T_BE.linear() *
        Eigen::AngleAxisd(cfg.gross_deg * 3.14159265358979323846 / 180.0, randomUnit(rng))
            .toRotationMatrix();
    s.corrupted.push_back(idx[static_cast<std::size_t>(k)]);
  }
  return s;
}

/// Mean formats.md residual of a solution over `count` fresh, exact poses of the same
/// setup: the prediction error a user would see on new data (noise-free, so it measures the
/// calibration error only).
inline double predictionError(const SynthConfig& cfg, const ScannerTransform& transform,
                              const Eigen::Vector3d& sphere_center, int count, unsigned seed) {
  Eigen::Isometry3d T;
  Eigen::Vector3d p;
  synthTruth(cfg.setup, T, p);
  std::mt19937 rng(seed);
  double sum = 0;
  for (int i = 0; i < count; ++i) {
    HandEyeObservation o;
    Eigen::Vector3d xdz;
    double r = 0;
    Side side = Side::Plus;
    synthPose(cfg, T, p, rng, xdz, r, side, o.T_BE);
    o.x = xdz(0);
    o.d = xdz(1);
    o.z = xdz(2);
    o.side = side;
    sum += handEyeResidual(cfg.setup, transform, sphere_center, o);
  }
  return sum / count;
}

}  // namespace test
}  // namespace spherecal
