// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Internals of the rigid hand-eye solve (lib/src/registration/hand_eye_*.cpp) that the
/// tests reach: the prepared, whitened problem and the Levenberg-Marquardt normal equations.
/// Not API: spherecal::detail may change in any release.
///
/// Model (both setups, Liu 2021 eq. 1-2): q_i = A_i p + b_i with
///   eye-to-hand (T_BC c_i = T_BE_i p_E):  A_i = R_i,    b_i = t_i
///   eye-in-hand (T_BE_i T_EC c_i = p_B):  A_i = R_i^T,  b_i = -R_i^T t_i,
/// and the unknown X = (R, t) satisfies R c_i + t = q_i. The whitened residual is
/// r_i = W_i (c_i - R^T (q_i - t)), W_i = L_i^-1 with L_i L_i^T = C_i + sigma_r^2 I.
#include <Eigen/Core>
#include <vector>

#include "spherecal/registration/hand_eye.h"
#include "spherecal/types.h"

namespace spherecal::detail {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

/// The prepared problem: per observation the centre with its side, A_i, b_i and W_i.
struct Problem {
  Setup setup = Setup::EyeToHand;
  int n = 0;
  AlignedVector<Eigen::Vector3d> c;  // centre in the scanner frame, with its side
  AlignedVector<Eigen::Matrix3d> A;
  AlignedVector<Eigen::Vector3d> b;
  AlignedVector<Eigen::Matrix3d> W;  // L_i^-1, S_i = L_i L_i^T (scanner frame)
};

/// The unknowns: X = (R, t) and the sphere centre p (flange frame eye-to-hand, base frame
/// eye-in-hand).
struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// `sides[i]` (+1 / -1) is observation i's side; `robot_sigma` (mm) is added to each
/// centre covariance before whitening.
Problem buildProblem(const AlignedVector<HandEyeObservation>& obs, const std::vector<Side>& sides,
                     Setup setup, double robot_sigma);

/// Whitened residual r_i at x.
Eigen::Vector3d whitened(const Problem& pb, int i, const Rigid& x);

/// r_i at x and, when J is not null, its 3 x 9 derivative along applyStep's increment (the
/// LM's analytic Jacobian): dr/dw = -W [u]x, dr/dt = W R^T, dr/dp = -W R^T A_i with
/// u = R^T (q_i - t).
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x,
                                 Eigen::Matrix<double, 3, 9>* J);

enum class Loss { Squared, Cauchy };

/// Normal equations (9 x 9, order: body rotation, t, p) of the whitened problem at x with
/// IRLS weights of `loss` (k2: the Cauchy constant squared, whitened units); returns the cost
/// sum rho(|r_i|^2) over `mask`. H = sum w_i J_i^T J_i, g = sum w_i J_i^T r_i, J_i the
/// derivative of r_i along applyStep's increment. H and g may be null (cost only).
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Mat9* H, Vec9* g);

/// x (+) d: R exp([d_0..2]) (body-frame rotation), t + d_3..5, p + d_6..8.
Rigid applyStep(const Rigid& x, const Vec9& d);

}  // namespace spherecal::detail
