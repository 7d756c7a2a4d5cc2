// SPDX-License-Identifier: BSD-3-Clause
// The models' leave-one-out folds from their full solutions (`--fast-loo`,
// HandEyeOptions::fast_leave_one_out; the default runs every fold cold): each fold solves the same last
// stage as the cold fold (least squares on the inlier set, or the paper's eq. 11-13 fixed
// point), started from the full solution instead of from scratch, and hands back to the cold
// fold whenever its result would change the gate. Overview: hand_eye_solver.h;
// measured against the cold folds: bench/README.md ("Folds from the full solution").
#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "hand_eye_math.h"
#include "hand_eye_solver.h"
#include "spherecal/registration/paired_point.h"

namespace spherecal::detail {

namespace {

using Mat15 = Eigen::Matrix<double, 15, 15>;
using Vec15 = Eigen::Matrix<double, 15, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Sample i's three rows of closedForm's relaxed system in (vec R, t, p), and of its (t, p)
/// re-solve with R fixed.
Eigen::Matrix<double, 3, 15> relaxedRows(const Problem& pb, std::size_t i) {
  Eigen::Matrix<double, 3, 15> M = Eigen::Matrix<double, 3, 15>::Zero();
  for (int col = 0; col < 3; ++col) M.block<3, 3>(0, 3 * col).diagonal().setConstant(pb.c[i](col));
  M.block<3, 3>(0, 9).setIdentity();
  M.block<3, 3>(0, 12) = -pb.A[i];
  return M;
}
Eigen::Matrix<double, 3, 6> translationRows(const Problem& pb, std::size_t i) {
  Eigen::Matrix<double, 3, 6> N;
  N.block<3, 3>(0, 0).setIdentity();
  N.block<3, 3>(0, 3) = -pb.A[i];
  return N;
}

Eigen::Vector4d homogeneous(const Eigen::Vector3d& c) { return {c.x(), c.y(), c.z(), 1.0}; }

/// X = N^-1 B for a symmetric positive definite 4 x 4 N given by its upper triangle's 10
/// entries (row by row) and B's 12 (row by row), by Cholesky written out: the affine rounds'
/// solve, where Eigen's LLT took most of a round. False when N is not positive definite.
bool choleskySolve4(const double* n10, const double* b12, Eigen::Matrix<double, 4, 3>& X) {
  double a[4][4];
  int at = 0;
  for (int r = 0; r < 4; ++r)
    for (int c = r; c < 4; ++c) a[r][c] = n10[at++];
  double L[4][4] = {};
  for (int j = 0; j < 4; ++j) {
    double d = a[j][j];
    for (int p = 0; p < j; ++p) d -= L[j][p] * L[j][p];
    if (!(d > 0)) return false;
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < 4; ++i) {
      double s = a[j][i];
      for (int p = 0; p < j; ++p) s -= L[i][p] * L[j][p];
      L[i][j] = s / L[j][j];
    }
  }
  for (int c = 0; c < 3; ++c) {
    double y[4];
    for (int i = 0; i < 4; ++i) {
      double s = b12[3 * i + c];
      for (int p = 0; p < i; ++p) s -= L[i][p] * y[p];
      y[i] = s / L[i][i];
    }
    for (int i = 3; i >= 0; --i) {
      double s = y[i];
      for (int p = i + 1; p < 4; ++p) s -= L[p][i] * X(p, c);
      X(i, c) = s / L[i][i];
    }
  }
  return X.allFinite();
}

/// The step of the normal equations (H, g) with a given p pinned (the rigid 9 x 9).
template <class MatT, class VecT>
bool newtonStep(const Problem& pb, MatT& H, VecT& g, VecT& d) {
  if (!pb.estimate_p && pb.pColumns()) {
    H.template block<3, 6>(6, 0).setZero();
    H.template block<6, 3>(0, 6).setZero();
    H.template block<3, 3>(6, 6).setIdentity();
    g.template segment<3>(6).setZero();
  }
  const Eigen::LDLT<MatT> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  d = ldlt.solve(-g);
  return d.allFinite();
}

}  // namespace

