// SPDX-License-Identifier: BSD-3-Clause
// Nuisance parameters of the solve estimated from the dataset: the robot's position
// noise and the circle fits' covariance scale as variance components, and the plausibility
// test of a finished solution.
//
// Noise model: cov(e_i) = kappa^2 C_i + sigma_r^2 I in the scanner frame, C_i from the circle
// fit (Liu 2021 eq. 3 propagated), sigma_r the robot. Liu 2021 takes the robot as
// exact, and a fixed sigma_r from the user (such as 0.05 mm) is a guess about the cell. A robot
// whose real error is 0.2-0.4 mm then makes the whitening trust the scanner-side y of each
// sample far too much, and weights the wrong samples down; and real arcs' residuals correlate
// along the arc, so the fits' white-noise C_i read low. Both components are estimated by
// iterated maximum likelihood with a REML-style dof correction: at the estimate the whitened
// sum of the inliers is its expectation 3 m - k (the hat matrix of the linearised whitened
// problem has trace k).
#include <boost/math/distributions/chi_squared.hpp>
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "hand_eye_solver.h"
#include "spherecal/error.h"

namespace spherecal {

namespace {

/// Whitening floor, mm: sigma_r below this is whitened as this (C_i alone may be near
/// singular for a perfect simulated arc); far below any profile noise (>= 0.005 mm).
constexpr double kSigmaFloor = 1e-3;

/// The variance components at fixed residuals: S_i = sum_k s_k M_ik (k: the circle fits' C_i,
/// the robot's position I, its orientation Z_i = |l_i|^2 I - l_i l_i^T). Iterated
/// maximum-likelihood fixed point (each component multiplied by the ratio of its quadratic
/// form to its expectation; Foerstner's / Koch's iteration), with the REML-style correction
/// c = dof / 3m for the k unknowns. `active[k]` false keeps s_k as given. All stay >= 0; a
/// component the data do not need shrinks toward 0.
void solveVarianceComponents(const AlignedVector<Eigen::Vector3d>& u,
                             const std::vector<AlignedVector<Eigen::Matrix3d>>& M, int dof,
                             const std::vector<char>& active, std::vector<double>& s) {
  const double c = static_cast<double>(dof) / (3.0 * static_cast<double>(u.size()));
  const std::size_t K = M.size();
  for (int it = 0; it < 500; ++it) {
    std::vector<double> q(K, 0.0), t(K, 0.0);
    for (std::size_t i = 0; i < u.size(); ++i) {
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      for (std::size_t k = 0; k < K; ++k) S += s[k] * M[k][i];
      const Eigen::Matrix3d Si = S.inverse();
      const Eigen::Vector3d w = Si * u[i];
      for (std::size_t k = 0; k < K; ++k) {
        q[k] += w.dot(M[k][i] * w);
        t[k] += (Si * M[k][i]).trace();
      }
    }
    bool settled = true;
    for (std::size_t k = 0; k < K; ++k) {
      if (!active[k]) continue;
      const double next = std::max(s[k] * q[k] / (c * t[k]), 1e-12);
      settled = settled && std::abs(next - s[k]) <= 1e-6 * s[k];
      s[k] = next;
    }
    if (settled) break;
  }
}

/// Z = |l|^2 I - l l^T: the covariance of w x l for a unit isotropic rotation error w.
Eigen::Matrix3d leverCovariance(const Eigen::Vector3d& l) {
  return l.squaredNorm() * Eigen::Matrix3d::Identity() - l * l.transpose();
}

/// Correlation of the position and orientation components' estimates from the Fisher
/// information F_ab = 1/2 sum_i tr(S_i^-1 M_a S_i^-1 M_b) over the three components.
double componentCorrelation(const std::vector<AlignedVector<Eigen::Matrix3d>>& M, const std::vector<double>& s) {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < M[0].size(); ++i) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (std::size_t k = 0; k < 3; ++k) S += s[k] * M[k][i];
    const Eigen::Matrix3d Si = S.inverse();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        F(a, b) += 0.5 * (Si * M[static_cast<std::size_t>(a)][i] * Si * M[static_cast<std::size_t>(b)][i]).trace();
  }
  const Eigen::Matrix3d Cov = F.completeOrthogonalDecomposition().pseudoInverse();
  const double d = Cov(1, 1) * Cov(2, 2);
  return d > 0 ? Cov(1, 2) / std::sqrt(d) : 1.0;
}

