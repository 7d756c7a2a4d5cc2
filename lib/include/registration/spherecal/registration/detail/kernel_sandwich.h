// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The kernel and residual-maker sandwiches of the honest covariance (internal;
// hand_eye_covariance.cpp).
#include <Eigen/Core>

#include "spherecal/types.h"  // AlignedVector

namespace spherecal::detail {

/// D (k (x) I_3) D^T for D block diagonal (3 x 3 blocks D_i, i < m) and the kernel k (m x m):
/// the 3m x 3m matrix the dense products `D * K * D.transpose()` give, bit for bit (entries
/// that are exactly zero may differ in sign), at a 3m-th of their cost.
Eigen::MatrixXd kernelSandwich(const AlignedVector<Eigen::Matrix3d>& D, const Eigen::MatrixXd& k);

/// Q X Q for a symmetric X (N x N) and the residual maker Q = I - J H^-1 J^T of J (N x k),
/// given JH = J H^-1: X - Y J^T - J Y^T with Y = X JH - J (JH^T X JH) / 2, in O(N^2 k) where
/// the dense products take O(N^3). The same matrix up to rounding (~1e-15 of its norm).
Eigen::MatrixXd residualSandwich(const Eigen::MatrixXd& X, const Eigen::MatrixXd& J, const Eigen::MatrixXd& JH);

}  // namespace spherecal::detail
