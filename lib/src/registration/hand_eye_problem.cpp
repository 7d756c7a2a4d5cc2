// SPDX-License-Identifier: BSD-3-Clause
// The prepared hand-eye problem (one model for both setups and every extra unknown,
// whitening), input validation and observability checks. Overview: hand_eye_solver.h.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/registration/pose_spread.h"

namespace spherecal::detail {

Eigen::Matrix3d withRobotTerm(const Eigen::Matrix3d& C, double robot_sigma) {
  Eigen::Matrix3d S = C;
  S += robot_sigma * robot_sigma * Eigen::Matrix3d::Identity();
  return S;
}

Problem buildProblem(const AlignedVector<HandEyeObservation>& obs, const std::vector<Side>& sides,
                     Setup setup, double robot_sigma, bool estimate_p, Extra extra) {
  Problem pb;
  pb.setup = setup;
  pb.n = static_cast<int>(obs.size());
  pb.estimate_p = estimate_p;
  pb.extra = extra;
  const std::size_t n = obs.size();
  pb.c.reserve(n);
  pb.side.reserve(n);
  pb.r.reserve(n);
  pb.A.reserve(n);
  pb.b.reserve(n);
  pb.W.reserve(n);
  for (int i = 0; i < pb.n; ++i) {
    const HandEyeObservation& o = obs[static_cast<std::size_t>(i)];
    const Side s = sides[static_cast<std::size_t>(i)];
    pb.c.push_back(centerWithSide(o, s));
    pb.side.push_back(sign(s));
    pb.r.push_back(o.r);
    const Eigen::Matrix3d Ri = o.T_BE.linear();
    const Eigen::Vector3d ti = o.T_BE.translation();
    if (setup == Setup::EyeToHand) {
      pb.A.push_back(Ri);
      pb.b.push_back(ti);
    } else {
      pb.A.push_back(Ri.transpose());
      pb.b.push_back(-Ri.transpose() * ti);
    }
    Eigen::LLT<Eigen::Matrix3d> llt(withRobotTerm(covarianceWithSide(o, s), robot_sigma));
    pb.W.push_back(llt.matrixL().solve(Eigen::Matrix3d::Identity()));
  }
  return pb;
}

double residualMm(const Problem& pb, int i, const Rigid& x) {
  return (x.R * modelCentre(pb, i, x) + x.t - targetPoint(pb, i, x.p)).norm();
}

Eigen::Vector3d whitened(const Problem& pb, int i, const Rigid& x) {
  const Eigen::Vector3d u = x.R.transpose() * (targetPoint(pb, i, x.p) - x.t);
  return pb.W[static_cast<std::size_t>(i)] * (modelCentre(pb, i, x) - u);
}

int countMask(const std::vector<char>& mask) {
  return static_cast<int>(std::count(mask.begin(), mask.end(), 1));
}

// --- observability -----------------------------------------------------------------------

void checkObservability(const Problem& pb, const std::vector<char>& mask, bool estimate_p,
                        const HandEyeOptions& opt, const std::string& context) {
  const int m = countMask(mask);
  const int need = minHandEyeObservations(estimate_p);
  if (m < need)
    throw DegenerateData(context + ": " + std::to_string(m) + " usable samples, need at least " +
                         std::to_string(need) +
                         (estimate_p ? " (sphere centre estimated: 9 unknowns; the closed-form start solves 15)"
                                     : " (sphere centre given: 6 unknowns)"));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) mean += pb.c[static_cast<std::size_t>(i)];
  mean /= m;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) {
      const Eigen::Vector3d d = pb.c[static_cast<std::size_t>(i)] - mean;
      cov += d * d.transpose() / m;
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d sd = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  if (sd(1) < opt.min_spread_ratio * sd(2) || sd(2) <= 0)
    throw DegenerateData(context + ": the sphere centres (scanner frame) are nearly collinear " +
                         "(spread " + formatFixed(sd(1), 3) + " across a line of spread " + formatFixed(sd(2), 3) +
                         "); the rotation about that line is undetermined: vary the sphere's " +
                         "position in the laser plane");
  if (!estimate_p) return;
  // p is separable from t only along directions d with A_i d not constant over i
  // (rotationSpread: sqrt(eigenvalue) ~ RMS rotation spread, rad).
  AlignedVector<Eigen::Matrix3d> used;
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) used.push_back(pb.A[static_cast<std::size_t>(i)]);
  const RotationSpread rs = rotationSpread(used);
  const double min_spread = opt.min_rotation_spread_deg;
  const std::string frame =
      !opt.rotation_frame.empty() ? opt.rotation_frame : pb.setup == Setup::EyeToHand ? "flange" : "base";
  const std::string degenerate = rotationDegeneracy(rs, min_spread, frame);
  if (!degenerate.empty()) throw DegenerateData(context + ": " + degenerate);
}

// --- validation -------------------------------------------------------------------------

void validate(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  validateHandEyeOptions(opt);
  if (obs.size() > kMaxHandEyeObservations)
    throw InvalidInput(std::to_string(obs.size()) + " calibrate samples, at most " + std::to_string(kMaxHandEyeObservations) +
                       " (the honest covariance holds dense (3m)^2 matrices: about 0.6 GB at the limit); give the others "
                       "role verify, or split the dataset");
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const HandEyeObservation& o = obs[i];
    const std::string where = "observation " + std::to_string(i) + ": ";
    if (!std::isfinite(o.x) || !std::isfinite(o.z) || !std::isfinite(o.d))
      throw InvalidInput(where + "centre (x, d, z) is not finite");
    if (o.d < 0) throw InvalidInput(where + "d = " + formatFixed(o.d, 3) + ", expected >= 0");
    if (o.side != Side::Plus && o.side != Side::Minus && o.side != Side::Auto)
      throw InvalidInput(where + "side " + std::to_string(static_cast<int>(o.side)) +
                         ", expected +1, -1 or auto (0)");
    if (!o.T_BE.matrix().allFinite()) throw InvalidInput(where + "robot pose is not finite");
    const Eigen::Matrix3d R = o.T_BE.linear();
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
    if (orth > 1e-6 || R.determinant() < 0)
      throw InvalidInput(
          where + "robot pose rotation is not orthonormal (|R^T R - I| = " + formatFixed(orth, 9) + ")");
    const Eigen::Matrix3d& C = o.covariance;
    if (!C.allFinite() || (C - C.transpose()).norm() > 1e-9 * (1 + C.norm()))
      throw InvalidInput(where + "centre covariance is not finite and symmetric");
    const Eigen::Matrix3d S = withRobotTerm(C, opt.robot_sigma);
    Eigen::LLT<Eigen::Matrix3d> llt(S);
    if (llt.info() != Eigen::Success || S.diagonal().minCoeff() <= 0)
      throw InvalidInput(where + "centre covariance (+ robot noise) is not positive definite");
  }
}

}  // namespace spherecal::detail
