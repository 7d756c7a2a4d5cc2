// SPDX-License-Identifier: BSD-3-Clause
// Method `best`: the rigid robust start (sides given or chosen) and its report with the
// covariance. Overview: hand_eye_solver.h.
#include <string>

#include "hand_eye_solver.h"

namespace spherecal::detail {

void solveBest(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
               HandEyeSolution& sol, bool predict_only, std::optional<Eigen::Vector3d>* closed_form_p,
               Problem* problem) {
  const bool estimate_p = !opt.sphere_center.has_value();
  SideChoice sc = rigidStart(obs, opt);
  if (closed_form_p) {
    // rigidStart's robust fit on every sample from the closed form, sides as given: the centre
    // solvePaper starts from. After chooseSides the fit kept may have started elsewhere.
    bool given = true;
    for (const HandEyeObservation& o : obs) given &= o.side != kSideAuto;
    *closed_form_p = given ? sc.fit.closed_form_p : std::nullopt;
  }
  const Problem& pb = sc.pb;
  const RobustFit& f = sc.fit;
  sol.sides = sc.sides;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = f.x.R;
  T.translation() = f.x.t;
  sol.transform = ScannerTransform::rigid(T);
  sol.sphere_center = f.x.p;
  sol.sphere_center_estimated = estimate_p;
  sol.iterations = f.iterations;
  sol.robust_scale = f.scale;
  reportGate(pb, f, opt.outlier_gate * f.scale, predict_only, "", sol);
  if (problem) *problem = pb;
  if (predict_only) return;
  // Covariance and observability at the solution (plain least squares on the inliers).
  Mat9 H;
  Vec9 g;
  normalEquations(pb, f.inlier, f.x, Loss::Squared, 0, &H, &g);
  const int k = estimate_p ? 9 : 6;
  const int m = countMask(f.inlier);
  const Eigen::MatrixXd Hk = H.topLeftCorner(k, k);
  sol.condition_number = scaledCondition(Hk);
  const int dof = 3 * m - k;
  if (dof > 0 && opt.covariance) {
    // s^2 (J^T J)^-1, or with the residuals' excess as smooth robot error (hand_eye_covariance.cpp)
    Mat9 cov = Mat9::Zero();
    cov.topLeftCorner(k, k) = honestCovariance(covarianceInput(pb, f.inlier, f.x, obs, opt));
    Mat9 Tr = Mat9::Identity();
    Tr.topLeftCorner<3, 3>() = f.x.R;  // body-frame rotation -> parent-frame axes
    sol.covariance = Tr * cov * Tr.transpose();
    sol.covariance_valid = sol.covariance.allFinite();
    const Vec9 sd = sol.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    sol.sigma_rotation_deg = Eigen::Vector3d(sd.head<3>() * 180.0 / kPi);
    sol.sigma_translation_mm = Eigen::Vector3d(sd.segment<3>(3));
    if (estimate_p) sol.sigma_sphere_center_mm = Eigen::Vector3d(sd.tail<3>());
  }
}

}  // namespace spherecal::detail