FastFolds::FastFolds(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                     const HandEyeModelSolution& full)
    : obs_(obs), opt_(opt), model_(full.model) {
  const HandEyeSolution& sol = full.solution;
  const std::size_t n = obs.size();
  if (sol.sides.size() != n || sol.weights.size() != n || !sol.transform.matrix().allFinite()) return;
  pb_ = buildProblem(obs, sol.sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
  x_.p = sol.sphere_center;
  // Automatic sides: the cold fold chooses them again from three starts (chooseSides), and
  // the affine takes the rigid fold's; a fold kept on the full set's sides cannot stand for
  // that choice, and no real set we hold has automatic sides to measure it on: cold folds.
  for (std::size_t i = 0; i < n; ++i)
    if (obs[i].side == kSideAuto) return;
  if (model_ == HandEyeModel::Affine) {
    if (!opt.sphere_center) {
      G_.setZero();
      h_.setZero();
      N6_.setZero();
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Matrix<double, 3, 15> M = relaxedRows(pb_, i);
        G_.noalias() += M.transpose() * M;
        h_.noalias() += M.transpose() * pb_.b[i];
        const Eigen::Matrix<double, 3, 6> N = translationRows(pb_, i);
        N6_.noalias() += N.transpose() * N;
      }
    }
    ok_ = true;
    return;
  }
  const Eigen::Matrix4d T = sol.transform.matrix();
  Eigen::Matrix3d L = T.topLeftCorner<3, 3>();
  if (model_ == HandEyeModel::RigidScale) {
    if (!full.scanner_scale) return;
    pb_.extra = Extra::Scale;
    x_.sx = (*full.scanner_scale)(0);
    x_.sz = (*full.scanner_scale)(1);
    L.col(0) /= x_.sx;  // R diag(s_x, 1, s_z) -> R
    L.col(2) /= x_.sz;
  } else if (model_ == HandEyeModel::RigidRadius) {
    if (!full.sphere_radius_effective) return;
    pb_.extra = Extra::Radius;
    x_.radius = *full.sphere_radius_effective;
  }
  x_.R = L;
  x_.t = T.topRightCorner<3, 1>();
  inlier_.resize(n);
  for (std::size_t i = 0; i < n; ++i) inlier_[i] = sol.weights[i] > 0;
  // Only where the gate rejected nothing on the full set: where it rejected, the cold fold's
  // Cauchy start can reach another inlier set than the full one without sample k, and a fold
  // kept on the full set read 1.5 % low on the robot-error preset (bench/README.md).
  if (std::count(inlier_.begin(), inlier_.end(), 0) > 0) return;
  if (pb_.extra == Extra::None)
    normalEquations(pb_, inlier_, x_, Loss::Squared, 0, &H9_, &g9_);
  else
    normalEquations(pb_, inlier_, x_, Loss::Squared, 0, &H_, &g_);
  ok_ = pb_.extra == Extra::None ? H9_.allFinite() : H_.allFinite();
}

template <class MatT, class VecT, class JacT>
bool FastFolds::leastSquaresFold(std::size_t k, const MatT& H0, const VecT& g0, Rigid& xk) const {
  // The fold's normal equations at the full solution: the full set's without sample k.
  MatT H = H0;
  VecT g = g0, d;
  if (inlier_[k]) {
    JacT J;
    const Eigen::Vector3d r = whitenedJacobian(pb_, static_cast<int>(k), x_, &J);
    H.noalias() -= J.transpose() * J;
    g.noalias() -= J.transpose() * r;
  }
  if (!newtonStep(pb_, H, g, d)) return false;
  xk = applyStep(pb_, x_, d);
  // Gauss-Newton from there on the fold's normal equations, to the cold fold's convergence
  // (refine's: a predicted decrease below kRefineTolerance of the cost). The models with the
  // radius are curved (d_i = sqrt(R^2 - r_i^2)): one step left 4e-3 of their figure, two 1e-4
  // (bench/README.md). A fold that does not converge in max_iterations steps is left to the cold fold.
  std::vector<char> mask = inlier_;
  mask[k] = 0;
  double last = 0;
  for (int step = 0; step < opt_.max_iterations; ++step) {
    const double cost = normalEquations(pb_, mask, xk, Loss::Squared, 0, &H, &g);
    // refine's other rule for the extended models: a step that gained less than the tolerance
    // of the cost (rounding level: the predicted decrease alone need not get there). A step
    // that raised the cost is no convergence (undamped Gauss-Newton overshot on the curved
    // radius model: taken as converged it moved a figure by 1 %): the cold fold, whose
    // Levenberg-Marquardt damps it.
    if (step > 0 && cost > last) return false;
    if (step > 0 && last - cost <= kRefineTolerance * last) return true;
    last = cost;
    if (!newtonStep(pb_, H, g, d)) return false;
    const double predicted = -g.dot(d) - 0.5 * d.dot(H * d);
    xk = applyStep(pb_, xk, d);
    if (predicted <= kRefineTolerance * cost) return true;
  }
  return false;
}

