// SPDX-License-Identifier: BSD-3-Clause
// Methods `paper-baseline` and `paper`: Liu 2021 eq. (9)-(10) and (11)-(13) on the sphere
// centres. Overview: hand_eye_solver.h.
#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <string>

#include "hand_eye_estimators.h"
#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/registration/paired_point.h"

namespace spherecal::detail {

namespace {

/// Observability and translation uncertainty of the weighted linear solve (per output row).
void linearSolveUncertainty(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& tgt, const ReweightResult& r,
                            HandEyeSolution& sol) {
  const int n = static_cast<int>(src.cols());
  Eigen::MatrixXd X(n, 4);
  X << src.transpose(), Eigen::VectorXd::Ones(n);
  const Eigen::MatrixXd N = X.transpose() * r.weights.asDiagonal() * X;
  sol.condition_number = scaledCondition(N);
  const int used = static_cast<int>((r.weights.array() > 0).count());
  if (used > 4) {
    const Eigen::Matrix4d Ninv = N.ldlt().solve(Eigen::Matrix4d::Identity());
    Eigen::Vector3d st;
    for (int row = 0; row < 3; ++row) {
      double ss = 0;
      for (int i = 0; i < n; ++i) {
        const double e =
            r.matrix.row(row).head<3>().dot(src.col(i)) + r.matrix(row, 3) - tgt(row, i);
        ss += r.weights(i) * e * e;
      }
      // weights sum to n: sum w e^2 / (used - 4) estimates the per-unit-weight variance
      st(row) = std::sqrt(ss / (used - 4) * Ninv(3, 3));
    }
    sol.sigma_translation_mm = st;
  }
}

}  // namespace

void solvePaper(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt, HandEyeMethod method,
                HandEyeSolution& sol, const std::vector<Side>* given_sides, const Eigen::Vector3d* closed_form_p,
                bool predict_only, const Problem* problem) {
  const int n = static_cast<int>(obs.size());
  const bool reweight = method == HandEyeMethod::Paper;
  const std::string name = toString(method);
  const std::vector<char> all(static_cast<std::size_t>(n), 1);
  if (n < 4)
    throw DegenerateData(name + ": " + std::to_string(n) +
                         " usable samples, need at least 4 (affine: 12 unknowns)");
  // Sides: the affine model can absorb a global mirror of y, so automatic sides are chosen
  // with the rigid robust solve whatever the method.
  std::vector<Side> sides;
  bool any_auto = false;
  for (const HandEyeObservation& o : obs) {
    sides.push_back(o.side);
    any_auto |= o.side == kSideAuto;
  }
  if (any_auto) {
    sides = given_sides ? *given_sides : chooseSides(obs, opt).sides;
    sol.notes.push_back("automatic sides chosen with the rigid robust solve (method best)");
  }
  SPHERECAL_ASSERT(!problem || (problem->n == n && problem->extra == Extra::None));
  const Problem built = problem ? Problem() : buildProblem(obs, sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
  const Problem& pb = problem ? *problem : built;
  Eigen::Vector3d p;
  if (opt.sphere_center) {
    p = *opt.sphere_center;
  } else {
    checkObservability(pb, all, true, opt, name + ", sphere centre estimation");
    p = closed_form_p ? *closed_form_p : closedForm(pb, all, std::nullopt).p;
    sol.notes.push_back(
        "sphere centre not given: estimated first with the rigid closed form "
        "(relaxed linear solve projected onto SO(3)), then held fixed");
  }
  Eigen::Matrix3Xd src(3, n), tgt(3, n);
  for (int i = 0; i < n; ++i) {
    src.col(i) = pb.c[static_cast<std::size_t>(i)];
    tgt.col(i) = targetPoint(pb, i, p);
  }
  auto solveWith = [&](const Eigen::VectorXd& prior, ReweightResult* out) {
    try {
      if (reweight) {
        *out = ReweightedEstimator(PairedModel::Affine).estimateReweighted(src, tgt, prior);
      } else {
        out->matrix = AffineEstimator().estimate(src, tgt, prior);
        out->weights = prior;
        out->residuals = pairedResiduals(out->matrix, src, tgt);
      }
    } catch (const DegenerateData& e) {
      throw DegenerateData(name + ": " + e.what());
    }
  };
  ReweightResult r;
  solveWith(Eigen::VectorXd::Ones(n), &r);
  sol.transform = ScannerTransform::affine(Eigen::Affine3d(r.matrix));  // eq. 9-10's 3x4
  sol.sphere_center = p;
  sol.sphere_center_estimated = !opt.sphere_center;
  sol.sides = sides;
  sol.iterations = r.iterations;
  for (int i = 0; i < n; ++i) {
    sol.residuals.push_back(r.residuals(i));
    sol.weights.push_back(r.weights(i));
    if (predict_only) continue;
    sol.thresholds_mm.push_back(reweight ? r.threshold : std::numeric_limits<double>::quiet_NaN());
    sol.reasons.push_back(r.weights(i) > 0
                              ? std::string()
                              : "residual " + formatFixed(r.residuals(i), 3) + " mm >= threshold " +
                                    formatFixed(r.threshold, 3) + " mm (2 x mean, Liu 2021 eq. 12)");
  }
  if (!predict_only) linearSolveUncertainty(src, tgt, r, sol);
}

}  // namespace spherecal::detail
