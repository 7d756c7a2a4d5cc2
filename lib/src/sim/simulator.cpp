// SPDX-License-Identifier: BSD-3-Clause
// The simulated dataset: the manifest, the reported poses with the robot's errors, the truth
// and a profile or cloud per sample (poses: sim_poses.cpp; the line profiler:
// line_scanner.cpp; the depth camera: depth_camera.cpp; presets: sim_config.cpp; validation:
// sim_validate.cpp). Assumptions and their sources: docs/simulator.md.
#include "spherecal/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "sim_internal.h"
#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {
namespace detail {

double rad(double deg) { return degToRad(deg); }

}  // namespace detail
namespace {

using detail::chance;
using detail::gauss;
using detail::PoseDraw;
using detail::rad;

/// The robot's systematic error field, fixed for the cell: linear and quadratic in the moving
/// frame's rotation from nominal (its own stream: changing it does not change the poses).
struct SystematicField {
  Eigen::Matrix3d sys_m;
  Eigen::Matrix3d sys_q[3];
  Eigen::Matrix3d r_nominal;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

SystematicField drawSystematicField(const SimConfig& cfg, std::uint64_t seed) {
  std::mt19937_64 cell_rng(seed ^ 0x9e3779b97f4a7c15ULL);
  SystematicField f;
  const double unit = 1.0 / std::sqrt(3.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) f.sys_m(r, c) = gauss(cell_rng, unit);
  for (Eigen::Matrix3d& q : f.sys_q) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q(r, c) = gauss(cell_rng, unit);
    q = (0.5 * (q + q.transpose())).eval();
  }
  f.r_nominal = detail::nominalRotation(cfg);
  return f;
}

/// The field's error of the reported position at a TRUE pose.
Eigen::Vector3d systematicError(const SimConfig& cfg, const SystematicField& f, const Eigen::Isometry3d& T_CS,
                                const Eigen::Isometry3d& T_BE_true) {
  if (cfg.robot.systematic_mm == 0) return Eigen::Vector3d::Zero();
  // Orientation of the moving frame (flange, or scanner S for eye-in-hand).
  const Eigen::Matrix3d r = cfg.setup == Setup::EyeToHand
                                ? T_BE_true.linear()
                                : Eigen::Matrix3d((T_BE_true * cfg.transform * T_CS).linear());
  const Eigen::AngleAxisd aa(r * f.r_nominal.transpose());
  const Eigen::Vector3d w = aa.angle() * aa.axis() / 0.5;
  Eigen::Vector3d quad(w.dot(f.sys_q[0] * w), w.dot(f.sys_q[1] * w), w.dot(f.sys_q[2] * w));
  return cfg.robot.systematic_mm * (f.sys_m * w + 0.5 * quad);
}

/// The manifest's settings of a simulated dataset (no samples yet).
Dataset datasetHeader(const SimConfig& cfg) {
  Dataset ds;
  ds.setup = cfg.setup;
  ds.units = "mm";
  ds.unit_scale = 1.0;
  ds.sphere_radius = cfg.sphere_radius;
  if (cfg.write_sphere_center) ds.sphere_center = cfg.sphere_center;
  ds.center_side = cfg.write_sides ? Side::Plus : kSideAuto;
  ds.poses_path = "poses.csv";
  ds.convention = PoseConvention::Quaternion;
  ds.sensor = cfg.sensor;
  // A head with a bow says so, as its datasheet would (formats.md, manifest `scanner`).
  if (cfg.scanner.bow != 0) ds.scanner = Dataset::ScannerSpec{std::abs(cfg.scanner.bow), cfg.scanner.fov_x};
  return ds;
}

/// The pose the robot reports for a TRUE pose: noise, the systematic field, a gross error.
Eigen::Isometry3d reportedPose(const SimConfig& cfg, const SystematicField& field, const Eigen::Isometry3d& T_CS,
                               const PoseDraw& draw, bool gross, std::mt19937_64& rng) {
  Eigen::Isometry3d reported = detail::perturb(draw.T_BE_true, cfg.robot.position_sigma,
                                               rad(cfg.robot.rotation_sigma_deg), rng);
  reported.translation() += systematicError(cfg, field, T_CS, draw.T_BE_true);
  if (gross) {
    const Eigen::Vector3d axis = detail::randomUnit(rng), dir = detail::randomUnit(rng);
    reported.linear() = Eigen::AngleAxisd(rad(cfg.robot.gross_rotation_deg), axis) * reported.linear();
    reported.translation() += cfg.robot.gross_position_mm * dir;
  }
  return reported;
}

}  // namespace

