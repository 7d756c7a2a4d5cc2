// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/registration/observation.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace spherecal {

HandEyeObservation makeObservation(const CircleFit& fit, const SectionCenter& section, double sphere_radius,
                                   const Eigen::Isometry3d& T_BE, Side side) {
  HandEyeObservation obs;
  obs.T_BE = T_BE;
  obs.side = side;
  obs.x = section.center.x();
  obs.z = section.center.z();
  obs.d = section.d;
  obs.covariance = section.covariance;
  obs.r = fit.circle.r;  // for rigid+radius: d = sqrt(R_eff^2 - r^2)
  obs.sigma_r = std::sqrt(std::max(fit.covariance(2, 2), 0.0));
  obs.sphere_radius = sphere_radius;
  return obs;
}

HandEyeObservation makeCentreObservation(const Eigen::Vector3d& centre, const Eigen::Matrix3d& covariance,
                                         const Eigen::Isometry3d& T_BE) {
  HandEyeObservation obs;
  obs.T_BE = T_BE;
  // The solver keeps d = |y| >= 0 and applies the side; a centre below the plane y = 0 is
  // side Minus with its covariance's y row and column flipped (covarianceWithSide undoes it).
  obs.side = centre.y() < 0 ? Side::Minus : Side::Plus;
  obs.x = centre.x();
  obs.d = std::abs(centre.y());
  obs.z = centre.z();
  obs.covariance = covariance;
  obs.covariance = covarianceWithSide(obs, obs.side);
  obs.r = obs.sigma_r = obs.sphere_radius = 0;
  obs.bow_response = Eigen::Vector3d::Zero();
  return obs;
}

Eigen::Vector3d bowResponse(const Circle& circle, const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3) return Eigen::Vector3d::Zero();
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  const Eigen::Vector2d c(circle.x, circle.z);
  for (const Eigen::Vector2d& p : points) {
    const Eigen::Vector2d d = p - c;
    const double len = d.norm();
    if (!(len > 0)) continue;
    const Eigen::Vector3d n(d.x() / len, d.y() / len, 1.0);
    A += n * n.transpose();
    b += n * (p.x() * p.x());
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  const Eigen::Vector3d f = ldlt.solve(b);
  return f.allFinite() ? f : Eigen::Vector3d::Zero();
}

std::string observationDefect(const HandEyeObservation& obs) {
  const Eigen::Matrix3d& c = obs.covariance;
  const bool finite = std::isfinite(obs.x) && std::isfinite(obs.z) && std::isfinite(obs.d) && c.allFinite();
  const double scale = finite ? 1e-9 * (1.0 + c.norm()) : 0.0;
  if (!finite || (c - c.transpose()).norm() > scale ||
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c, Eigen::EigenvaluesOnly).eigenvalues()(0) < -scale)
    return "degenerate fit: the centre's covariance is not finite and positive semi-definite";
  return {};
}

Eigen::Vector3d centerWithSide(const HandEyeObservation& obs, Side side) {
  return {obs.x, sign(side) * obs.d, obs.z};
}

Eigen::Matrix3d covarianceWithSide(const HandEyeObservation& obs, Side side) {
  if (sign(side) > 0) return obs.covariance;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, 1).asDiagonal();
  return flip * obs.covariance * flip;
}

Eigen::Vector3d residualVectorScanner(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                                      const Eigen::Vector3d& p, const Eigen::Isometry3d& T_BE,
                                      const Eigen::Vector3d& c) {
  const Eigen::Vector3d in_parent = transform.apply(c);
  if (setup == Setup::EyeToHand) return rotation.transpose() * (in_parent - T_BE * p);
  return (T_BE.linear() * rotation).transpose() * (T_BE * in_parent - p);
}

ObservationEvaluation evaluateObservation(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                                          const Eigen::Vector3d& p, const HandEyeObservation& obs) {
  ObservationEvaluation e;
  HandEyeObservation o = obs;
  if (obs.side == kSideAuto) {
    // The side that gives the smaller residual, for a sample the solver did not decide.
    o.side = Side::Plus;
    const double plus = handEyeResidual(setup, transform, p, o);
    o.side = Side::Minus;
    const double minus = handEyeResidual(setup, transform, p, o);
    o.side = plus <= minus ? Side::Plus : Side::Minus;
  }
  e.side = o.side;
  e.center_scanner = centerWithSide(o, e.side);
  e.residual = handEyeResidual(setup, transform, p, o);
  e.residual_vector = residualVectorScanner(setup, transform, rotation, p, o.T_BE, e.center_scanner);
  return e;
}

}  // namespace spherecal
