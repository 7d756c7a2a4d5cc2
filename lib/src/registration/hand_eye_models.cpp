// SPDX-License-Identifier: BSD-3-Clause
// Hand-eye models beyond the rigid solve (issue 10, part 3), and their choice by honest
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
// Each extended model starts from the rigid robust solve (inlier set, sides), then runs its
// own least squares and the same chi-square gate on its own whitened residuals until the
// inlier set is stable: a fold of the leave-one-out therefore re-runs the gate.
#include "spherecal/registration/hand_eye_models.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "hand_eye_math.h"
#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/registration/observation.h"  // covarianceWithSide

namespace spherecal {
namespace {

using namespace detail;  // hand_eye_math.h: fmt, skew, expSO3, median, scaledCondition





int extraCount(HandEyeModel m) {
  return m == HandEyeModel::RigidRadius ? 1 : m == HandEyeModel::RigidScale ? 2 : 0;
}

// --- the extended rigid problem ------------------------------------------------------------

struct Ext {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), p = Eigen::Vector3d::Zero();
  double radius = 0, sx = 1, sz = 1;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

struct ExtProblem {
  HandEyeModel model = HandEyeModel::RigidRadius;
  bool estimate_p = true;
  int n = 0, k = 0;  // observations, unknowns
  std::vector<double> x, z, d, r, side;
  AlignedVector<Eigen::Matrix3d> A, W;
  AlignedVector<Eigen::Vector3d> b;
};

ExtProblem buildExt(const AlignedVector<HandEyeObservation>& obs, const std::vector<Side>& sides,
                    const HandEyeOptions& opt, HandEyeModel model) {
  ExtProblem pb;
  pb.model = model;
  pb.estimate_p = !opt.sphere_center.has_value();
  pb.n = static_cast<int>(obs.size());
  pb.k = 6 + (pb.estimate_p ? 3 : 0) + extraCount(model);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const HandEyeObservation& o = obs[i];
    const double s = sign(sides[i]);
    pb.x.push_back(o.x);
    pb.z.push_back(o.z);
    pb.d.push_back(o.d);
    pb.r.push_back(o.r);
    pb.side.push_back(s);
    const Eigen::Matrix3d Ri = o.T_BE.linear();
    const Eigen::Vector3d ti = o.T_BE.translation();
    pb.A.push_back(opt.setup == Setup::EyeToHand ? Ri : Eigen::Matrix3d(Ri.transpose()));
    pb.b.push_back(opt.setup == Setup::EyeToHand ? ti : Eigen::Vector3d(-Ri.transpose() * ti));
    Eigen::Matrix3d S = covarianceWithSide(o, sides[i]);
    S += opt.robot_sigma * opt.robot_sigma * Eigen::Matrix3d::Identity();
    pb.W.push_back(Eigen::LLT<Eigen::Matrix3d>(S).matrixL().solve(Eigen::Matrix3d::Identity()));
  }
  return pb;
}

double dOf(const ExtProblem& pb, std::size_t i, const Ext& x) {
  if (pb.model != HandEyeModel::RigidRadius) return pb.d[i];
  const double d2 = x.radius * x.radius - pb.r[i] * pb.r[i];
  return d2 > 0 ? std::sqrt(d2) : 0.0;
}

Eigen::Vector3d centreOf(const ExtProblem& pb, std::size_t i, const Ext& x) {
  return {x.sx * pb.x[i], pb.side[i] * dOf(pb, i, x), x.sz * pb.z[i]};
}

Eigen::Vector3d targetOf(const ExtProblem& pb, std::size_t i, const Ext& x) {
  return pb.A[i] * x.p + pb.b[i];
}

/// Whitened residual of sample i and, when J is given, its Jacobian (3 x k: body rotation,
/// t, [p], extras).
Eigen::Vector3d residual(const ExtProblem& pb, std::size_t i, const Ext& x, Eigen::MatrixXd* J) {
  const Eigen::Vector3d u = x.R.transpose() * (targetOf(pb, i, x) - x.t);
  const Eigen::Matrix3d& W = pb.W[i];
  const Eigen::Vector3d res = W * (centreOf(pb, i, x) - u);
  if (J) {
    J->resize(3, pb.k);
    J->block<3, 3>(0, 0) = -W * skew(u);
    J->block<3, 3>(0, 3) = W * x.R.transpose();
    int col = 6;
    if (pb.estimate_p) {
      J->block<3, 3>(0, 6) = -W * x.R.transpose() * pb.A[i];
      col = 9;
    }
    if (pb.model == HandEyeModel::RigidRadius) {
      const double d = dOf(pb, i, x);
      J->col(col) = W * Eigen::Vector3d(0, d > 0 ? pb.side[i] * x.radius / d : 0.0, 0);
    } else if (pb.model == HandEyeModel::RigidScale) {
      J->col(col) = W * Eigen::Vector3d(pb.x[i], 0, 0);
      J->col(col + 1) = W * Eigen::Vector3d(0, 0, pb.z[i]);
    }
  }
  return res;
}

double normal(const ExtProblem& pb, const std::vector<char>& mask, const Ext& x, Eigen::MatrixXd* H,
              Eigen::VectorXd* g) {
  if (H) {
    H->setZero(pb.k, pb.k);
    g->setZero(pb.k);
  }
  double cost = 0;
  Eigen::MatrixXd J;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    const Eigen::Vector3d r = residual(pb, i, x, H ? &J : nullptr);
    cost += r.squaredNorm();
    if (H) {
      // H += J^T J, one triangle mirrored: the arithmetic of Eigen's product at depth 3 (each
      // entry summed over the 3 rows in order from zero, then added), bit for bit, without
      // its GEMM packing (bench/README.md, 2026-12-23).
      for (Eigen::Index b = 0; b < pb.k; ++b)
        for (Eigen::Index a = 0; a <= b; ++a) {
          double acc = 0.0;
          acc += J(0, a) * J(0, b);
          acc += J(1, a) * J(1, b);
          acc += J(2, a) * J(2, b);
          (*H)(a, b) += acc;
          if (a != b) (*H)(b, a) = (*H)(a, b);
        }
      g->noalias() += J.transpose() * r;
    }
  }
  return cost;
}