SimulatedDataset simulate(const SimConfig& cfg, std::uint64_t seed) {
  detail::validateSimConfig(cfg);
  std::mt19937_64 rng(seed);
  const int n = cfg.n_calibrate + cfg.n_verify;
  const double radius_true = cfg.sphere_radius + cfg.radius_certificate_error;
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const Eigen::Isometry3d T_CS = T_SC.inverse();

  SimulatedDataset out;
  Dataset& ds = out.dataset;
  ds = datasetHeader(cfg);
  const bool cloud = cfg.sensor == SensorKind::Cloud;
  out.truth = simTruthHeader(cfg, seed);
  SimTruth& truth = out.truth;

  const std::vector<double> offsets = detail::drawOffsets(cfg, n, rng);
  std::vector<int> gross_idx(cfg.n_calibrate);
  for (int i = 0; i < cfg.n_calibrate; ++i) gross_idx[i] = i;
  std::shuffle(gross_idx.begin(), gross_idx.end(), rng);
  gross_idx.resize(cfg.robot.gross_errors);
  const SystematicField field = drawSystematicField(cfg, seed);
  // One head per dataset: its linearity field (own stream) is shared by every profile.
  const detail::HeadShape head = detail::drawHead(cfg.scanner, seed);

  for (int i = 0; i < n; ++i) {
    // Side in the reported frame C; y_S = +-y_C depending on the z convention.
    const Side side = chance(rng, 0.5) ? Side::Plus : Side::Minus;
    const double y_c = sign(side) * offsets[i] * radius_true;
    const double y_s = (T_SC.linear() * Eigen::Vector3d(0, y_c, 0)).y();
    const PoseDraw draw = detail::drawPose(cfg, radius_true, y_s, rng);
    const bool gross = std::find(gross_idx.begin(), gross_idx.end(), i) != gross_idx.end();
    const Eigen::Isometry3d reported = reportedPose(cfg, field, T_CS, draw, gross, rng);
    const std::uint64_t profile_seed = rng();

    char name[32];
    std::snprintf(name, sizeof name, "scans/%03d.pcd", i);
    DatasetSample sample;
    sample.scan = name;
    sample.scan_path = name;
    sample.T_BE = reported;
    sample.role = i < cfg.n_calibrate ? Role::Calibrate : Role::Verify;
    sample.side = cfg.write_sides ? side : kSideAuto;
    sample.line = i + 2;
    ds.samples.push_back(sample);

    SimTruth::Sample ts;
    ts.scan = name;
    ts.role = sample.role;
    ts.T_BE_true = draw.T_BE_true;
    ts.center_scanner = T_CS * draw.center_s;
    ts.section_radius = std::sqrt(std::max(0.0, radius_true * radius_true - y_c * y_c));
    ts.side = side;
    ts.gross_pose_error = gross;
    if (cloud) {
      // A cloud has no section; its centre's side is where the centre is (formats.md).
      ts.section_radius = radius_true;
      ts.side = ts.center_scanner.y() < 0 ? Side::Minus : Side::Plus;
    }
    truth.samples.push_back(ts);

    SimProfile profile =
        cloud ? simulateDepthCloud(cfg.camera, ts.center_scanner, radius_true, profile_seed)
              : detail::simulateProfileOfHead(cfg.scanner, head, ts.center_scanner, radius_true, profile_seed);
    out.profiles.push_back(profile.cloud);
    out.labels.push_back(std::move(profile.labels));
  }
  return out;
}

}  // namespace spherecal
