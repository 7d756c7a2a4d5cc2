// SPDX-License-Identifier: BSD-3-Clause
// Honest standard deviations of a hand-eye solve.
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
// A second smooth component, the head's error over its field of view (a kernel over the
// measured centres in the scanner frame), is fitted beside it; all scales >= 0.
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "hand_eye_math.h"
#include "spherecal/registration/detail/kernel_sandwich.h"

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

/// Non-negative least squares of r r^T ~ sum_k s_k M_k over the entries (M_k symmetric):
/// every subset of components is solved by its normal equations and the feasible one that
/// explains most of the residuals' second moment wins (few components: exhaustive is exact).
/// All scales 0 except the first (r'r / tr M_0) when nothing else is feasible.
std::vector<double> nonNegativeMoments(const std::vector<Eigen::MatrixXd>& M, const Eigen::VectorXd& r) {
  const std::size_t n = M.size();
  Eigen::MatrixXd A(n, n);
  Eigen::VectorXd y(n);
  for (std::size_t a = 0; a < n; ++a) {
    y(static_cast<Eigen::Index>(a)) = r.dot(M[a] * r);
    // Symmetric: the entrywise products are the same either way round, so is their sum.
    for (std::size_t b = 0; b <= a; ++b)
      A(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) =
          A(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(a)) = (M[a].array() * M[b].array()).sum();
  }
  std::vector<double> best(n, 0.0);
  const double tr0 = M[0].trace();
  if (tr0 > 0) best[0] = std::max(0.0, y(0) / tr0);
  double best_gain = best[0] * y(0);
  for (unsigned set = 1; set < (1u << n); ++set) {
    std::vector<Eigen::Index> idx;
    for (std::size_t a = 0; a < n; ++a)
      if (set & (1u << a)) idx.push_back(static_cast<Eigen::Index>(a));
    const Eigen::Index k = static_cast<Eigen::Index>(idx.size());
    Eigen::MatrixXd As(k, k);
    Eigen::VectorXd ys(k);
    for (Eigen::Index a = 0; a < k; ++a) {
      ys(a) = y(idx[static_cast<std::size_t>(a)]);
      for (Eigen::Index b = 0; b < k; ++b) As(a, b) = A(idx[static_cast<std::size_t>(a)], idx[static_cast<std::size_t>(b)]);
    }
    Eigen::FullPivLU<Eigen::MatrixXd> lu(As);
    if (lu.rank() < k) continue;
    const Eigen::VectorXd s = lu.solve(ys);
    if ((s.array() < 0).any()) continue;
    const double gain = s.dot(ys);  // the drop of the objective |r r^T - sum s M|^2
    if (gain > best_gain) {
      best_gain = gain;
      std::fill(best.begin(), best.end(), 0.0);
      for (Eigen::Index a = 0; a < k; ++a) best[static_cast<std::size_t>(idx[static_cast<std::size_t>(a)])] = s(a);
    }
  }
  return best;
}

/// The move of one measured centre (scanner frame) per unit bow curvature: bow_response f of
/// its circle fit, scaled by C_y / r for the in-plane part (observation.h, bowResponse).
Eigen::Vector3d bowSensitivity(const Eigen::Vector3d& c, double r, const Eigen::Vector3d& f) {
  const double g = r > 0 ? c.y() / r : 0.0;
  return Eigen::Vector3d(g * f(0), -f(2), g * f(1));
}

}  // namespace

