// SPDX-License-Identifier: BSD-3-Clause
// Predicted accuracy of a pose set (docs/planning.md, "The error model").
#include "spherecal/planning/predict.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Eigenvalues>

#include "spherecal/geometry/section.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {
namespace {


Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// Smallest signed distance of (x, z) inside the field of view (negative outside).
double fovMargin(const FieldOfView& f, double x, double z) {
  const double z_lo = std::min(f.z_near, f.z_far), z_hi = std::max(f.z_near, f.z_far);
  double m = std::min(z - z_lo, z_hi - z);
  const double zc = std::clamp(z, z_lo, z_hi);
  double x_min, x_max;
  f.xRange(zc, x_min, x_max);
  m = std::min({m, x - x_min, x_max - x});
  return m;
}

/// One pixel of the predicted lit arc: position in the laser plane, arc angle phi (sin, cos),
/// incidence, and whether the receiver sees it.
struct ArcPixel {
  double x, z, sphi, cphi, cos_i;
  bool seen;
};

/// Calls `visit` for each pixel of the lit arc of the section of radius r through a sphere
/// centred at c (frame C): the fan's `points` spread over the x range at the apex depth,
/// rays along the view axis, pixels outside the field of view or grazing (cos i < 0.25, as
/// the fit's arc trimming) left out. A pixel is seen when the surface normal there faces the
/// receiver (for one sphere: the line to the receiver is not blocked by it), the simulator's
/// test (line_scanner.cpp).
template <typename Visit>
void forArcPixels(const CellDescription& cell, const Eigen::Vector3d& c, double r, Visit visit) {
  const FieldOfView& f = cell.scanner.fov;
  const double s_t = f.towardSensor().z();
  const double R = cell.sphere_radius;
  const double apex_z = c.z() + s_t * r;
  double x_min, x_max;
  f.xRange(std::clamp(apex_z, std::min(f.z_near, f.z_far), std::max(f.z_near, f.z_far)), x_min, x_max);
  const int n = cell.scanner.points;
  const double step = (x_max - x_min) / (n - 1);
  if (!(step > 0) || !(r > 0)) return;
  const std::optional<Eigen::Vector3d>& receiver = cell.scanner.receiver;
  const int k0 = std::max(0, static_cast<int>(std::ceil((c.x() - r - x_min) / step)));
  const int k1 = std::min(n - 1, static_cast<int>(std::floor((c.x() + r - x_min) / step)));
  for (int k = k0; k <= k1; ++k) {
    ArcPixel px;
    px.x = x_min + k * step;
    px.sphi = (px.x - c.x()) / r;
    if (std::abs(px.sphi) >= 1) continue;
    px.cphi = std::sqrt(1 - px.sphi * px.sphi);
    px.z = c.z() + s_t * r * px.cphi;
    if (fovMargin(f, px.x, px.z) < 0) continue;
    px.cos_i = r * px.cphi / R;
    if (px.cos_i < 0.25) continue;
    px.seen = true;
    if (receiver) {
      const Eigen::Vector3d p(px.x, 0.0, px.z);
      px.seen = (p - c).dot(*receiver - p) > 0;
    }
    visit(px);
  }
}

/// Covariance of the circle (x_c, z_c, r) fitted to the predicted lit arc: sigma^2 (J^T J)^-1
/// over the pixels of forArcPixels the receiver sees, the range noise growing as
/// 1/cos(incidence) (the simulator's and Liu 2021 sec. 2.1's model).
bool circleCovariance(const CellDescription& cell, const Eigen::Vector3d& c, double r, Eigen::Matrix3d& cov,
                      int& count) {
  const double s_t = cell.scanner.fov.towardSensor().z();
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  count = 0;
  forArcPixels(cell, c, r, [&](const ArcPixel& px) {
    if (!px.seen) return;
    const double sigma_g = cell.scanner.point_sigma / px.cos_i * px.cphi;  // along the radius
    const Eigen::Vector3d j(-px.sphi, -s_t * px.cphi, -1.0);
    info += j * j.transpose() / (sigma_g * sigma_g);
    ++count;
  });
  if (count < 6) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(info);
  if (!(es.eigenvalues()(0) > 1e-12 * es.eigenvalues()(2))) return false;
  cov = info.inverse();
  return true;
}

double sectionRadius(double R, double y) { return std::abs(y) < R ? std::sqrt(R * R - y * y) : 0.0; }

}  // namespace

