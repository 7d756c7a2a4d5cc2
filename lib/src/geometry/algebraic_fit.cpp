// SPDX-License-Identifier: BSD-3-Clause
// The algebraic circle fits (Kasa, Liu 2021 eq. 4; Taubin; Hyper) on centred, scaled moments.
#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "circle_fit_internal.h"
#include "spherecal/error.h"

namespace spherecal {
namespace {

/// Hyper (Al-Sharadqah & Chernov 2009) on centred, scaled moments without an eigen-solver:
/// the smallest non-negative root eta of P(eta) = det(M - eta N) by Newton's method from
/// eta = 0, then the null vector of M - eta N. With N = Hyper's constraint matrix (below),
/// expanding the determinant along its last row gives
///   P(eta) = F(eta) D(eta) - Mzu^2 (Mvv - eta) - Mzv^2 (Muu - eta) + 2 Mzu Mzv Muv,
///   F = Mzz - Mz^2 - 4 Mz eta - 4 eta^2,  D = (Muu - eta)(Mvv - eta) - Muv^2,
/// and the null vector with A = 1: (Muu - eta) B + Muv C = -Mzu, Muv B + (Mvv - eta) C =
/// -Mzv, D = 2 eta - Mz. P(0) = det M >= 0, and the root sought is the first one above 0:
/// eta is of order (noise / scale)^2, the other roots of order min(Muu, Mvv) or more.
/// false (the caller falls back to the eigen-solver) when Newton does not settle on a root
/// in [0, min(Muu, Mvv) / 2), i.e. when that separation is not evident.
bool hyperByNewton(double Muu, double Mvv, double Muv, double Mzu, double Mzv, double Mzz,
                   Eigen::Vector4d& a) {
  const double Mz = Muu + Mvv;
  const double F0 = Mzz - Mz * Mz;
  const double cross = 2 * Mzu * Mzv * Muv;
  const double limit = 0.5 * std::min(Muu, Mvv);
  double eta = 0;
  bool settled = false;
  for (int it = 0; it < 30 && !settled; ++it) {
    const double F = F0 - 4 * eta * (Mz + eta), dF = -4 * Mz - 8 * eta;
    const double D = (Muu - eta) * (Mvv - eta) - Muv * Muv, dD = 2 * eta - Mz;
    const double P = F * D - Mzu * Mzu * (Mvv - eta) - Mzv * Mzv * (Muu - eta) + cross;
    const double dP = dF * D + F * dD + Mzu * Mzu + Mzv * Mzv;
    if (P == 0) {
      settled = true;
      break;
    }
    if (!(dP < 0)) return false;  // P must fall towards its first root
    const double step = -P / dP;
    eta += step;
    if (!(eta >= 0) || !(eta < limit)) return false;
    // The moments are O(1), so P is known to ~1e-17 absolute and so is the root: an
    // error of 1e-15 in eta moves the circle by ~1e-15 relative.
    settled = std::abs(step) <= 1e-15 + 1e-12 * eta;
  }
  if (!settled) return false;
  const double a11 = Muu - eta, a22 = Mvv - eta, det = a11 * a22 - Muv * Muv;
  if (!(std::abs(det) > 1e-14)) return false;
  a << 1.0, (-Mzu * a22 + Muv * Mzv) / det, (-Mzv * a11 + Muv * Mzu) / det, 2 * eta - Mz;
  return a.allFinite();
}

/// sum w, sum w dx, sum w dz, sum w (dx^2 + dz^2) with d = p - (x0, z0), w = 1 when
/// weights is null; returns the number of positive weights.
SPHERECAL_CLONES std::size_t weightedSums(const double* q, const double* weights,
                                          std::size_t n, double x0, double z0, double* out) {
  double sw = 0, mx = 0, mz = 0, sq = 0;
  std::size_t positive = 0;
  if (weights) {
#pragma omp simd reduction(+ : sw, mx, mz, sq, positive)
    for (std::size_t i = 0; i < n; ++i) {
      const double w = weights[i];
      const double dx = q[2 * i] - x0, dz = q[2 * i + 1] - z0;
      positive += w > 0 ? 1 : 0;
      sw += w;
      mx += w * dx;
      mz += w * dz;
      sq += w * (dx * dx + dz * dz);
    }
  } else {
#pragma omp simd reduction(+ : mx, mz, sq)
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = q[2 * i] - x0, dz = q[2 * i + 1] - z0;
      mx += dx;
      mz += dz;
      sq += dx * dx + dz * dz;
    }
    sw = static_cast<double>(n);
    positive = n;
  }
  out[0] = sw, out[1] = mx, out[2] = mz, out[3] = sq;
  return positive;
}

/// The weighted means of u^2, v^2, uv, zu, zv, zz (z = u^2 + v^2) for the normalized
/// u = (x - mx) is, v = (z - mz) is, into m.
SPHERECAL_CLONES void centredMoments(const double* q, const double* weights, std::size_t n,
                                     double mx, double mz, double is, double* m) {
  double Muu = 0, Mvv = 0, Muv = 0, Mzu = 0, Mzv = 0, Mzz = 0, sw = 0;
#pragma omp simd reduction(+ : Muu, Mvv, Muv, Mzu, Mzv, Mzz, sw)
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    const double u = (q[2 * i] - mx) * is, v = (q[2 * i + 1] - mz) * is;
    const double uu = u * u, vv = v * v, z = uu + vv;
    const double wz = w * z;
    Muu += w * uu;
    Mvv += w * vv;
    Muv += w * u * v;
    Mzu += wz * u;
    Mzv += wz * v;
    Mzz += wz * z;
    sw += w;
  }
  const double isw = 1.0 / sw;
  m[0] = Muu * isw, m[1] = Mvv * isw, m[2] = Muv * isw, m[3] = Mzu * isw, m[4] = Mzv * isw,
  m[5] = Mzz * isw;
}

}  // namespace