bool FastFolds::sameGate(std::size_t k, const Rigid& xk) const {
  // The gate the cold fold applies, at the fold's least-squares solution: the scale re-read
  // from the fold's samples, the same threshold rule (robustFit, extendedFit).
  const std::size_t n = obs_.size();
  std::vector<double> s(n);
  std::vector<char> fold(n, 1);
  fold[k] = 0;
  for (std::size_t i = 0; i < n; ++i) s[i] = whitened(pb_, static_cast<int>(i), xk).norm();
  const double gate = opt_.outlier_gate * robustScale(s, fold);
  for (std::size_t i = 0; i < n; ++i)
    if (i != k && (s[i] <= gate) != static_cast<bool>(inlier_[i])) return false;
  return true;
}

double FastFolds::affineFold(std::size_t k) const {
  const std::size_t n = obs_.size();
  // The fold's sphere centre: closedForm on the others (its two linear least squares by
  // their normal equations, downdated by sample k).
  Eigen::Vector3d p = x_.p;
  if (!opt_.sphere_center) {
    const Eigen::Matrix<double, 3, 15> Mk = relaxedRows(pb_, k);
    const Mat15 G = G_ - Mk.transpose() * Mk;
    const Vec15 h = h_ - Mk.transpose() * pb_.b[k];
    const Eigen::LDLT<Mat15> relaxed(G);
    if (relaxed.info() != Eigen::Success || !relaxed.isPositive()) return kNaN;
    const Vec15 v = relaxed.solve(h);
    const Eigen::Matrix3d R = nearestRotation(Eigen::Map<const Eigen::Matrix3d>(v.data()));
    const Eigen::Matrix<double, 3, 6> Nk = translationRows(pb_, k);
    const Mat6 N = N6_ - Nk.transpose() * Nk;
    Vec6 rhs = Vec6::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      if (i == k) continue;
      const Eigen::Vector3d e = pb_.b[i] - R * pb_.c[i];
      rhs.head<3>() += e;
      rhs.tail<3>().noalias() -= pb_.A[i].transpose() * e;
    }
    const Eigen::LDLT<Mat6> tp(N);
    if (tp.info() != Eigen::Success || !tp.isPositive()) return kNaN;
    p = tp.solve(rhs).tail<3>();
    if (!p.allFinite()) return kNaN;
  }
  // Liu 2021 eq. 10-13 on the others as estimateReweighted runs them (uniform start, its
  // rule, tolerance and cap), each round's affine from its 4 x 4 normal equations. Not from the
  // full solution's weights: eq. 11-13 can have more than one fixed point, and a start from
  // the full weights reached another one in some folds (the test
  // FoldsFromTheFullSolutionStandForTheColdOnes).
  // Per sample the 10 distinct products of x_i = (c_i, 1) and the 12 of x_i q_i^T: a round's
  // normal equations are then 22 multiply-adds per sample.
  std::vector<std::array<double, 22>> prod(n);
  AlignedVector<Eigen::Vector3d> q(n);
  double qmax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    q[i] = targetPoint(pb_, static_cast<int>(i), p);
    const Eigen::Vector4d xi = homogeneous(pb_.c[i]);
    int at = 0;
    for (int r = 0; r < 4; ++r)
      for (int c = r; c < 4; ++c) prod[i][static_cast<std::size_t>(at++)] = xi(r) * xi(c);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 3; ++c) prod[i][static_cast<std::size_t>(at++)] = xi(r) * q[i](c);
    qmax = std::max(qmax, q[i].cwiseAbs().maxCoeff());
  }
  const double floor = 1e-12 * (1.0 + qmax);  // estimateReweighted's rounding floor
  const ReweightOptions ro;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(n)), e(w.size()), next;
  w(static_cast<Eigen::Index>(k)) = 0;
  const Eigen::VectorXd prior = w;
  Eigen::Matrix<double, 3, 4> M;
  // eq. 10 for weights v into M and its residuals into e; false when singular.
  auto solve = [&](const Eigen::VectorXd& v) {
    std::array<double, 22> sum{};
    for (std::size_t i = 0; i < n; ++i) {
      const double vi = v(static_cast<Eigen::Index>(i));
      if (vi > 0)
        for (std::size_t j = 0; j < 22; ++j) sum[j] += vi * prod[i][j];
    }
    // Where estimateAffineWeighted refuses the weighted source points as coplanar, so does
    // this round (the cold fold keeps its previous solution, or has no figure).
    const double sw = sum[9];  // N(3, 3): the weights' sum
    if (!(sw > 0)) return false;
    const Eigen::Vector3d mean = Eigen::Vector3d(sum[3], sum[6], sum[8]) / sw;
    Eigen::Matrix3d C;
    C << sum[0], sum[1], sum[2], sum[1], sum[4], sum[5], sum[2], sum[5], sum[7];
    if (!affineSourceThick(C - sw * mean * mean.transpose())) return false;
    Eigen::Matrix<double, 4, 3> X;
    if (!choleskySolve4(sum.data(), sum.data() + 10, X)) return false;
    M = X.transpose();
    for (std::size_t i = 0; i < n; ++i)
      e(static_cast<Eigen::Index>(i)) = (M.leftCols<3>() * pb_.c[i] + M.col(3) - q[i]).norm();
    return true;
  };
  if (!solve(w)) return kNaN;
  for (int it = 0; it < ro.max_iterations; ++it) {
    next = paperReweight(e, prior, floor, nullptr);
    if ((next.array() > 0).count() < 4) break;  // estimateReweighted keeps the previous solution
    const double change = (next - w).cwiseAbs().maxCoeff();
    if (it > 0 && change <= ro.tolerance) break;
    if (!solve(next)) break;
    w.swap(next);
    if (change <= ro.tolerance) break;
  }
  const double err = (M * homogeneous(pb_.c[k]) - q[k]).norm();
  return std::isfinite(err) ? err : kNaN;
}

