// SPDX-License-Identifier: BSD-3-Clause
// Closed-form start of the rigid hand-eye solve. Overview: hand_eye_solver.h.
#include <Eigen/QR>
#include <Eigen/SVD>

#include "hand_eye_estimators.h"
#include "hand_eye_solver.h"
#include "spherecal/registration/paired_point.h"

namespace spherecal::detail {

Rigid closedForm(const Problem& pb, const std::vector<char>& mask,
                 const std::optional<Eigen::Vector3d>& p_known) {
  Rigid x;
  const int m = countMask(mask);
  if (p_known) {
    Eigen::Matrix3Xd src(3, m), tgt(3, m);
    int k = 0;
    for (int i = 0; i < pb.n; ++i)
      if (mask[static_cast<std::size_t>(i)]) {
        src.col(k) = pb.c[static_cast<std::size_t>(i)];
        tgt.col(k++) = targetPoint(pb, i, *p_known);
      }
    const Eigen::Matrix4d T = WeightedRigidEstimator().estimate(src, tgt, Eigen::VectorXd::Ones(m));
    x.R = T.topLeftCorner<3, 3>();
    x.t = T.topRightCorner<3, 1>();
    x.p = *p_known;
    return x;
  }
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(3 * m, 15);
  Eigen::VectorXd rhs(3 * m);
  int k = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    const Eigen::Vector3d& c = pb.c[static_cast<std::size_t>(i)];
    for (int col = 0; col < 3; ++col)
      M.block<3, 3>(3 * k, 3 * col) = c(col) * Eigen::Matrix3d::Identity();  // vec(R) col-major
    M.block<3, 3>(3 * k, 9).setIdentity();
    M.block<3, 3>(3 * k, 12) = -pb.A[static_cast<std::size_t>(i)];
    rhs.segment<3>(3 * k) = pb.b[static_cast<std::size_t>(i)];
    ++k;
  }
  const Eigen::VectorXd sol = M.colPivHouseholderQr().solve(rhs);
  const Eigen::Matrix3d Rr = Eigen::Map<const Eigen::Matrix3d>(sol.data());
  x.R = nearestRotation(Rr);
  Eigen::MatrixXd N(3 * m, 6);
  k = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    N.block<3, 3>(3 * k, 0).setIdentity();
    N.block<3, 3>(3 * k, 3) = -pb.A[static_cast<std::size_t>(i)];
    rhs.segment<3>(3 * k) =
        pb.b[static_cast<std::size_t>(i)] - x.R * pb.c[static_cast<std::size_t>(i)];
    ++k;
  }
  const Eigen::VectorXd tp = N.colPivHouseholderQr().solve(rhs);
  x.t = tp.head<3>();
  x.p = tp.tail<3>();
  return x;
}

}  // namespace spherecal::detail
