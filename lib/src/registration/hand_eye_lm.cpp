// SPDX-License-Identifier: BSD-3-Clause
// Levenberg-Marquardt on SE(3) x R^3 with analytic Jacobians, and the robust (Cauchy IRLS
// + chi-square gate) rigid fit built on it. Overview: hand_eye_solver.h.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "hand_eye_solver.h"

namespace spherecal::detail {

namespace {

// Cauchy constant for 95 % efficiency under Gaussian noise.
constexpr double kCauchyC = 2.3849;

double lossValue(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? s2 : k2 * std::log1p(s2 / k2);
}
double lossWeight(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? 1.0 : 1.0 / (1.0 + s2 / k2);
}

/// H += w J^T J for a 3 x 9 J, one triangle mirrored. The same arithmetic, bit for bit, as
/// Eigen's `H.noalias() += w * J.transpose() * J` (its GEMM kernel at depth 3: each entry
/// summed over the 3 rows in order from zero, then scaled by w and added), at a tenth of the
/// cost: the kernel's packing dominated the leave-one-out (bench/README.md, 2026-12-23).
void addWeightedGram(const Eigen::Matrix<double, 3, 9>& J, double w, Mat9& H) {
  for (int j = 0; j < 9; ++j)
    for (int i = 0; i <= j; ++i) {
      double acc = 0.0;
      acc += J(0, i) * J(0, j);
      acc += J(1, i) * J(1, j);
      acc += J(2, i) * J(2, j);
      H(i, j) += w * acc;
      if (i != j) H(j, i) = H(i, j);
    }
}

}  // namespace

Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x,
                                 Eigen::Matrix<double, 3, 9>* J) {
  const std::size_t si = static_cast<std::size_t>(i);
  const Eigen::Matrix3d Rt = x.R.transpose();
  const Eigen::Vector3d u = Rt * (targetPoint(pb, i, x.p) - x.t);
  const Eigen::Matrix3d& W = pb.W[si];
  if (J) {
    J->block<3, 3>(0, 0) = -W * skew(u);
    J->block<3, 3>(0, 3) = W * Rt;
    J->block<3, 3>(0, 6) = -W * Rt * pb.A[si];
  }
  return W * (pb.c[si] - u);
}

double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Mat9* H, Vec9* g) {
  if (H) H->setZero();
  if (g) g->setZero();
  double cost = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    Eigen::Matrix<double, 3, 9> J;
    const Eigen::Vector3d r = whitenedJacobian(pb, i, x, H ? &J : nullptr);
    const double s2 = r.squaredNorm();
    cost += lossValue(loss, s2, k2);
    if (!H) continue;
    const double w = lossWeight(loss, s2, k2);
    addWeightedGram(J, w, *H);
    g->noalias() += w * J.transpose() * r;
  }
  return cost;
}

Rigid applyStep(const Rigid& x, const Vec9& d) {
  Rigid y;
  y.R = x.R * expSO3(d.head<3>());
  y.t = x.t + d.segment<3>(3);
  y.p = x.p + d.tail<3>();
  return y;
}

Rigid refine(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, bool estimate_p,
             Loss loss, double k, int max_iterations, int* iterations) {
  const double k2 = k * k;
  Rigid x = x0;
  Mat9 H;
  Vec9 g;
  double cost = normalEquations(pb, mask, x, loss, k2, &H, &g);
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    if (iterations) ++*iterations;
    Mat9 Hd = H;
    for (int j = 0; j < 9; ++j) Hd(j, j) += lambda * H(j, j);
    Vec9 rhs = -g;
    if (!estimate_p) {
      Hd.block<3, 6>(6, 0).setZero();
      Hd.block<6, 3>(0, 6).setZero();
      Hd.block<3, 3>(6, 6).setIdentity();
      rhs.tail<3>().setZero();
    }
    const Vec9 d = Hd.ldlt().solve(rhs);
    if (!d.allFinite()) break;
    // Predicted decrease of the (IRLS-)quadratic model below 1e-12 of the cost: converged.
    const double predicted = -g.dot(d) - 0.5 * d.dot(H * d);
    if (predicted <= 1e-12 * cost) break;
    const Rigid y = applyStep(x, d);
    Mat9 Hy;
    Vec9 gy;
    const double cy = normalEquations(pb, mask, y, loss, k2, &Hy, &gy);
    const double scale = 1.0 + x.t.norm() + x.p.norm();
    // Converged: the step is at rounding level, or an accepted step gained < 1e-12 of the
    // cost (noisy data), which moves the solution far less than its standard deviation.
    const bool tiny = d.head<3>().norm() < 1e-13 && d.tail<6>().norm() < 1e-13 * scale;
    if (cy <= cost) {
      const bool flat = cost - cy <= 1e-12 * cost;
      x = y;
      H = Hy;
      g = gy;
      cost = cy;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (tiny || (flat && it > 0)) break;
    } else {
      if (tiny) break;
      lambda *= 10;
      if (lambda > 1e12) break;
    }
  }
  return x;
}

std::vector<double> whitenedNorms(const Problem& pb, const Rigid& x) {
  std::vector<double> s(static_cast<std::size_t>(pb.n));
  for (int i = 0; i < pb.n; ++i) s[static_cast<std::size_t>(i)] = whitened(pb, i, x).norm();
  return s;
}

double robustScale(const std::vector<double>& s, const std::vector<char>& mask) {
  std::vector<double> v;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (mask[i]) v.push_back(s[i]);
  // Floor 1: never call a sample an outlier for residuals its stated covariance explains.
  return std::max(1.0, median(v) / kMedianWhitenedNorm);
}

RobustFit robustFit(const Problem& pb, const std::vector<char>& prior, const Rigid* x0,
                    const HandEyeOptions& opt, const std::string& context) {
  const bool estimate_p = !opt.sphere_center.has_value();
  checkObservability(pb, prior, estimate_p, opt, context);
  RobustFit f;
  f.x = x0 ? *x0 : closedForm(pb, prior, opt.sphere_center);
  for (int pass = 0; pass < 2; ++pass) {
    f.scale = robustScale(whitenedNorms(pb, f.x), prior);
    f.x = refine(pb, prior, f.x, estimate_p, Loss::Cauchy, kCauchyC * f.scale, opt.max_iterations,
                 &f.iterations);
  }
  f.s = whitenedNorms(pb, f.x);
  f.scale = robustScale(f.s, prior);
  const double gate = opt.outlier_gate * f.scale;
  f.inlier = prior;
  for (int loop = 0; loop < 6; ++loop) {
    std::vector<char> in(prior.size(), 0);
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = prior[i] && f.s[i] <= gate;
    if (loop > 0 && in == f.inlier) break;
    f.inlier = in;
    const int rejected = countMask(prior) - countMask(in);
    checkObservability(pb, in, estimate_p, opt,
                       context + ", after rejecting " + std::to_string(rejected) + " outliers");
    f.x =
        refine(pb, f.inlier, f.x, estimate_p, Loss::Squared, 0, opt.max_iterations, &f.iterations);
    f.s = whitenedNorms(pb, f.x);
  }
  return f;
}

}  // namespace spherecal::detail