namespace circle_detail {

/// The algebraic fits on n points with optional weights (nullptr: all 1); weights are
/// assumed valid (finite, >= 0). Two passes: weighted centroid and scale, then the moments.
Circle algebraicFit(const Eigen::Vector2d* p, std::size_t n, AlgebraicFit method,
                    const double* weights) {
  // Weighted centroid and scale: the moments below are then O(1), which keeps the 4x4
  // problems well conditioned for any units and offsets. The scale only normalizes, so it
  // may come from the same pass (shifted by the first point against cancellation).
  const double x0 = p[0].x(), z0 = p[0].y();
  double first[4];  // sum w, sum w dx, sum w dz, sum w (dx^2 + dz^2)
  const std::size_t positive = weightedSums(p->data(), weights, n, x0, z0, first);
  if (positive < 3)
    throw DegenerateData("circle fit: " + std::to_string(positive) +
                         " points with weight > 0, need at least 3");
  const double sw = first[0];
  double mx = first[1] / sw, mz = first[2] / sw;
  const double s2 = first[3] / sw - (mx * mx + mz * mz);
  const double spread2 = first[3] / sw;
  if (!(s2 > 1e-24 * spread2) || !(s2 > 0)) throwCollinear(n);
  mx += x0;
  mz += z0;
  const double is = 1.0 / std::sqrt(s2);
  // Moments of Z = (u^2 + v^2, u, v, 1) on the normalized data; Mu = Mv = 0.
  double m[6];
  centredMoments(p->data(), weights, n, mx, mz, is, m);
  double Muu = m[0], Mvv = m[1], Muv = m[2], Mzu = m[3], Mzv = m[4], Mzz = m[5];
  const double Mz = Muu + Mvv;  // 1 up to the rounding of the one-pass scale

  Eigen::Vector4d a;  // A (u^2 + v^2) + B u + C v + D = 0
  if (method == AlgebraicFit::Hyper && hyperByNewton(Muu, Mvv, Muv, Mzu, Mzv, Mzz, a)) {
    // solved (the usual case); the eigen-decomposition below is the fallback
  } else if (method == AlgebraicFit::Kasa) {
    // Liu 2021 eq. (4): A = 1, least squares in (B, C, D); D decouples because Mu = Mv = 0.
    Eigen::Matrix2d m;
    m << Muu, Muv, Muv, Mvv;
    const double det = m.determinant();
    if (!(std::abs(det) > 1e-14)) throwCollinear(n);
    const Eigen::Vector2d bc = m.inverse() * Eigen::Vector2d(-Mzu, -Mzv);
    a << 1.0, bc.x(), bc.y(), -Mz;
  } else {
    Eigen::Matrix4d M;
    M << Mzz, Mzu, Mzv, Mz,  //
        Mzu, Muu, Muv, 0,    //
        Mzv, Muv, Mvv, 0,    //
        Mz, 0, 0, 1;
    Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
    if (method == AlgebraicFit::Taubin) {
      N(0, 0) = 4 * Mz;
      N(1, 1) = N(2, 2) = 1;
    } else {  // Hyper = 2 Taubin - Pratt
      N(0, 0) = 8 * Mz;
      N(1, 1) = N(2, 2) = 1;
      N(0, 3) = N(3, 0) = 2;
    }
    // Exact (noise-free) data: M is singular and its null vector is the circle, for every
    // algebraic method. Otherwise solve M a = eta N a for the smallest eta > 0 as
    // N a = mu M a (mu = 1/eta largest) through the Cholesky factor of M.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> em(M);
    const Eigen::Vector4d lm = em.eigenvalues();
    if (!(lm(3) > 0)) throwCollinear(n);
    if (lm(0) <= 1e-13 * lm(3)) {
      a = em.eigenvectors().col(0);
    } else {
      Eigen::LLT<Eigen::Matrix4d> llt(M);
      if (llt.info() != Eigen::Success) throwCollinear(n);
      const Eigen::Matrix4d L = llt.matrixL();
      const Eigen::Matrix4d Li = L.inverse();
      const Eigen::Matrix4d S = Li * N * Li.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(S);
      const Eigen::Vector4d b = es.eigenvectors().col(3);  // largest mu
      a = Li.transpose() * b;
    }
  }
  if (!a.allFinite() || std::abs(a(0)) < 1e-12 * a.tail<3>().norm()) throwCollinear(n);
  const double u0 = -a(1) / (2 * a(0)), v0 = -a(2) / (2 * a(0));
  const double r2 = u0 * u0 + v0 * v0 - a(3) / a(0);
  if (!(r2 > 0) || !std::isfinite(r2)) throwCollinear(n);
  Circle c;
  const double s = 1.0 / is;
  c.x = mx + s * u0;
  c.z = mz + s * v0;
  c.r = s * std::sqrt(r2);
  if (!std::isfinite(c.x) || !std::isfinite(c.z) || !std::isfinite(c.r)) throwCollinear(n);
  return c;
}

}  // namespace circle_detail

Circle fitCircleAlgebraic(const std::vector<Eigen::Vector2d>& points, AlgebraicFit method,
                          const std::vector<double>& weights) {
  const std::size_t n = points.size();
  const bool weighted = !weights.empty();
  if (weighted && weights.size() != n)
    throw InvalidInput("circle fit: " + std::to_string(weights.size()) + " weights for " +
                       std::to_string(n) + " points");
  if (weighted)
    for (std::size_t i = 0; i < n; ++i)
      if (!(weights[i] >= 0) || !std::isfinite(weights[i]))
        throw InvalidInput("circle fit: weight " + std::to_string(i) + " is " +
                           std::to_string(weights[i]) + ", expected finite and >= 0");
  if (n < 3)
    throw DegenerateData("circle fit: " + std::to_string(n) +
                         " points with weight > 0, need at least 3");
  return circle_detail::algebraicFit(points.data(), n, method, weighted ? weights.data() : nullptr);
}

}  // namespace spherecal