Ext step(const ExtProblem& pb, const Ext& x, const Eigen::VectorXd& d) {
  Ext y = x;
  y.R = x.R * expSO3(d.head<3>());
  y.t += d.segment<3>(3);
  int col = 6;
  if (pb.estimate_p) {
    y.p += d.segment<3>(6);
    col = 9;
  }
  if (pb.model == HandEyeModel::RigidRadius) y.radius += d(col);
  if (pb.model == HandEyeModel::RigidScale) {
    y.sx += d(col);
    y.sz += d(col + 1);
  }
  return y;
}

/// Levenberg-Marquardt least squares on `mask` (a handful of unknowns: dense and exact).
Ext refine(const ExtProblem& pb, const std::vector<char>& mask, Ext x, int max_iterations, int* iterations) {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  double cost = normal(pb, mask, x, &H, &g);
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    ++*iterations;
    Eigen::MatrixXd Hd = H;
    Hd.diagonal() += lambda * H.diagonal().cwiseMax(1e-300);
    const Eigen::VectorXd d = Hd.ldlt().solve(-g);
    if (!d.allFinite()) break;
    const double predicted = -g.dot(d) - 0.5 * d.dot(H * d);
    if (predicted <= 1e-12 * cost) break;
    const Ext y = step(pb, x, d);
    const double cy = normal(pb, mask, y, nullptr, nullptr);
    if (cy <= cost) {
      const bool flat = cost - cy <= 1e-12 * cost;
      x = y;
      cost = normal(pb, mask, x, &H, &g);
      lambda = std::max(lambda * 0.1, 1e-12);
      if (flat) break;
    } else {
      lambda *= 10;
      if (lambda > 1e12) break;
    }
  }
  return x;
}


/// The radius offset can only be told from a translation along y through the variation of
/// dd_i/dR = R / d_i: refuse a radius whose standard deviation is too large, saying why.
void checkRadius(const ExtProblem& pb, const std::vector<char>& mask, double radius, double sigma,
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
      fmt(lo) + " to " + fmt(hi) + " mm, sd " + fmt(sd) + " mm over " + std::to_string(m) +
      " samples), so R_eff (" + fmt(radius) + " mm) has a standard deviation of " +
      (std::isfinite(sigma) ? fmt(sigma) + " mm" : std::string("infinity")) + " > " + fmt(limit) +
      " mm; take sections both near the sphere's equator and far from it, or give sphere.radius");
}

