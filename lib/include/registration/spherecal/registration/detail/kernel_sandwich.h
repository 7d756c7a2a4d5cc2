// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The kernel sandwich of the honest covariance (internal; hand_eye_covariance.cpp).
#include <Eigen/Core>

#include "spherecal/types.h"  // AlignedVector

namespace spherecal::detail {

/// D (k (x) I_3) D^T for D block diagonal (3 x 3 blocks D_i, i < m) and the kernel k (m x m):
/// the 3m x 3m matrix the dense products `D * K * D.transpose()` give, bit for bit (entries
/// that are exactly zero may differ in sign), at a 3m-th of their cost.
Eigen::MatrixXd kernelSandwich(const AlignedVector<Eigen::Matrix3d>& D, const Eigen::MatrixXd& k);

}  // namespace spherecal::detail