// (D K)'s entries have one non-zero term, D_i(a, c) k_ij; entry (3i+a, 3j+b) of X sums
// three, x_c = D_i(a, c) k_ij D_j(b, c), in the order Eigen 3.4's GEMM kernel does with SSE2
// (2 doubles a packet, 4 x 4 register blocks, no FMA, the depth in one panel): in order from
// zero, except the 2 rows of its one-packet block (rows 4 floor(3m/4) and the next, when 3m mod
// 4 >= 2) in the columns of its 4-column panels, which add the even and the odd depth indices
// below the 8-peeled depth apart, then the two, then the rest. Any other configuration (kernel,
// blocking from the cache sizes) takes the dense products themselves; the unit test compares
// both on random blocks. Entries that are exactly zero may differ in sign only.
Eigen::MatrixXd kernelSandwich(const AlignedVector<Eigen::Matrix3d>& D, const Eigen::MatrixXd& k) {
  const Eigen::Index m = k.rows(), n = 3 * m;
  using Traits = Eigen::internal::gebp_traits<double, double>;
  Eigen::Index kc = n, mc = n, nc = n;
  Eigen::internal::computeProductBlockingSizes<double, double, 1>(kc, mc, nc, Eigen::Index(1));
  const bool emulated = Eigen::internal::packet_traits<double>::size == 2 && Traits::mr == 4 && Traits::nr == 4 &&
                        kc >= n && (mc >= n || mc % 4 == 0) && (nc >= n || nc % 4 == 0);
#ifdef EIGEN_VECTORIZE_FMA
  constexpr bool kFma = true;
#else
  constexpr bool kFma = false;
#endif
  if (!emulated || kFma) {
    Eigen::MatrixXd Dm = Eigen::MatrixXd::Zero(n, n), K(n, n);
    for (Eigen::Index i = 0; i < m; ++i) {
      Dm.block<3, 3>(3 * i, 3 * i) = D[static_cast<std::size_t>(i)];
      for (Eigen::Index j = 0; j < m; ++j) K.block<3, 3>(3 * i, 3 * j) = k(i, j) * Eigen::Matrix3d::Identity();
    }
    return Dm * K * Dm.transpose();
  }
  const Eigen::Index split_row = n / 4 * 4, split_col = n / 4 * 4, peeled = n & ~Eigen::Index(7);
  const bool split = n - split_row >= 2;
  Eigen::MatrixXd X(n, n);
  for (Eigen::Index j = 0; j < m; ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Matrix3d& Di = D[static_cast<std::size_t>(i)];
      const Eigen::Matrix3d& Dj = D[static_cast<std::size_t>(j)];
      const double kij = k(i, j);
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          const Eigen::Index row = 3 * i + a, col = 3 * j + b;
          double x[3];
          for (int c = 0; c < 3; ++c) x[c] = (Di(a, c) * kij) * Dj(b, c);
          double acc = 0.0;
          int c = 0;
          if (split && row >= split_row && row < split_row + 2 && col < split_col) {
            double even = 0.0, odd = 0.0;
            for (; c < 3 && 3 * j + c < peeled; ++c) ((3 * j + c) % 2 ? odd : even) += x[c];
            acc = even + odd;
          }
          for (; c < 3; ++c) acc += x[c];
          X(row, col) = acc;
        }
    }
  return X;
}

// Q X Q = X - P X - X P + P X P with P = J JH^T: with E = X JH (X P = E J^T) and
// F = JH^T E (P X P = J F J^T, F symmetric), Q X Q = X - E J^T - J E^T + J F J^T
// = X - Y J^T - J Y^T for Y = E - J F / 2.
Eigen::MatrixXd residualSandwich(const Eigen::MatrixXd& X, const Eigen::MatrixXd& J, const Eigen::MatrixXd& JH) {
  const Eigen::MatrixXd E = X * JH;
  const Eigen::MatrixXd Y = E - 0.5 * (J * (JH.transpose() * E));
  Eigen::MatrixXd out = X;
  out.noalias() -= Y * J.transpose();
  out.noalias() -= J * Y.transpose();
  return out;
}