/// Rigid family beyond rigid: start at the rigid robust solution, then least squares and the
/// chi-square gate on this model's whitened residuals until the inlier set is stable.
HandEyeModelSolution solveExtended(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                                   HandEyeModel model, const HandEyeModelOptions& mopt,
                                   const HandEyeSolution& rigid, bool predict_only) {
  const std::size_t n = obs.size();
  if (model == HandEyeModel::RigidRadius)
    for (std::size_t i = 0; i < n; ++i)
      if (!(obs[i].r > 0) || !(obs[i].sphere_radius > 0))
        throw InvalidInput("observation " + std::to_string(i) +
                           ": section radius r or sphere radius not given, needed by rigid+radius");
  const ExtProblem pb = buildExt(obs, rigid.sides, opt, model);
  Ext x;
  SPHERECAL_ASSERT(rigid.transform.isRigid());  // best's solve: the start of every extension
  const Eigen::Isometry3d T_rigid = rigid.transform.isometry();
  x.R = T_rigid.linear();
  x.t = T_rigid.translation();
  x.p = rigid.sphere_center;
  x.radius = n > 0 ? obs[0].sphere_radius : 0;
  std::vector<char> mask(n, 0);
  for (std::size_t i = 0; i < n; ++i) mask[i] = rigid.weights[i] > 0;
  const int need = pb.estimate_p ? 4 : 3;
  int iterations = 0;
  x = refine(pb, mask, x, opt.max_iterations, &iterations);
  std::vector<double> s(n);
  double scale = 1;
  for (int loop = 0; loop < 6; ++loop) {
    for (std::size_t i = 0; i < n; ++i) s[i] = residual(pb, i, x, nullptr).norm();
    scale = std::max(1.0, median(s) / kMedianWhitenedNorm);
    std::vector<char> in(n, 0);
    for (std::size_t i = 0; i < n; ++i) in[i] = s[i] <= opt.outlier_gate * scale;
    if (in == mask) break;
    if (std::count(in.begin(), in.end(), 1) < need)
      throw DegenerateData(toString(model) + ": after the gate, fewer than " + std::to_string(need) +
                           " samples remain");
    mask = in;
    x = refine(pb, mask, x, opt.max_iterations, &iterations);
  }
  for (std::size_t i = 0; i < n; ++i) s[i] = residual(pb, i, x, nullptr).norm();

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
  sol.iterations = iterations;
  sol.robust_scale = scale;
  sol.notes = rigid.notes;
  const int extra = pb.k - extraCount(model);
  const bool check_radius =
      model == HandEyeModel::RigidRadius && std::isfinite(mopt.max_radius_sigma_rel);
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
  const double gate = opt.outlier_gate * scale;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = (x.R * centreOf(pb, i, x) + x.t - targetOf(pb, i, x)).norm();
    sol.residuals.push_back(e);
    sol.weights.push_back(mask[i] ? 1.0 : 0.0);
    sol.thresholds_mm.push_back(s[i] > 0 ? gate * e / s[i] : kNaN);
    sol.reasons.push_back(mask[i] ? std::string()
                                  : "residual " + fmt(e) + " mm > threshold " + fmt(s[i] > 0 ? gate * e / s[i] : 0) +
                                        " mm (whitened " + fmt(s[i], 2) + " > gate " + fmt(gate, 2) +
                                        ", model " + toString(model) + ")");
  }
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  normal(pb, mask, x, &H, &g);
  sol.condition_number = scaledCondition(H);
  const int m = static_cast<int>(std::count(mask.begin(), mask.end(), 1));
  const int dof = 3 * m - pb.k;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(pb.k, pb.k, kNaN);
  if (dof > 0 && (opt.covariance || check_radius)) {
    // As the rigid solve: s^2 (J^T J)^-1, or the residuals' excess as smooth robot error.
    detail::CovarianceInput in;
    for (std::size_t i = 0; i < n; ++i) {
      if (!mask[i]) continue;
      Eigen::MatrixXd J;
      in.r.push_back(residual(pb, i, x, &J));
      in.J.push_back(J);
      in.G.push_back(robotErrorGain(opt.setup, pb.W[i], x.R, obs[i].T_BE.linear()));
      in.T_BE.push_back(obs[i].T_BE);
      in.c.push_back(centreOf(pb, i, x));
      in.W.push_back(pb.W[i]);
      in.r_section.push_back(obs[i].r);
      in.bow.push_back(obs[i].bow_response);
    }
    in.bow_prior = opt.bow_curvature_sd;
    cov = honestCovariance(in);
    Eigen::MatrixXd T = Eigen::MatrixXd::Identity(pb.k, pb.k);
    T.topLeftCorner<3, 3>() = x.R;  // body-frame rotation -> parent-frame axes
    cov = (T * cov * T.transpose()).eval();
    const int kp = pb.estimate_p ? 9 : 6;
    sol.covariance.topLeftCorner(kp, kp) = cov.topLeftCorner(kp, kp);
    sol.covariance_valid = sol.covariance.allFinite();
    const Eigen::VectorXd sd = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    sol.sigma_rotation_deg = Eigen::Vector3d(sd.head<3>() * 180.0 / kPi);
    sol.sigma_translation_mm = Eigen::Vector3d(sd.segment<3>(3));
    if (pb.estimate_p) sol.sigma_sphere_center_mm = Eigen::Vector3d(sd.segment<3>(6));
  }
  if (model == HandEyeModel::RigidRadius) {
    const double sigma = dof > 0 ? std::sqrt(std::max(0.0, cov(extra, extra))) : kNaN;
    if (check_radius) checkRadius(pb, mask, x.radius, sigma, mopt.max_radius_sigma_rel * x.radius);
    out.sphere_radius_effective = x.radius;
    out.sigma_sphere_radius_effective = sigma;
  } else {
    out.scanner_scale = Eigen::Vector2d(x.sx, x.sz);
    if (dof > 0)
      out.sigma_scanner_scale = Eigen::Vector2d(std::sqrt(std::max(0.0, cov(extra, extra))),
                                                std::sqrt(std::max(0.0, cov(extra + 1, extra + 1))));
  }
  return out;
}

}  // namespace