bool FastFolds::observableWithout(std::size_t k) const {
  std::vector<char> fold(obs_.size(), 1);
  fold[k] = 0;
  try {
    checkObservability(pb_, fold, !opt_.sphere_center, opt_, "");
  } catch (const DegenerateData&) {
    return false;
  }
  return true;
}

double FastFolds::error(std::size_t k) const {
  if (!ok_) return kNaN;
  if (model_ == HandEyeModel::Affine) return affineFold(k);
  // Too few inliers left for the cold fold's observability test to be sure: the cold fold.
  int left = 0;
  for (std::size_t i = 0; i < inlier_.size(); ++i) left += i != k && inlier_[i];
  if (left < minHandEyeObservations(pb_.estimate_p) + pb_.extraCount()) return kNaN;
  Rigid xk;
  const bool solved = pb_.extra == Extra::None ? leastSquaresFold<Mat9, Vec9, Jac9>(k, H9_, g9_, xk)
                                               : leastSquaresFold<MatSmall, VecSmall, JacSmall>(k, H_, g_, xk);
  if (!solved || !sameGate(k, xk)) return kNaN;
  const double err = residualMm(pb_, static_cast<int>(k), xk);
  return std::isfinite(err) ? err : kNaN;
}

}  // namespace spherecal::detail
