// SPDX-License-Identifier: BSD-3-Clause
// Honest standard deviations of a hand-eye solve (issue 10, part 4).
//
// s^2 (J^T J)^-1 treats the residuals' excess over the noise model as white noise. A robot's
// uncalibrated kinematics is not white: its position error is a smooth function of the pose,
// and a smooth error is largely absorbed by the unknowns (a constant offset entirely by the
// translation, a part linear in the orientation by the sphere centre and the rotation), so the
// residuals show only a fraction of it and s^2 (J^T J)^-1 understates the translation's error
// by ~2.5x on the simulator with robot.systematic_mm on (bench/README.md, "Honest sigmas").
//
// Model: the whitened residuals are eps = n + G e, n ~ N(0, I) (the stated covariances), e the
// robots' position errors at the samples, a Gaussian process over the pose with a
// second-order polynomial kernel, k(u_i, u_j) = c + (1 + u_i.u_j / 2)^2 - 1, u = (orientation
// offset from the mean / its RMS, position offset from the mean / its RMS): every smooth error
// up to second order in the pose (linear, quadratic), each order as large as the pose spread
// makes it, plus a constant offset c 1.5 times as large as the varying part (below). Its
// variance sigma_e^2 is fitted by moments to what the residuals do show:
// with the white part's scale s_w^2 (the stated robot noise may cover a smooth error's
// visible part): E[r r^T] = s_w^2 Q + sigma_e^2 Q G K G^T Q, Q = I - P the residual maker,
// least squares over the entries. The covariance of the unknowns is then the sandwich
//   (J^T J)^-1 J^T (s_w^2 I + sigma_e^2 G K G^T) J (J^T J)^-1,
// which carries the absorbed part (constant, linear) at the size the visible part implies.
// When the fit finds no smooth part (sigma_e^2 <= 0), s^2 (J^T J)^-1 as before.
#include <Eigen/Cholesky>
#include <cmath>

#include "hand_eye_math.h"

namespace spherecal::detail {

namespace {

Eigen::Vector3d logSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

/// u_i of the kernel: orientation and position offsets from the means, each over its RMS.
std::vector<Eigen::Matrix<double, 6, 1>> poseFeatures(const AlignedVector<Eigen::Isometry3d>& poses) {
  const std::size_t m = poses.size();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();
  for (const Eigen::Isometry3d& T : poses) {
    sum += T.linear();
    mean_t += T.translation() / static_cast<double>(m);
  }
  const Eigen::Matrix3d mean_R = nearestRotation(sum);
  std::vector<Eigen::Matrix<double, 6, 1>> u(m);
  double sw = 0, st = 0;
  for (std::size_t i = 0; i < m; ++i) {
    u[i].head<3>() = logSO3(poses[i].linear() * mean_R.transpose());
    u[i].tail<3>() = poses[i].translation() - mean_t;
    sw += u[i].head<3>().squaredNorm() / static_cast<double>(m);
    st += u[i].tail<3>().squaredNorm() / static_cast<double>(m);
  }
  for (auto& v : u) {
    if (sw > 0) v.head<3>() /= std::sqrt(sw);
    if (st > 0) v.tail<3>() /= std::sqrt(st);
  }
  return u;
}

}  // namespace

Eigen::MatrixXd honestCovariance(const CovarianceInput& in, double* excess_out) {
  const std::size_t m = in.J.size();
  const Eigen::Index k = m ? in.J[0].cols() : 0;
  const Eigen::Index rows = static_cast<Eigen::Index>(3 * m);
  if (excess_out) *excess_out = 0;
  Eigen::MatrixXd J(rows, k), G = Eigen::MatrixXd::Zero(rows, rows);
  Eigen::VectorXd r(rows);
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Index o = static_cast<Eigen::Index>(3 * i);
    J.middleRows(o, 3) = in.J[i];
    r.segment<3>(o) = in.r[i];
    G.block<3, 3>(o, o) = in.G[i];
  }
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::MatrixXd Hinv = H.ldlt().solve(Eigen::MatrixXd::Identity(k, k));
  const double dof = static_cast<double>(rows - k);
  const double chi2 = r.squaredNorm();
  if (dof <= 0) return Eigen::MatrixXd::Constant(k, k, std::numeric_limits<double>::quiet_NaN());
  // Kernel over the samples (a 3m x 3m covariance of the three position components): the
  // varying part V = (1 + u_i.u_j / 2)^2 - 1 (linear and quadratic in the pose) plus a
  // constant part kConstantShare times V's mean variance at the samples (a robot's absolute
  // error has an offset part at least the size of its variation: base and tool frame errors).
  // The constant part is invisible in the residuals (the translation absorbs it), so its size
  // is an assumption the data cannot check; it is calibrated on the simulator (1000 seeds,
  // robot.systematic_mm 0.05 and 0.1; bench/README.md, "Honest sigmas"): 1 leaves t_z at 1.30
  // at 0.1 mm, 2 brings t_x down to 0.82 at 0.05 mm, 1.5 keeps every axis in 0.88-1.22. On
  // the real HandEyeSync sets it moves the held-out check towards honest (mean e'S^-1e / 3 of
  // the gate-kept samples 1.28 / 2.24 / 1.48 -> 1.05 / 1.78 / 1.10; bench/results/realdata.md).
  const std::vector<Eigen::Matrix<double, 6, 1>> u = poseFeatures(in.T_BE);
  Eigen::MatrixXd V(m, m);
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j) {
      const double a = 1.0 + 0.5 * u[i].dot(u[j]);
      V(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = a * a - 1.0;
    }
  constexpr double kConstantShare = 1.5;
  const double constant = kConstantShare * V.diagonal().mean();
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(rows, rows);
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j)
      K.block<3, 3>(static_cast<Eigen::Index>(3 * i), static_cast<Eigen::Index>(3 * j)) =
          (constant + V(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j))) * Eigen::Matrix3d::Identity();
  const Eigen::MatrixXd GKG = G * K * G.transpose();
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(rows, rows) - J * Hinv * J.transpose();
  const Eigen::MatrixXd M = Q * GKG * Q;
  // Both scales fitted to the residuals' second moments, E[r r^T] = s_w^2 Q + s_e^2 M
  // (least squares over the entries; Q r = r): the white part's scale is not known either,
  // since the stated robot noise may cover a smooth error's visible part.
  const double aa = dof, ab = M.trace(), bb = (M.array() * M.array()).sum();
  const double ay = chi2, by = r.dot(M * r);
  double sw = chi2 / dof, se = 0;
  const double det = aa * bb - ab * ab;
  if (det > 0) {
    sw = (bb * ay - ab * by) / det;
    se = (aa * by - ab * ay) / det;
    if (se < 0) {
      se = 0;
      sw = chi2 / dof;
    } else if (sw < 0) {
      sw = 0;
      se = by / bb;
    }
  }
  if (excess_out) *excess_out = se;
  const Eigen::MatrixXd B = Hinv * J.transpose();
  return B * (sw * Eigen::MatrixXd::Identity(rows, rows) + se * GKG) * B.transpose();
}

}  // namespace spherecal::detail