/// The residual of observation i under a solution, in the scanner frame (formats.md's e_i
/// with the calibration's rotation undone), with the side the solution chose.
Eigen::Vector3d scannerResidual(Setup setup, const HandEyeSolution& sol, const HandEyeObservation& o, Side side) {
  const Eigen::Vector3d c = centerWithSide(o, side);
  const Eigen::Vector3d mc = sol.transform.apply(c);
  const Eigen::Vector3d e = setup == Setup::EyeToHand ? Eigen::Vector3d(mc - o.T_BE * sol.sphere_center)
                                                      : Eigen::Vector3d(mc - o.T_BE.inverse() * sol.sphere_center);
  return sol.transform.rigidPart().linear().transpose() * e;
}

/// Lever arms at a solution: the sphere centre minus the flange origin, scanner frame
/// (eye-to-hand: the flange origin is t_i in the base; eye-in-hand: the flange frame's
/// origin), stored in the side +1 convention of HandEyeObservation::covariance.
AlignedVector<Eigen::Vector3d> leverArms(const AlignedVector<HandEyeObservation>& obs, const detail::SideChoice& sc,
                                         Setup setup) {
  const detail::RobustFit& f = sc.fit;
  AlignedVector<Eigen::Vector3d> levers(obs.size());
  for (std::size_t si = 0; si < obs.size(); ++si) {
    const Eigen::Vector3d flange = setup == Setup::EyeToHand
                                       ? Eigen::Vector3d(f.x.R.transpose() * (obs[si].T_BE.translation() - f.x.t))
                                       : Eigen::Vector3d(-f.x.R.transpose() * f.x.t);
    Eigen::Vector3d l = sc.pb.c[si] - flange;
    if (sc.sides[si] == Side::Minus) l.y() = -l.y();
    levers[si] = l;
  }
  return levers;
}

/// The inliers' unwhitened residuals u_i and the three components' matrices M_k,i (the fits'
/// C_i, the robot's I, the orientation's lever term) for solveVarianceComponents.
void varianceTerms(const AlignedVector<HandEyeObservation>& obs, const detail::SideChoice& sc,
                   const AlignedVector<Eigen::Vector3d>& levers, AlignedVector<Eigen::Vector3d>& u,
                   std::vector<AlignedVector<Eigen::Matrix3d>>& M) {
  const detail::Problem& pb = sc.pb;
  const detail::RobustFit& f = sc.fit;
  for (int i = 0; i < pb.n; ++i) {
    const std::size_t si = static_cast<std::size_t>(i);
    if (!f.inlier[si]) continue;
    u.push_back(pb.c[si] - f.x.R.transpose() * (detail::targetPoint(pb, i, f.x.p) - f.x.t));
    M[0].push_back(covarianceWithSide(obs[si], sc.sides[si]));
    M[1].push_back(Eigen::Matrix3d::Identity());
    HandEyeObservation lo;
    lo.covariance = leverCovariance(levers[si]);
    M[2].push_back(covarianceWithSide(lo, sc.sides[si]));
  }
}

}  // namespace

RobotNoiseEstimate estimateRobotNoise(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& options) {
  detail::validate(obs, options);
  return detail::estimateNoise(obs, options);
}