namespace detail {

HandEyeSolution solveWithMethod(const AlignedVector<HandEyeObservation>& obs, HandEyeOptions opt, HandEyeMethod method,
                                bool predict_only) {
  opt.method = method;
  opt.leave_one_out = false;
  if (!predict_only || method != HandEyeMethod::Best) return solveHandEye(obs, opt);
  // solveHandEye's path for method best, with solveBest's predict_only.
  validate(obs, opt);
  HandEyeSolution sol;
  const RobotNoiseEstimate noise = estimateRobotNoise(obs, opt);
  const HandEyeOptions used = withRobotNoise(opt, noise);
  const AlignedVector<HandEyeObservation> scaled = withNoiseModel(obs, noise);
  solveBest(scaled, used, sol, true);
  sol.robot_noise = noise;
  return sol;
}

HandEyeModelSolution solveModel(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                              HandEyeModel model, const HandEyeModelOptions& mopt, const HandEyeSolution* rigid,
                              bool predict_only) {
  if (model == HandEyeModel::Affine && rigid) {
    // solveHandEye's path for method paper, with best's sides: `rigid` was solved on these
    // observations with these options, and solveBest's estimateRobotNoise / withNoiseModel are
    // the identity under options whose noise is already estimated (withRobotNoise), so the
    // sides chooseSides would give here are rigid's, bit for bit.
    HandEyeOptions popt = opt;
    popt.method = HandEyeMethod::Paper;
    popt.leave_one_out = false;
    validate(obs, popt);
    HandEyeModelSolution out;
    out.model = model;
    solvePaper(obs, popt, out.solution, &rigid->sides);
    return out;
  }
  if (model == HandEyeModel::Affine || model == HandEyeModel::Rigid) {
    HandEyeModelSolution out;
    out.model = model;
    out.solution = model == HandEyeModel::Rigid && rigid
                       ? *rigid
                       : solveWithMethod(obs, opt, model == HandEyeModel::Rigid ? HandEyeMethod::Best : HandEyeMethod::Paper,
                                         predict_only);
    return out;
  }
  if (rigid) return solveExtended(obs, opt, model, mopt, *rigid, predict_only);
  return solveExtended(obs, opt, model, mopt, solveWithMethod(obs, opt, HandEyeMethod::Best, predict_only),
                       predict_only);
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
  // sigma_d as sectionToSphereCenter: min(r/d sigma_r, sqrt(2 R sigma_r)), the floor at the
  // equator; the d row and column of the covariance scale by the ratio of dd/dr.
  auto gain = [&](double radius, double d) {
    const double floor = std::sqrt(2.0 * radius * obs.sigma_r);
    if (!(obs.sigma_r > 0)) return d > 0 ? obs.r / d : 0.0;
    return (d > 0 ? std::min(obs.r / d * obs.sigma_r, floor) : floor) / obs.sigma_r;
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
  return detail::solveModel(observations, options, model, model_options, nullptr);
}

}  // namespace spherecal