double visibleArcFraction(const CellDescription& cell, const Eigen::Vector3d& c) {
  const double r = sectionRadius(cell.sphere_radius, c.y());
  if (!(r > 0)) return 0;
  if (!cell.scanner.receiver) return 1;
  int lit = 0, seen = 0;
  forArcPixels(cell, c, r, [&](const ArcPixel& px) {
    ++lit;
    seen += px.seen;
  });
  return lit > 0 ? static_cast<double>(seen) / lit : 0.0;
}

double shadowFreeOffset(const CellDescription& cell, const Eigen::Vector3d& c) {
  const double need = cell.scanner.min_visible;
  const double y = std::abs(c.y()), side = c.y() >= 0 ? 1.0 : -1.0;
  auto fraction = [&](double offset) { return visibleArcFraction(cell, Eigen::Vector3d(c.x(), side * offset, c.z())); };
  if (fraction(y) >= need) return y;
  if (fraction(0) < need) return 0;
  double lo = 0, hi = y;  // fraction(lo) >= need > fraction(hi)
  for (int i = 0; i < 40 && hi - lo > 1e-3; ++i) {
    const double mid = 0.5 * (lo + hi);
    (fraction(mid) >= need ? lo : hi) = mid;
  }
  return lo;
}

PoseGeometry poseGeometry(const CellDescription& cell, const Eigen::Isometry3d& T_BE) {
  PoseGeometry g;
  g.T_BE = T_BE;
  const double R = cell.sphere_radius;
  Eigen::Matrix3d R_BC;
  if (cell.setup == Setup::EyeToHand) {
    g.center_scanner = cell.T_nominal.inverse() * (T_BE * cell.sphere_center);
    R_BC = cell.T_nominal.linear();
  } else {
    g.center_scanner = (T_BE * cell.T_nominal).inverse() * cell.sphere_center;
    R_BC = T_BE.linear() * cell.T_nominal.linear();
  }
  const Eigen::Vector3d& c = g.center_scanner;
  g.plane_hits = std::abs(c.y()) < R;
  g.section_radius = g.plane_hits ? std::sqrt(R * R - c.y() * c.y()) : 0.0;
  const FieldOfView& f = cell.scanner.fov;
  if (g.plane_hits) {
    const double r = g.section_radius, s_t = f.towardSensor().z();
    g.view_margin = std::min({fovMargin(f, c.x(), c.z() + s_t * r), fovMargin(f, c.x() - r, c.z()),
                              fovMargin(f, c.x() + r, c.z())});
    g.in_view = g.view_margin >= 0;
  } else {
    g.view_margin = -(std::abs(c.y()) - R);
  }
  const Eigen::Vector3d to_sensor = R_BC * f.towardSensor();
  const Eigen::Vector3d facing =
      cell.setup == Setup::EyeToHand ? Eigen::Vector3d(T_BE.linear() * cell.facing.normalized()) : cell.facing.normalized();
  g.incidence_deg = radToDeg(std::acos(std::clamp(to_sensor.dot(facing), -1.0, 1.0)));
  const Eigen::AngleAxisd aa(cell.reference_rotation.transpose() * T_BE.linear());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  for (int k = 0; k < 3; ++k) g.tilt_deg[k] = radToDeg(w[k]);
  g.in_reach = (T_BE.translation().array() >= cell.reach_min.array()).all() &&
               (T_BE.translation().array() <= cell.reach_max.array()).all();
  if (g.plane_hits && g.in_view) {
    g.visible_fraction = visibleArcFraction(cell, c);
    g.shadowed = g.visible_fraction < cell.scanner.min_visible;
    Eigen::Matrix3d cov;
    if (circleCovariance(cell, c, g.section_radius, cov, g.arc_points)) {
      CircleFit fit;
      fit.circle = Circle{c.x(), c.z(), g.section_radius};
      fit.covariance = cov;
      g.center_covariance = sectionToSphereCenter(fit, R, c.y() >= 0 ? Side::Plus : Side::Minus).covariance;
    } else {
      g.in_view = false;  // too few points on the arc to fit
    }
  }
  return g;
}