namespace detail {

RobotNoiseEstimate estimateNoise(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& options) {
  RobotNoiseEstimate est;
  est.prior_mm = options.robot_sigma;
  est.sigma_mm = options.robot_sigma;
  if (!options.estimate_robot_sigma) return est;
  est.estimated = true;
  // Each round's rigid start reads the setup, the sphere centre, robot_sigma, the gate and the
  // iterations (rigidStart): the caller's, but robot_sigma, which is the round's.
  HandEyeOptions o = options;
  const int n = static_cast<int>(obs.size());
  const int k = options.sphere_center ? 6 : 9;
  double sigma = std::max(options.robot_sigma, kSigmaFloor), kappa = 1, rot2 = 0;  // rot2: rad^2
  bool rot_on = false;
  AlignedVector<Eigen::Vector3d> levers(static_cast<std::size_t>(n), Eigen::Vector3d::Zero());
  for (int it = 1; it <= 12; ++it) {
    o.robot_sigma = std::max(sigma, kSigmaFloor);
    const AlignedVector<HandEyeObservation> scaled =
        withRotationNoise(withProfileScale(obs, kappa), levers, rot_on ? rot2 : 0.0);
    const SideChoice sc = rigidStart(scaled, o);
    levers = leverArms(obs, sc, o.setup);
    AlignedVector<Eigen::Vector3d> u;
    std::vector<AlignedVector<Eigen::Matrix3d>> M(3);
    varianceTerms(obs, sc, levers, u, M);
    const int dof = 3 * static_cast<int>(u.size()) - k;
    // No redundancy, or a gate so tight that a minority is left (a variance read off the
    // smallest residuals only would shrink, tighten the gate and shrink again): keep the
    // value of the last round that kept a majority, the prior in the first.
    if (dof <= 0 || 2 * static_cast<int>(u.size()) < n) {
      if (it == 1) {
        est.estimated = false;
        est.sigma_mm = options.robot_sigma;
        return est;
      }
      break;
    }
    if (it == 1 && options.estimate_robot_rotation) {
      // Orientation noise only where the pose set separates it from position noise: the two
      // components' estimates correlate at most 0.9 (Fisher information at equal shares),
      // i.e. at least 19 % of the information on the orientation component is its own.
      double l2 = 0;
      for (const Eigen::Matrix3d& Z : M[2]) l2 += 0.5 * Z.trace() / static_cast<double>(M[2].size());
      if (l2 > 0) {
        const std::vector<double> start = {kappa * kappa, sigma * sigma, sigma * sigma / l2};
        rot_on = std::abs(componentCorrelation(M, start)) <= 0.9;
        if (rot_on) rot2 = 0.5 * sigma * sigma / l2;
      }
    }
    est.iterations = it;
    est.samples = static_cast<int>(u.size());
    est.dof = dof;
    std::vector<double> comp = {std::max(kappa * kappa, options.estimate_profile_scale ? 1e-6 : 0.0),
                                std::max(sigma * sigma, kSigmaFloor * kSigmaFloor), rot_on ? rot2 : 0.0};
    solveVarianceComponents(u, M, dof, {options.estimate_profile_scale ? char(1) : char(0), 1, rot_on ? char(1) : char(0)}, comp);
    const double next = std::sqrt(comp[1]), next_kappa = std::sqrt(comp[0]), next_rot = comp[2];
    const bool settled = std::abs(next - sigma) <= 0.005 * std::max(next, sigma) + 1e-6 &&
                         std::abs(next_kappa - kappa) <= 0.005 * std::max(next_kappa, kappa) &&
                         std::abs(std::sqrt(next_rot) - std::sqrt(rot2)) <= 0.005 * std::sqrt(std::max(next_rot, rot2)) + 1e-9;
    sigma = next;
    kappa = next_kappa;
    if (rot_on) rot2 = next_rot;
    if (settled) break;
  }
  est.at_zero = sigma < kSigmaFloor;
  est.sigma_mm = est.at_zero ? 0.0 : sigma;
  est.profile_scale = kappa;
  est.rotation_observable = rot_on;
  if (rot_on && rot2 > 1e-12) {
    est.rotation_sigma_deg = std::sqrt(rot2) * 180.0 / kPi;
    est.lever_mm = levers;
  }
  return est;
}

AlignedVector<HandEyeObservation> withProfileScale(const AlignedVector<HandEyeObservation>& obs, double scale) {
  AlignedVector<HandEyeObservation> out = obs;
  if (scale != 1)
    for (HandEyeObservation& o : out) o.covariance *= scale * scale;
  return out;
}

AlignedVector<HandEyeObservation> withRotationNoise(const AlignedVector<HandEyeObservation>& obs,
                                                    const AlignedVector<Eigen::Vector3d>& levers, double rot2) {
  AlignedVector<HandEyeObservation> out = obs;
  if (rot2 > 0 && levers.size() == obs.size())
    for (std::size_t i = 0; i < out.size(); ++i) out[i].covariance += rot2 * leverCovariance(levers[i]);
  return out;
}

AlignedVector<HandEyeObservation> withNoiseModel(const AlignedVector<HandEyeObservation>& obs,
                                                 const RobotNoiseEstimate& noise) {
  const double r = noise.rotation_sigma_deg * kPi / 180.0;
  return withRotationNoise(withProfileScale(obs, noise.profile_scale), noise.lever_mm, r * r);
}

HandEyeOptions withRobotNoise(const HandEyeOptions& opt, const RobotNoiseEstimate& noise) {
  HandEyeOptions o = opt;
  o.robot_sigma = std::max(noise.sigma_mm, kSigmaFloor);
  o.estimate_robot_sigma = false;
  return o;
}

}  // namespace detail

