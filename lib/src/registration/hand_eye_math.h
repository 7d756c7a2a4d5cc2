// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Small helpers shared by the pieces of the hand-eye solver (hand_eye_solver.h); internal.
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "spherecal/geometry/so3.h"  // kPi, median
#include "spherecal/text.h"

namespace spherecal::detail {

// sqrt(median of chi-square with 3 dof = 2.366): median whitened norm of a consistent sample.
constexpr double kMedianWhitenedNorm = 1.5382;
// Cauchy constant for 95 % efficiency under Gaussian noise.
constexpr double kCauchyC = 2.3849;
/// A value not computed (a fold that failed, a sigma without degrees of freedom).
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
  return m;
}

inline Eigen::Matrix3d expSO3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

/// Condition number of the Jacobi-scaled normal matrix (scale-free: rad vs mm columns).
inline double scaledCondition(const Eigen::MatrixXd& H) {
  const Eigen::VectorXd dinv = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd Hs = dinv.asDiagonal() * H * dinv.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hs);
  const double lo = es.eigenvalues()(0), hi = es.eigenvalues()(es.eigenvalues().size() - 1);
  return lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
}

}  // namespace spherecal::detail

#include "spherecal/registration/detail/hand_eye_lm.h"  // Problem
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/types.h"

namespace spherecal::detail {

/// What the covariance of a hand-eye solve needs per used sample (hand_eye_covariance.cpp).
struct CovarianceInput {
  std::vector<Eigen::MatrixXd> J;     ///< 3 x k Jacobian of the whitened residual
  AlignedVector<Eigen::Vector3d> r;   ///< whitened residual at the solution
  AlignedVector<Eigen::Matrix3d> G;   ///< d(whitened residual) / d(robot position error, base frame)
  AlignedVector<Eigen::Isometry3d> T_BE;
  AlignedVector<Eigen::Vector3d> c;   ///< measured sphere centre, scanner frame (mm)
  AlignedVector<Eigen::Matrix3d> W;   ///< d(whitened residual) / d(measured centre) (the whitening)
  AlignedVector<Eigen::Vector3d> bow;  ///< HandEyeObservation::bow_response per sample; empty: no bow term
  std::vector<double> r_section;      ///< section circle radius r_i (mm), 0 = unknown
  double bow_prior = 0;               ///< HandEyeOptions::bow_curvature_sd
  /// Optional, per sample: the Jacobian that maps the residuals' covariance to the unknowns'
  /// when it is not J (rigid+radius near the equator; covarianceInput says why). The scales
  /// are fitted through J's residual maker either way.
  std::vector<Eigen::MatrixXd> J_map;
};

/// Covariance of the k unknowns (the Jacobian's order) with the residuals' excess over the
/// noise model attributed to a smooth pose-dependent robot error and a smooth error of the
/// head over its field of view; see the .cpp. `excess_out` (optional): the fitted variance of
/// the robot's smooth error, mm^2 (0 when the residuals show none).
Eigen::MatrixXd honestCovariance(const CovarianceInput& in, double* excess_out = nullptr);

/// G of CovarianceInput for the unknown rotation R, whitening W and robot rotation R_i.
inline Eigen::Matrix3d robotErrorGain(Setup setup, const Eigen::Matrix3d& W, const Eigen::Matrix3d& R,
                                      const Eigen::Matrix3d& R_i) {
  // eye-to-hand: q_i = R_i p + t_i, r_i = W (c_i - R^T (q_i - t)): dr/dt_i = -W R^T.
  // eye-in-hand: q_i = R_i^T (p - t_i): dr/dt_i = W R^T R_i^T.
  if (setup == Setup::EyeToHand) return -W * R.transpose();
  return W * R.transpose() * R_i.transpose();
}

}  // namespace spherecal::detail

namespace spherecal::detail {

/// One model on `obs` under options whose noise model is in (prepare): the rigid family
/// starts from `rigid` (method best's solve on the same `obs` and `opt`; required for the
/// rigid family, null only for affine when it could not be solved); affine takes its
/// automatic sides instead of choosing them again, and `closed_form_p` (solveBest's, on the
/// same `obs` and `opt`) as its sphere centre when given. `predict_only`: as solveMethod.
/// `rigid_pb` (optional, with `rigid`): the problem solveBest solved for `rigid` (its
/// `problem`), which every model's own problem starts from instead of building it again.
HandEyeModelSolution solveModel(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                                HandEyeModel model, const HandEyeModelOptions& mopt, const HandEyeSolution* rigid,
                                bool predict_only = false, const Eigen::Vector3d* closed_form_p = nullptr,
                                const Problem* rigid_pb = nullptr);
/// formats.md's e_i of a held-out sample under a model's solution (d from its R_eff).
double predictHeldOut(const HandEyeOptions& opt, const HandEyeModelSolution& s, HandEyeObservation held);

}  // namespace spherecal::detail