bool poseFeasible(const CellDescription& cell, const PoseGeometry& g) {
  if (!g.plane_hits || !g.in_view || !g.in_reach) return false;
  const double lever = g.center_scanner.norm();
  // Root sum of squares of the translation and rotation parts (independent errors), plus
  // 0.5 mm for the arc ends.
  const double margin = 0.5 + std::hypot(cell.nominal_translation_mm, degToRad(cell.nominal_rotation_deg) * lever);
  if (g.view_margin < margin) return false;
  // The receiver must see the arc with the centre `margin` toward it across the laser plane
  // too (the side that deepens the shadow).
  if (g.shadowed) return false;
  if (cell.scanner.receiver) {
    const double toward = cell.scanner.receiver->y() >= 0 ? 1.0 : -1.0;
    const Eigen::Vector3d shifted = g.center_scanner + Eigen::Vector3d(0, toward * margin, 0);
    if (visibleArcFraction(cell, shifted) < cell.scanner.min_visible) return false;
  }
  // The section radius must stay in the band when the true centre is `margin` off the
  // nominal one across the laser plane (smaller sections miss the sphere altogether).
  const double R = cell.sphere_radius, y = std::abs(g.center_scanner.y());
  const double y_far = y + margin, y_near = std::max(0.0, y - margin);
  if (y_far >= R) return false;
  if (std::sqrt(R * R - y_far * y_far) < cell.band_min * R) return false;
  if (std::sqrt(R * R - y_near * y_near) > cell.band_max * R) return false;
  if (g.incidence_deg > cell.max_incidence_deg) return false;
  for (int k = 0; k < 3; ++k)
    if (std::abs(g.tilt_deg[k]) > cell.tilt_max_deg[k]) return false;
  return true;
}

Eigen::Vector3d modelResidual(Setup setup, const Eigen::Isometry3d& T, const Eigen::Vector3d& p,
                              const Eigen::Vector3d& c, const Eigen::Isometry3d& T_BE) {
  const Eigen::Matrix3d& Ri = T_BE.linear();
  const Eigen::Vector3d ti = T_BE.translation();
  if (setup == Setup::EyeToHand) return T.linear() * c + T.translation() - Ri * p - ti;
  return T.linear() * c + T.translation() - Ri.transpose() * (p - ti);
}

Eigen::Matrix<double, 3, 9> modelJacobian(Setup setup, const Eigen::Isometry3d& T, const Eigen::Vector3d& p,
                                          const Eigen::Vector3d& c, const Eigen::Isometry3d& T_BE) {
  (void)p;
  Eigen::Matrix<double, 3, 9> J;
  J.block<3, 3>(0, 0) = -skew(T.linear() * c);  // d(Exp(w) R c)/dw at w = 0
  J.block<3, 3>(0, 3).setIdentity();
  J.block<3, 3>(0, 6) = setup == Setup::EyeToHand ? Eigen::Matrix3d(-T_BE.linear())
                                                  : Eigen::Matrix3d(-T_BE.linear().transpose());
  return J;
}

AlignedVector<Eigen::Vector3d> workingVolumePoints(const CellDescription& cell) {
  const FieldOfView& f = cell.scanner.fov;
  AlignedVector<Eigen::Vector3d> pts;
  for (int i = 0; i < 5; ++i) {
    const double z = f.z_near + (f.z_far - f.z_near) * i / 4.0;
    double x0, x1;
    f.xRange(z, x0, x1);
    for (int j = 0; j < 5; ++j) pts.emplace_back(x0 + (x1 - x0) * j / 4.0, 0.0, z);
  }
  return pts;
}

double workingVolumeError(const CellDescription& cell, const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b) {
  double s = 0;
  const AlignedVector<Eigen::Vector3d> pts = workingVolumePoints(cell);
  for (const Eigen::Vector3d& x : pts) s += (T_a * x - T_b * x).squaredNorm();
  return std::sqrt(s / pts.size());
}