PlausibilityTest testPlausibility(const AlignedVector<HandEyeObservation>& obs, const HandEyeSolution& sol,
                                  Setup setup, double max_robot_sigma, int unknowns) {
  PlausibilityTest t;
  t.bound_mm = max_robot_sigma;
  t.total = static_cast<int>(obs.size());
  // A sample agrees with the solution when its own statistic (3 dof) is within the 99.9 %
  // quantile; that count does not depend on the solve's gate (--gate).
  const double one_limit = boost::math::quantile(boost::math::chi_squared(3), 0.999);
  int agree = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const Side side = i < sol.sides.size() ? sol.sides[i] : obs[i].side;
    const Eigen::Vector3d e = scannerResidual(setup, sol, obs[i], side);
    const Eigen::Matrix3d S = detail::withRobotTerm(covarianceWithSide(obs[i], side), max_robot_sigma);
    const double q = e.dot(S.ldlt().solve(e));
    if (q <= one_limit) ++agree;
    if (i >= sol.weights.size() || !(sol.weights[i] > 0)) continue;
    t.chi2 += q;
    ++t.used;
  }
  t.dof = 3 * t.used - unknowns;
  if (2 * agree < t.total) {
    t.plausible = false;
    t.reason = "only " + std::to_string(agree) + " of " + std::to_string(t.total) +
               " samples agree with the solution within the largest plausible robot error (" + formatFixed(max_robot_sigma, 3) +
               " mm per axis; a consistent dataset has a majority that agrees)";
  }
  if (t.dof > 0) {
    t.limit = boost::math::quantile(boost::math::chi_squared(t.dof), 0.999);
    if (t.chi2 > t.limit) {
      t.plausible = false;
      if (!t.reason.empty()) t.reason += "; ";
      t.reason += "the residuals need more than the largest plausible robot error (" + formatFixed(max_robot_sigma, 3) +
                  " mm per axis): chi-square " + formatFixed(t.chi2, 1) + " > " + formatFixed(t.limit, 1) +
                  " (99.9 % quantile, " + std::to_string(t.dof) + " degrees of freedom)";
    }
  }
  return t;
}

}  // namespace spherecal
