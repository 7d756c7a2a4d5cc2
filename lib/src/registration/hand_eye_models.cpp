// SPDX-License-Identifier: BSD-3-Clause
// Hand-eye models beyond the rigid solve, and their choice by honest
// leave-one-out.
//
// The rigid family shares the rigid solver's noise model and whitening (hand_eye.cpp): with
// q_i = A_i p + b_i (eye-to-hand A_i = R_i, b_i = t_i; eye-in-hand A_i = R_i^T,
// b_i = -R_i^T t_i) and the whitening L_i^-1 of S_i = C_i + sigma_robot^2 I, the residual of
// sample i is r_i = L_i^-1 (c_i(theta) - R^T (q_i - t)), as in Liu 2021 eq. 1-2, with
//   rigid+radius: c_i = (x_i, s_i sqrt(R_eff^2 - r_i^2), z_i): eq. 3 with the effective
//     radius R_eff for the certified R. Departure from the paper, which takes R as given:
//     a laser sees the sphere larger or smaller than its certificate (spot size,
//     penetration; VDI/VDE 2634-2's probing error of size), and because d_i depends on R
//     through R / d_i, which varies from section to section, R_eff is separable from the
//     translation when the section radii spread (checked: its standard deviation must stay
//     below HandEyeModelOptions::max_radius_sigma_rel x R). The whitening keeps the
//     nominal-R covariance (the change of sigma_d with R_eff is second order for the
//     sub-millimetre offsets this model is for).
//   rigid+scale: c_i = (s_x x_i, s_i d_i, s_z z_i), i.e. the transform is R diag(s_x, 1, s_z):
//     the part of the paper's affine eq. 9 that a scanner's in-plane calibration error
//     produces (two unknowns, not six), kept rigid otherwise so that it does not absorb
//     robot error the way the 12-unknown affine does (Liu 2021 Table 2 shows the affine's
//     verify error above its calibrate error).
//   affine: the paper's method itself (eq. 9-13: reweighted affine least squares), run on
//     the same centres (our circle fits), so that the comparison is between models only.
// The choice among them by leave-one-out: hand_eye_model_choice.cpp.
// Each extended model is the one problem (detail/hand_eye_lm.h) with its extra unknowns: it
// starts from the rigid robust solve (inlier set, sides), then runs the one LM and the same
// chi-square gate on its own whitened residuals until the inlier set is stable
// (extendedFit): a fold of the leave-one-out therefore re-runs the gate.
#include "spherecal/registration/hand_eye_models.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "hand_eye_math.h"
#include "hand_eye_solver.h"
#include "spherecal/geometry/section.h"
#include "spherecal/error.h"
#include "spherecal/registration/observation.h"  // covarianceWithSide

