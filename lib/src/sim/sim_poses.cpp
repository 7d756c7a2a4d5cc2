// SPDX-License-Identifier: BSD-3-Clause
// The simulator's robot poses: where the sensor sees the sphere, the TRUE pose that puts it
// there, the reported pose's noise, and the section offsets. Assumptions and their sources:
// docs/simulator.md.
#include <algorithm>
#include <cmath>
#include <random>

#include "sim_internal.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {
namespace {

using detail::gauss;
using detail::nominalRotation;
using detail::PoseDraw;
using detail::rad;
using detail::tanHalfFan;
using detail::uniform;

Eigen::Matrix3d eulerXyz(double a, double b, double c) {
  return (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(c, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

/// Uniform +-spread (degrees) about each axis.
Eigen::Matrix3d randomTilt(std::mt19937_64& rng, double spread_deg) {
  const double s = rad(spread_deg);
  const double a = uniform(rng, -s, s), b = uniform(rng, -s, s), c = uniform(rng, -s, s);
  return eulerXyz(a, b, c);
}

/// A sphere centre (frame S) inside the measuring range, with |y| = offset.
Eigen::Vector3d sampleCenterS(const SimConfig& cfg, double radius, double y_s, std::mt19937_64& rng) {
  const SimScanner& s = cfg.scanner;
  const double r = std::sqrt(std::max(0.0, radius * radius - y_s * y_s));
  const double margin = 0.5;
  // Visible arc: from the apex (z_c - r) to about z_c. Keep both inside the Z range.
  double z_lo = s.reference_distance - s.z_half_range + r + margin;
  double z_hi = s.reference_distance + s.z_half_range - margin;
  if (z_lo > z_hi) z_lo = z_hi = 0.5 * (z_lo + z_hi);
  const double z_mid = 0.5 * (z_lo + z_hi), z_half = 0.5 * (z_hi - z_lo) * cfg.spread_fraction;
  const double z = uniform(rng, z_mid - z_half, z_mid + z_half + 1e-12);
  const double x_half = std::max(0.0, z * tanHalfFan(s) - r - margin) * cfg.spread_fraction;
  const double x = uniform(rng, -x_half, x_half + 1e-12);
  return {x, y_s, z};
}

/// The TRUE pose that puts the sphere centre at `c_s` (frame S): nominal orientation, then
/// roll about the view axis and tilt (drawn from `rng`).
PoseDraw poseForCentre(const SimConfig& cfg, const Eigen::Vector3d& c_s, std::mt19937_64& rng) {
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const double roll = rad(uniform(rng, -cfg.robot.roll_spread_deg, cfg.robot.roll_spread_deg));
  const Eigen::Matrix3d tilt = randomTilt(rng, cfg.robot.orientation_spread_deg);
  PoseDraw out;
  out.center_s = c_s;
  if (cfg.setup == Setup::EyeToHand) {
    const Eigen::Isometry3d T_BS = cfg.transform * T_SC.inverse();
    const Eigen::Vector3d view = T_BS.linear().col(2);  // S z axis in B: away from the sensor
    const Eigen::Vector3d p_b = T_BS * c_s;
    // Nominal: the stem (flange -> sphere) points toward the sensor, so the flange is behind
    // the sphere as seen by the scanner; then roll about the view axis and tilt.
    const Eigen::Matrix3d r0 = nominalRotation(cfg);
    const Eigen::Matrix3d r_be = Eigen::AngleAxisd(roll, view).toRotationMatrix() * r0 * tilt;
    out.T_BE_true.setIdentity();
    out.T_BE_true.linear() = r_be;
    out.T_BE_true.translation() = p_b - r_be * cfg.sphere_center;
  } else {
    const Eigen::Isometry3d T_ES = cfg.transform * T_SC.inverse();
    // Nominal: the scanner looks straight down (S z axis = -B z), then roll and tilt.
    const Eigen::Vector3d view(0, 0, -1);
    const Eigen::Matrix3d r0 = nominalRotation(cfg);
    const Eigen::Matrix3d r_bs = Eigen::AngleAxisd(roll, view).toRotationMatrix() * r0 * tilt;
    Eigen::Isometry3d T_BS = Eigen::Isometry3d::Identity();
    T_BS.linear() = r_bs;
    T_BS.translation() = cfg.sphere_center - r_bs * c_s;
    out.T_BE_true = T_BS * T_ES.inverse();
  }
  return out;
}

}  // namespace

namespace detail {

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  Eigen::Vector3d v(gauss(rng, 1.0), gauss(rng, 1.0), gauss(rng, 1.0));
  if (v.norm() < 1e-12) return Eigen::Vector3d::UnitX();
  return v.normalized();
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& pose, double pos_sigma, double rot_sigma_rad,
                          std::mt19937_64& rng) {
  const Eigen::Vector3d dp(gauss(rng, pos_sigma), gauss(rng, pos_sigma), gauss(rng, pos_sigma));
  const Eigen::Vector3d w(gauss(rng, rot_sigma_rad), gauss(rng, rot_sigma_rad),
                          gauss(rng, rot_sigma_rad));
  Eigen::Isometry3d out = pose;
  if (w.norm() > 0) out.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()) * pose.linear();
  out.translation() += dp;
  return out;
}

Eigen::Matrix3d nominalRotation(const SimConfig& cfg) {
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  if (cfg.setup == Setup::EyeToHand) {
    const Eigen::Vector3d view = (cfg.transform * T_SC.inverse()).linear().col(2);
    return Eigen::Quaterniond::FromTwoVectors(cfg.sphere_center.normalized(), -view).toRotationMatrix();
  }
  return Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

PoseDraw drawPose(const SimConfig& cfg, double radius, double y_s, std::mt19937_64& rng) {
  if (cfg.sensor == SensorKind::Cloud)
    return poseForCentre(cfg, detail::sampleCameraCentre(cfg.camera, radius, cfg.spread_fraction, rng), rng);
  return poseForCentre(cfg, sampleCenterS(cfg, radius, y_s, rng), rng);
}

/// Offsets |y| / R: stratified over [min, max], the first `near_equator` within
/// [min, min + 0.1] (capped at max), shuffled. With min = 0 (every older preset) the draws
/// are those of the [0, max] version bit for bit.
std::vector<double> drawOffsets(const SimConfig& cfg, int n, std::mt19937_64& rng) {
  std::vector<double> u(n);
  const int n_eq = std::min(cfg.near_equator, n);
  const double lo_all = cfg.offset_min_fraction, width = cfg.offset_max_fraction - lo_all;
  const double eq_max = std::min(lo_all + 0.1, cfg.offset_max_fraction);
  for (int i = 0; i < n; ++i) {
    if (i < n_eq) {
      u[i] = uniform(rng, lo_all, eq_max);
    } else {
      const int m = n - n_eq, k = i - n_eq;
      const double lo = lo_all + width * k / m, hi = lo_all + width * (k + 1) / m;
      u[i] = uniform(rng, lo, hi);
    }
  }
  std::shuffle(u.begin(), u.end(), rng);
  return u;
}

}  // namespace detail

Eigen::Isometry3d scannerFrameToPhysical(const SimScanner& scanner) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (scanner.height_convention) {
    T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    T.translation() = Eigen::Vector3d(0, 0, scanner.reference_distance);
  }
  return T;
}

AlignedVector<Eigen::Isometry3d> simulateFreshPoses(const SimConfig& cfg, std::size_t count,
                                                    std::uint64_t seed) {
  detail::validateSimConfig(cfg);
  std::mt19937_64 rng(seed);
  const double radius_true = cfg.sphere_radius + cfg.radius_certificate_error;
  AlignedVector<Eigen::Isometry3d> poses;
  poses.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double y_s = uniform(rng, -cfg.offset_max_fraction, cfg.offset_max_fraction) * radius_true;
    poses.push_back(detail::drawPose(cfg, radius_true, y_s, rng).T_BE_true);
  }
  return poses;
}

}  // namespace spherecal