PoseInformation poseInformation(const CellDescription& cell, const PoseGeometry& g) {
  const Eigen::Isometry3d& T = cell.T_nominal;
  const Eigen::Matrix<double, 3, 9> J = modelJacobian(cell.setup, T, cell.sphere_center, g.center_scanner, g.T_BE);
  const Eigen::Matrix3d Cc = T.linear() * g.center_covariance * T.linear().transpose();
  // Robot repeatability: reported pose = (Exp(w) R_i, t_i + dp), w and dp isotropic (the
  // simulator's model); its effect on r = R c + t - A_i p - b_i in the model's frame.
  const double sp2 = cell.position_sigma * cell.position_sigma;
  const double sw2 = std::pow(degToRad(cell.rotation_sigma_deg), 2);
  Eigen::Matrix3d pose_cov;
  if (cell.setup == Setup::EyeToHand) {
    const Eigen::Vector3d q = g.T_BE.linear() * cell.sphere_center;
    pose_cov = sp2 * Eigen::Matrix3d::Identity() + sw2 * skew(q) * skew(q).transpose();
  } else {
    const Eigen::Vector3d v = cell.sphere_center - g.T_BE.translation();
    const Eigen::Matrix3d base = sp2 * Eigen::Matrix3d::Identity() + sw2 * skew(v) * skew(v).transpose();
    pose_cov = g.T_BE.linear().transpose() * base * g.T_BE.linear();
  }
  const double ss2 = cell.solver_robot_sigma * cell.solver_robot_sigma;
  const Eigen::Matrix3d W = (Cc + ss2 * Eigen::Matrix3d::Identity()).inverse();  // the solver's weight
  PoseInformation out;
  out.a = J.transpose() * W * J;
  out.b = J.transpose() * W * (Cc + pose_cov) * W * J;
  return out;
}

Eigen::Matrix<double, 6, 6> workingVolumeMetric(const CellDescription& cell) {
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
  const AlignedVector<Eigen::Vector3d> pts = workingVolumePoints(cell);
  for (const Eigen::Vector3d& x : pts) {
    Eigen::Matrix<double, 3, 6> G;
    G.leftCols<3>() = -skew(cell.T_nominal.linear() * x);  // d(Exp(w) R x + t)/dw
    G.rightCols<3>().setIdentity();
    M += G.transpose() * G;
  }
  return M / static_cast<double>(pts.size());
}

AccuracyPrediction predictAccuracy(const CellDescription& cell, const AlignedVector<PoseGeometry>& poses,
                                   bool estimate_center) {
  AccuracyPrediction out;
  const int k = estimate_center ? 9 : 6;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(k, k), B = Eigen::MatrixXd::Zero(k, k);
  const Eigen::Isometry3d& T = cell.T_nominal;
  int used = 0;
  for (const PoseGeometry& g : poses) {
    if (!g.plane_hits || !g.in_view) continue;
    ++used;
    const PoseInformation info = poseInformation(cell, g);
    A += info.a.topLeftCorner(k, k);
    B += info.b.topLeftCorner(k, k);
  }
  if (used < (estimate_center ? 4 : 3)) return out;
  const Eigen::VectorXd d = A.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd S = d.asDiagonal() * A * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
  const double lmin = es.eigenvalues()(0), lmax = es.eigenvalues()(k - 1);
  out.condition_number = lmin > 0 ? lmax / lmin : std::numeric_limits<double>::infinity();
  if (!(lmin > 1e-12 * lmax)) return out;
  const Eigen::MatrixXd Ainv = A.inverse();
  const Eigen::MatrixXd cov = Ainv * B * Ainv;
  out.covariance.topLeftCorner(k, k) = cov;
  for (int i = 0; i < 3; ++i) {
    out.sigma_rotation_deg[i] = radToDeg(std::sqrt(cov(i, i)));
    out.sigma_translation_mm[i] = std::sqrt(cov(3 + i, 3 + i));
    if (estimate_center) out.sigma_sphere_center_mm[i] = std::sqrt(cov(6 + i, 6 + i));
  }
  const Eigen::Matrix3d rot_c = T.linear().transpose() * cov.topLeftCorner(3, 3) * T.linear();
  for (int i = 0; i < 3; ++i) out.sigma_rotation_scanner_deg[i] = radToDeg(std::sqrt(rot_c(i, i)));
  const double s = (workingVolumeMetric(cell) * cov.topLeftCorner(6, 6)).trace();
  out.working_volume_rms_mm = std::sqrt(s);
  out.valid = true;
  return out;
}

}  // namespace spherecal