Eigen::MatrixXd honestCovariance(const CovarianceInput& in, double* excess_out) {
  const std::size_t m = in.J.size();
  const Eigen::Index k = m ? in.J[0].cols() : 0;
  const Eigen::Index rows = static_cast<Eigen::Index>(3 * m);
  if (excess_out) *excess_out = 0;
  Eigen::MatrixXd J(rows, k);
  Eigen::VectorXd r(rows);
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Index o = static_cast<Eigen::Index>(3 * i);
    J.middleRows(o, 3) = in.J[i];
    r.segment<3>(o) = in.r[i];
  }
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::MatrixXd Hinv = H.ldlt().solve(Eigen::MatrixXd::Identity(k, k));
  const double dof = static_cast<double>(rows - k);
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
  // G K G^T with G = diag(G_i) and K = (constant + V) (x) I_3.
  const Eigen::MatrixXd GKG = kernelSandwich(in.G, (constant + V.array()).matrix());
  // The head's own smooth error over its field of view (linearity along z and x, the laser
  // line's bow): an error of the measured centre that is a smooth function of where the
  // centre lies in the scanner frame, whatever the pose. Same polynomial kernel over the
  // centres (each axis over its RMS about the mean), with no constant part: a constant
  // offset of the head is the scanner frame's definition, not an error of the transform.
  // Measured 2026-12-23 (bench/README.md, "Honest sigmas over the presets"): paper-cell's
  // rotation z-rms 1.46 / 1.49 -> 1.30 / 1.34 (100 seeds), the other presets and HandEyeSync's
  // held-out check within noise. What it cannot carry: the parts of a head error the rigid
  // unknowns absorb whole (its offset, its rotation-like part) and the bow's common-mode bias.
  Eigen::MatrixXd WKW;
  const bool head_kernel = in.c.size() == m && in.W.size() == m;
  if (head_kernel) {
    Eigen::Vector3d mean_c = Eigen::Vector3d::Zero(), rms = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& c : in.c) mean_c += c / static_cast<double>(m);
    for (const Eigen::Vector3d& c : in.c) rms += (c - mean_c).cwiseAbs2() / static_cast<double>(m);
    rms = rms.cwiseSqrt();
    std::vector<Eigen::Vector3d> uc(m);
    for (std::size_t i = 0; i < m; ++i)
      for (int a = 0; a < 3; ++a) uc[i](a) = rms(a) > 0 ? (in.c[i](a) - mean_c(a)) / rms(a) : 0.0;
    Eigen::MatrixXd Kc(m, m);
    for (std::size_t i = 0; i < m; ++i)
      for (std::size_t j = 0; j < m; ++j) {
        const double a = 1.0 + 0.5 * uc[i].dot(uc[j]);
        Kc(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = a * a - 1.0;
      }
    WKW = kernelSandwich(in.W, Kc);  // W K_c W^T, W = diag(W_i), K_c (x) I_3
  }
  // The laser line's bow (bowSensitivity): one unknown curvature moves every centre by a known
  // pattern, whose common-mode part the rigid unknowns absorb and whose varying part the
  // residuals show; its scale is fitted with the others and its whole pattern enters the
  // sandwich, so the absorbed part is carried at the size the visible part implies.
  Eigen::VectorXd bow;
  const bool bow_term = head_kernel && in.r_section.size() == m && in.bow.size() == m;
  if (bow_term) {
    bow = Eigen::VectorXd::Zero(rows);
    for (std::size_t i = 0; i < m; ++i)
      bow.segment<3>(static_cast<Eigen::Index>(3 * i)) = in.W[i] * bowSensitivity(in.c[i], in.r_section[i], in.bow[i]);
  }
  // Q = I - J Hinv J^T, the residual maker; its sandwiches Q X Q by residualSandwich in
  // O((3m)^2 k): the dense products Q * X * Q, O((3m)^3), were 12 % of a batch's instructions
  // at 30 samples and 28 % of its CPU time at 100 (bench/README.md, "The covariance's
  // residual sandwiches").
  const Eigen::MatrixXd JH = J * Hinv;
  Eigen::MatrixXd Q = -(JH * J.transpose());
  Q.diagonal().array() += 1.0;
  // The scales fitted to the residuals' second moments, E[r r^T] = s_w^2 Q + sum_c s_c^2 Q K_c Q
  // (least squares over the entries, every scale >= 0; Q r = r): the white part's scale is not
  // known either, since the stated robot noise may cover a smooth error's visible part.
  std::vector<Eigen::MatrixXd> comp;
  comp.push_back(Q);
  comp.push_back(residualSandwich(GKG, J, JH));
  if (head_kernel) comp.push_back(residualSandwich(WKW, J, JH));
  if (bow_term) {
    const Eigen::VectorXd qb = Q * bow;
    comp.push_back(qb * qb.transpose());
  }
  const std::vector<double> scale = nonNegativeMoments(comp, r);
  const double sw = scale[0], se = scale[1], ss = head_kernel ? scale[2] : 0.0;
  // The stated bow (HandEyeOptions::bow_curvature_sd) as the floor of the fitted scale: most of
  // the pattern is absorbed (9 % of its squared norm stays visible on HandEyeSync's cam0), so
  // the fitted scale is noisy, and alone it left paper-cell's eye-in-hand cell at 1.30 / 1.44
  // z-rms on two axes (bench/README.md, "The bow in the uncertainty").
  const double sb = bow_term ? std::max(scale[3], in.bow_prior * in.bow_prior) : 0.0;
  if (excess_out) *excess_out = se;
  Eigen::MatrixXd B = JH.transpose();
  if (in.J_map.size() == m) {
    Eigen::MatrixXd Jm(rows, k);
    for (std::size_t i = 0; i < m; ++i) Jm.middleRows(static_cast<Eigen::Index>(3 * i), 3) = in.J_map[i];
    const Eigen::MatrixXd Hm = Jm.transpose() * Jm;
    B = Hm.ldlt().solve(Jm.transpose());
  }
  Eigen::MatrixXd S = sw * Eigen::MatrixXd::Identity(rows, rows) + se * GKG;
  if (ss > 0) S += ss * WKW;
  if (sb > 0) S += sb * bow * bow.transpose();
  return B * S * B.transpose();
}

}  // namespace spherecal::detail
