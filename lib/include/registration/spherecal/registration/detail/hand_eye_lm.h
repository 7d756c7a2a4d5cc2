// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Internals of the hand-eye solve (lib/src/registration/hand_eye_*.cpp) that the tests
/// reach: the one prepared, whitened problem with its optional extra unknowns, and the
/// normal equations of its Levenberg-Marquardt. Not API: spherecal::detail may change in any
/// release.
///
/// Model (both setups, Liu 2021 eq. 1-2): q_i = A_i p + b_i with
///   eye-to-hand (T_BC c_i = T_BE_i p_E):  A_i = R_i,    b_i = t_i
///   eye-in-hand (T_BE_i T_EC c_i = p_B):  A_i = R_i^T,  b_i = -R_i^T t_i,
/// and the unknown X = (R, t) satisfies R c_i(theta) + t = q_i. The whitened residual is
/// r_i = W_i (c_i(theta) - R^T (q_i - t)), W_i = L_i^-1 with L_i L_i^T = C_i + sigma_r^2 I.
/// c_i(theta) is the measured centre (x_i, s_i d_i, z_i) for the rigid model; the extras
/// (hand_eye_models.h) make it (x_i, s_i sqrt(R_eff^2 - r_i^2), z_i) (Extra::Radius, eq. 3
/// with R_eff) or (s_x x_i, s_i d_i, s_z z_i) (Extra::Scale).
#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <vector>

#include "spherecal/registration/hand_eye.h"
#include "spherecal/types.h"

namespace spherecal::detail {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

/// The optional unknowns beyond (R, t[, p]).
enum class Extra { None, Radius, Scale };

/// The prepared problem: per observation the centre with its side, A_i, b_i and W_i, and
/// which unknowns are solved.
///
/// Unknown order (the Jacobian's columns and the step's entries): body rotation (3), t (3),
/// p (3), extras (R_eff; or s_x, s_z). Without extras the system is always 9 wide and a
/// given p is pinned in the step; with extras a given p has no columns (unknowns()).
struct Problem {
  Setup setup = Setup::EyeToHand;
  int n = 0;
  bool estimate_p = true;
  Extra extra = Extra::None;
  AlignedVector<Eigen::Vector3d> c;  // measured centre in the scanner frame, with its side
  std::vector<double> side, r;       // the side's sign (+1 / -1); section radius r_i, mm
  AlignedVector<Eigen::Matrix3d> A;
  AlignedVector<Eigen::Vector3d> b;
  AlignedVector<Eigen::Matrix3d> W;  // L_i^-1, S_i = L_i L_i^T (scanner frame)
  /// Does the step carry p's three entries? (always without extras: pinned when given)
  bool pColumns() const { return estimate_p || extra == Extra::None; }
  int extraColumn() const { return pColumns() ? 9 : 6; }
  int extraCount() const { return extra == Extra::Radius ? 1 : extra == Extra::Scale ? 2 : 0; }
  int unknowns() const { return extraColumn() + extraCount(); }
};

/// The unknowns: X = (R, t), the sphere centre p (flange frame eye-to-hand, base frame
/// eye-in-hand), and the extras (untouched without them: R_eff, s_x = s_z = 1).
struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double radius = 0, sx = 1, sz = 1;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// S_i = C + sigma_r^2 I: a centre covariance with isotropic robot position noise (mm). The
/// one place the robot's term enters a whitening or a validation.
Eigen::Matrix3d withRobotTerm(const Eigen::Matrix3d& C, double robot_sigma);

/// `sides[i]` (+1 / -1) is observation i's side; `robot_sigma` (mm) is added to each
/// centre covariance before whitening (withRobotTerm). `extra` needs obs.r (Radius).
Problem buildProblem(const AlignedVector<HandEyeObservation>& obs, const std::vector<Side>& sides,
                     Setup setup, double robot_sigma, bool estimate_p, Extra extra = Extra::None);

/// c_i(theta): the centre the model predicts from the measurement (scanner frame, mm).
/// Inline: the LM evaluates it per sample at every iteration.
inline Eigen::Vector3d modelCentre(const Problem& pb, int i, const Rigid& x) {
  const std::size_t si = static_cast<std::size_t>(i);
  const Eigen::Vector3d& c = pb.c[si];
  switch (pb.extra) {
    case Extra::None:
      break;
    case Extra::Radius: {
      const double d2 = x.radius * x.radius - pb.r[si] * pb.r[si];
      return {x.sx * c.x(), pb.side[si] * (d2 > 0 ? std::sqrt(d2) : 0.0), x.sz * c.z()};
    }
    case Extra::Scale:
      return {x.sx * c.x(), c.y(), x.sz * c.z()};
  }
  return c;
}

/// Whitened residual r_i at x.
Eigen::Vector3d whitened(const Problem& pb, int i, const Rigid& x);

/// The Jacobian of r_i: 3 x 9 without extras, 3 x unknowns() (a MatrixXd) with them.
using Jac9 = Eigen::Matrix<double, 3, 9>;

/// r_i at x and, when J is not null, its derivative along applyStep's increment (the LM's
/// analytic Jacobian): dr/dw = -W [u]x, dr/dt = W R^T, dr/dp = -W R^T A_i with
/// u = R^T (q_i - t); dr/dR_eff = W (0, s_i R_eff / d_i, 0); dr/ds_x = W (x_i, 0, 0),
/// dr/ds_z = W (0, 0, z_i).
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, Jac9* J);
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, Eigen::MatrixXd* J);

enum class Loss { Squared, Cauchy };

/// Normal equations (order as Problem) of the whitened problem at x with IRLS weights of
/// `loss` (k2: the Cauchy constant squared, whitened units); returns the cost sum
/// rho(|r_i|^2) over `mask`. H = sum w_i J_i^T J_i, g = sum w_i J_i^T r_i, J_i the
/// derivative of r_i along applyStep's increment. H and g may be null (cost only). The 9 x 9
/// form is the rigid model's; the dynamic one serves every problem (unknowns() wide).
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Mat9* H, Vec9* g);
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Eigen::MatrixXd* H, Eigen::VectorXd* g);

/// x (+) d: R exp([d_0..2]) (body-frame rotation), t + d_3..5, p + d_6..8 (when pColumns()),
/// then the extras.
Rigid applyStep(const Problem& pb, const Rigid& x, const Eigen::Ref<const Eigen::VectorXd>& d);

/// The one Levenberg-Marquardt loop: minimises the cost of normalEquations over `mask` from
/// x0 (every model and method that iterates goes through it). Adds its iterations to
/// `iterations` when not null.
Rigid refine(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, Loss loss, double k,
             int max_iterations, int* iterations);

}  // namespace spherecal::detail