namespace spherecal {
namespace {

using namespace detail;  // hand_eye_math.h: fmt, kNaN, scaledCondition

/// The radius offset can only be told from a translation along y through the variation of
/// dd_i/dR = R / d_i: refuse a radius whose standard deviation is too large, saying why.
void checkRadius(const Problem& pb, const std::vector<char>& mask, double radius, double sigma,
                 double limit) {
  if (std::isfinite(sigma) && sigma <= limit) return;
  double lo = std::numeric_limits<double>::infinity(), hi = 0, sum = 0, sum2 = 0;
  int m = 0;
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) {
      lo = std::min(lo, pb.r[i]);
      hi = std::max(hi, pb.r[i]);
      sum += pb.r[i];
      sum2 += pb.r[i] * pb.r[i];
      ++m;
    }
  const double sd = m > 1 ? std::sqrt(std::max(0.0, sum2 / m - (sum / m) * (sum / m))) : 0.0;
  throw DegenerateData(
      "the sphere radius cannot be estimated: the section radii spread too little (r from " +
      formatFixed(lo, 3) + " to " + formatFixed(hi, 3) + " mm, sd " + formatFixed(sd, 3) + " mm over " + std::to_string(m) +
      " samples), so R_eff (" + formatFixed(radius, 3) + " mm) has a standard deviation of " +
      (std::isfinite(sigma) ? formatFixed(sigma, 3) + " mm" : std::string("infinity")) + " > " + formatFixed(limit, 3) +
      " mm; take sections both near the sphere's equator and far from it, or give sphere.radius");
}

/// The extended model's covariance (body rotation, t, [p], extras) turned to the parent
/// frame's rotation axes, into `sol`'s sigmas; returned whole for the extras' sigmas.
Eigen::MatrixXd extendedCovariance(const Problem& pb, const RobustFit& f, const AlignedVector<HandEyeObservation>& obs,
                                   const HandEyeOptions& opt, HandEyeSolution& sol) {
  const int k = pb.unknowns();
  Eigen::MatrixXd cov = honestCovariance(covarianceInput(pb, f.inlier, f.x, obs, opt));
  Eigen::MatrixXd T = Eigen::MatrixXd::Identity(k, k);
  T.topLeftCorner<3, 3>() = f.x.R;  // body-frame rotation -> parent-frame axes
  cov = (T * cov * T.transpose()).eval();
  const int kp = pb.estimate_p ? 9 : 6;
  sol.covariance.topLeftCorner(kp, kp) = cov.topLeftCorner(kp, kp);
  sol.covariance_valid = sol.covariance.allFinite();
  const Eigen::VectorXd sd = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  sol.sigma_rotation_deg = Eigen::Vector3d(sd.head<3>() * 180.0 / kPi);
  sol.sigma_translation_mm = Eigen::Vector3d(sd.segment<3>(3));
  if (pb.estimate_p) sol.sigma_sphere_center_mm = Eigen::Vector3d(sd.segment<3>(6));
  return cov;
}

/// Rigid family beyond rigid: the problem with the model's extras, from the rigid robust
/// solution (extendedFit), and its report.
HandEyeModelSolution solveExtended(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                                   HandEyeModel model, const HandEyeModelOptions& mopt,
                                   const HandEyeSolution& rigid, bool predict_only, const Problem* rigid_pb) {
  const std::size_t n = obs.size();
  if (model == HandEyeModel::RigidRadius)
    for (std::size_t i = 0; i < n; ++i)
      if (!(obs[i].r > 0) || !(obs[i].sphere_radius > 0))
        throw InvalidInput("observation " + std::to_string(i) +
                           (obs[i].r > 0 ? ": sphere radius not given, needed by rigid+radius"
                                         : ": no section radius (a measured centre, such as a 3D cloud's sphere fit, "
                                           "has none), needed by rigid+radius: use model rigid, rigid+scale or affine"));
  const Extra extra = model == HandEyeModel::RigidRadius ? Extra::Radius : Extra::Scale;
  // The rigid problem with the extras (buildProblem's every other field does not depend on them).
  Problem pb = rigid_pb ? *rigid_pb : buildProblem(obs, rigid.sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
  pb.extra = extra;
  SPHERECAL_ASSERT(rigid.transform.isRigid());  // best's solve: the start of every extension
  const Eigen::Isometry3d T_rigid = rigid.transform.isometry();
  Rigid x0;
  x0.R = T_rigid.linear();
  x0.t = T_rigid.translation();
  x0.p = rigid.sphere_center;
  x0.radius = n > 0 ? obs[0].sphere_radius : 0;
  std::vector<char> prior(n, 0);
  for (std::size_t i = 0; i < n; ++i) prior[i] = rigid.weights[i] > 0;
  const RobustFit f = extendedFit(pb, prior, x0, opt, toString(model));
  const Rigid& x = f.x;

  HandEyeModelSolution out;
  out.model = model;
  HandEyeSolution& sol = out.solution;
  // rigid+scale's R diag(s_x, 1, s_z) is no rotation: affine (scanner_transform.h); under
  // rigid+radius s = 1 and the product is R bit for bit.
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  A.linear() = x.R * Eigen::Vector3d(x.sx, 1.0, x.sz).asDiagonal();
  A.translation() = x.t;
  sol.transform = model == HandEyeModel::RigidScale ? ScannerTransform::affine(A)
                                                    : ScannerTransform::rigid(Eigen::Isometry3d(A.matrix()));
  sol.sphere_center = x.p;
  sol.sphere_center_estimated = pb.estimate_p;
  sol.sides = rigid.sides;
  sol.iterations = f.iterations;
  sol.robust_scale = f.scale;
  sol.notes = rigid.notes;
  const int col = pb.extraColumn();
  const bool check_radius = model == HandEyeModel::RigidRadius && std::isfinite(mopt.max_radius_sigma_rel);
  if (predict_only && !opt.covariance && !check_radius) {
    // A fold predicts with the transform, centre and R_eff alone.
    if (model == HandEyeModel::RigidRadius) {
      out.sphere_radius_effective = x.radius;
      out.sigma_sphere_radius_effective = kNaN;
    } else {
      out.scanner_scale = Eigen::Vector2d(x.sx, x.sz);
    }
    return out;
  }
  reportGate(pb, f, opt.outlier_gate * f.scale, false, toString(model), sol);
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  normalEquations(pb, f.inlier, x, Loss::Squared, 0, &H, &g);
  sol.condition_number = scaledCondition(H);
  const int dof = 3 * countMask(f.inlier) - pb.unknowns();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(pb.unknowns(), pb.unknowns(), kNaN);
  // As the rigid solve: s^2 (J^T J)^-1, or the residuals' excess as smooth robot error.
  if (dof > 0 && (opt.covariance || check_radius)) cov = extendedCovariance(pb, f, obs, opt, sol);
  auto sdOf = [&](int j) { return std::sqrt(std::max(0.0, cov(j, j))); };
  if (model == HandEyeModel::RigidRadius) {
    const double sigma = dof > 0 ? sdOf(col) : kNaN;
    if (check_radius) checkRadius(pb, f.inlier, x.radius, sigma, mopt.max_radius_sigma_rel * x.radius);
    out.sphere_radius_effective = x.radius;
    out.sigma_sphere_radius_effective = sigma;
  } else {
    out.scanner_scale = Eigen::Vector2d(x.sx, x.sz);
    if (dof > 0) out.sigma_scanner_scale = Eigen::Vector2d(sdOf(col), sdOf(col + 1));
  }
  return out;
}

}  // namespace

namespace detail {

HandEyeModelSolution solveModel(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                                HandEyeModel model, const HandEyeModelOptions& mopt, const HandEyeSolution* rigid,
                                bool predict_only, const Eigen::Vector3d* closed_form_p, const Problem* rigid_pb) {
  SPHERECAL_ASSERT(!rigid_pb || (rigid && rigid_pb->extra == Extra::None));
  if (model == HandEyeModel::RigidRadius || model == HandEyeModel::RigidScale) {
    SPHERECAL_ASSERT(rigid);
    return solveExtended(obs, opt, model, mopt, *rigid, predict_only, rigid_pb);
  }
  HandEyeModelSolution out;
  out.model = model;
  if (model == HandEyeModel::Rigid) {
    SPHERECAL_ASSERT(rigid);
    out.solution = *rigid;
  } else {
    // Method paper with best's sides: `rigid` was solved on these observations with these
    // options, so the sides chooseSides would give here are rigid's, bit for bit.
    out.solution =
        solveMethod(obs, opt, HandEyeMethod::Paper, predict_only, rigid ? &rigid->sides : nullptr, closed_form_p,
                    rigid_pb);
  }
  return out;
}

/// The held-out prediction of a model's solution: formats.md's e_i, d from R_eff.
double predictHeldOut(const HandEyeOptions& opt, const HandEyeModelSolution& s, HandEyeObservation held) {
  if (s.sphere_radius_effective) held = withSphereRadius(held, *s.sphere_radius_effective);
  return handEyeResidual(opt.setup, s.solution.transform, s.solution.sphere_center, held);
}

}  // namespace detail

HandEyeModel parseHandEyeModel(const std::string& name) {
  for (HandEyeModel m : allHandEyeModels())
    if (toString(m) == name) return m;
  throw InvalidInput("unknown model '" + name + "', expected rigid, rigid+radius, rigid+scale or affine");
}

std::string toString(HandEyeModel model) {
  switch (model) {
    case HandEyeModel::RigidRadius: return "rigid+radius";
    case HandEyeModel::RigidScale: return "rigid+scale";
    case HandEyeModel::Affine: return "affine";
    case HandEyeModel::Rigid: break;
  }
  return "rigid";
}

std::vector<HandEyeModel> allHandEyeModels() {
  return {HandEyeModel::Rigid, HandEyeModel::RigidRadius, HandEyeModel::RigidScale, HandEyeModel::Affine};
}

HandEyeObservation withSphereRadius(const HandEyeObservation& obs, double R) {
  if (!(obs.r > 0) || !(obs.sphere_radius > 0) || !(R > 0)) return obs;
  // sigma_d as sectionToSphereCenter (sectionDepthSd, the floor at the equator); the d row
  // and column of the covariance scale by the ratio of dd/dr.
  auto gain = [&](double radius, double d) {
    if (!(obs.sigma_r > 0)) return d > 0 ? obs.r / d : 0.0;
    return sectionDepthSd(obs.r, d, radius, obs.sigma_r) / obs.sigma_r;
  };
  const double d2 = R * R - obs.r * obs.r;
  HandEyeObservation o = obs;
  o.d = d2 > 0 ? std::sqrt(d2) : 0.0;
  o.sphere_radius = R;
  const double k_old = gain(obs.sphere_radius, obs.d), k_new = gain(R, o.d);
  if (k_old > 0 && std::isfinite(k_new)) {
    const double f = k_new / k_old;
    o.covariance.row(1) *= f;
    o.covariance.col(1) *= f;
  }
  return o;
}

HandEyeModelSolution solveHandEyeModel(const AlignedVector<HandEyeObservation>& observations,
                                       const HandEyeOptions& options, HandEyeModel model,
                                       const HandEyeModelOptions& model_options) {
  detail::validate(observations, options);
  if (model == HandEyeModel::Affine) {
    HandEyeModelSolution out;
    out.model = model;
    out.solution = detail::solveMethod(observations, options, HandEyeMethod::Paper, false);
    return out;
  }
  // The rigid start under the estimated noise model; an extension then runs on the
  // observations and options as given.
  const detail::Prepared pr = detail::prepare(observations, options);
  HandEyeSolution rigid = detail::solveMethod(pr.obs, pr.options, HandEyeMethod::Best, false);
  rigid.robot_noise = pr.noise;
  if (model == HandEyeModel::Rigid) return detail::solveModel(pr.obs, pr.options, model, model_options, &rigid);
  return detail::solveModel(observations, options, model, model_options, &rigid);
}

}  // namespace spherecal
