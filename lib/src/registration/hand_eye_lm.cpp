// SPDX-License-Identifier: BSD-3-Clause
// The one Levenberg-Marquardt of the hand-eye solve, on SE(3) x R^3 [x the extras], with
// analytic Jacobians and IRLS for the robust (Cauchy) stage. Every method and model runs
// through refine(): the rigid robust start, its gate, the extended models (hand_eye_models.h).
// The rigid model's system is a fixed 9 x 9 (p pinned when given), the extended models' a
// dynamic one of unknowns(); both are one template. Overview: hand_eye_solver.h.
#include <Eigen/Cholesky>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "hand_eye_solver.h"

namespace spherecal::detail {

namespace {

double lossValue(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? s2 : k2 * std::log1p(s2 / k2);
}
double lossWeight(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? 1.0 : 1.0 / (1.0 + s2 / k2);
}

/// H += w J^T J for a 3-row J, the upper triangle only (mirrorUpper completes it). The same
/// arithmetic, bit for bit, as Eigen's `H.noalias() += w * J.transpose() * J` (its GEMM kernel
/// at depth 3: each entry summed over the 3 rows in order from zero, then scaled by w and
/// added), at a tenth of the cost: the kernel's packing dominated the leave-one-out
/// (bench/README.md, 2026-12-23). The lower triangle is only ever a copy of the upper, so
/// mirroring once after the last sample gives the bits mirroring after each one did.
template <class JacT, class MatT>
void addWeightedGram(const JacT& J, double w, MatT& H) {
  const Eigen::Index k = J.cols();
  const double* Jd = J.data();  // column-major, 3 rows
#ifdef __SSE2__
  // Two entries of a column at once, each lane the scalar loop's operations in its order
  // (packed IEEE multiplies and adds round as the scalar ones do): J's rows copied out
  // contiguous so that entries i, i + 1 load as one pair; the diagonal entry alone.
  constexpr Eigen::Index kMaxCols = 16;
  SPHERECAL_ASSERT(k <= kMaxCols);
  // A fixed-capacity J (JacSmall) bounds k below kMaxCols: said to the compiler, whose unrolled
  // copy would otherwise read past J's storage in its bounds analysis.
  constexpr Eigen::Index kCap =
      JacT::MaxColsAtCompileTime == Eigen::Dynamic ? kMaxCols : static_cast<Eigen::Index>(JacT::MaxColsAtCompileTime);
  if (k > kCap) __builtin_unreachable();
  double rows[3][kMaxCols];
  for (Eigen::Index i = 0; i < k; ++i)
    for (int r = 0; r < 3; ++r) rows[r][i] = Jd[3 * i + r];
  const __m128d wv = _mm_set1_pd(w);
#pragma GCC unroll 16
  for (Eigen::Index j = 0; j < k; ++j) {
    const double* cj = Jd + 3 * j;
    const __m128d a0 = _mm_set1_pd(cj[0]), a1 = _mm_set1_pd(cj[1]), a2 = _mm_set1_pd(cj[2]);
    double* Hj = &H(0, j);
    Eigen::Index i = 0;
#pragma GCC unroll 8
    for (; i + 1 <= j; i += 2) {
      __m128d acc = _mm_setzero_pd();
      acc = _mm_add_pd(acc, _mm_mul_pd(_mm_loadu_pd(rows[0] + i), a0));
      acc = _mm_add_pd(acc, _mm_mul_pd(_mm_loadu_pd(rows[1] + i), a1));
      acc = _mm_add_pd(acc, _mm_mul_pd(_mm_loadu_pd(rows[2] + i), a2));
      _mm_storeu_pd(Hj + i, _mm_add_pd(_mm_loadu_pd(Hj + i), _mm_mul_pd(wv, acc)));
    }
    if (i == j) {
      double acc = 0.0;
      acc += rows[0][i] * cj[0];
      acc += rows[1][i] * cj[1];
      acc += rows[2][i] * cj[2];
      Hj[i] += w * acc;
    }
  }
#else
  for (Eigen::Index j = 0; j < k; ++j) {
    const double* cj = Jd + 3 * j;
    const double a0 = cj[0], a1 = cj[1], a2 = cj[2];
    double* Hj = &H(0, j);
    for (Eigen::Index i = 0; i <= j; ++i) {
      const double* ci = Jd + 3 * i;
      double acc = 0.0;
      acc += ci[0] * a0;
      acc += ci[1] * a1;
      acc += ci[2] * a2;
      Hj[i] += w * acc;
    }
  }
#endif
}

template <class MatT>
void mirrorUpper(MatT& H) {
  for (Eigen::Index j = 0; j < H.cols(); ++j)
    for (Eigen::Index i = 0; i < j; ++i) H(j, i) = H(i, j);
}

/// d_i(R_eff) = sqrt(R_eff^2 - r_i^2) (0 below the section radius).
double depthAt(const Problem& pb, std::size_t i, double radius) {
  const double d2 = radius * radius - pb.r[i] * pb.r[i];
  return d2 > 0 ? std::sqrt(d2) : 0.0;
}

/// r_i and its Jacobian with R^T as `Rt`: the rigid model's materialised, the extended
/// models' Eigen's lazy transpose. The two forms round differently in the last bit, and each
/// keeps the figures its model has published (bench/README.md).
template <class JacT, class RtT>
Eigen::Vector3d residualAndJacobian(const Problem& pb, int i, const Rigid& x, const RtT& Rt, JacT* J) {
  const std::size_t si = static_cast<std::size_t>(i);
  const Eigen::Vector3d u = Rt * (targetPoint(pb, i, x.p) - x.t);
  const Eigen::Matrix3d& W = pb.W[si];
  if (J) {
    if constexpr (JacT::ColsAtCompileTime == Eigen::Dynamic) J->resize(3, pb.unknowns());
    J->template block<3, 3>(0, 0) = -W * skew(u);
    if constexpr (std::is_same_v<RtT, Eigen::Matrix3d>) {
      // The rigid model's W R^T once: -(B A) is -W R^T A bit for bit (Eigen evaluates the
      // latter's inner product into a plain 3 x 3; negation is exact). Not so with the
      // extended models' lazy transpose (both checked on 2e6 random triples, 2026-12-24).
      const Eigen::Matrix3d B = W * Rt;
      J->template block<3, 3>(0, 3) = B;
      if (pb.pColumns()) J->template block<3, 3>(0, 6) = -(B * pb.A[si]);
    } else {
      J->template block<3, 3>(0, 3) = W * Rt;
      if (pb.pColumns()) J->template block<3, 3>(0, 6) = -W * Rt * pb.A[si];
    }
    const int col = pb.extraColumn();
    if (pb.extra == Extra::Radius) {
      const double d = depthAt(pb, si, x.radius);
      J->col(col) = W * Eigen::Vector3d(0, d > 0 ? pb.side[si] * x.radius / d : 0.0, 0);
    } else if (pb.extra == Extra::Scale) {
      J->col(col) = W * Eigen::Vector3d(pb.c[si].x(), 0, 0);
      J->col(col + 1) = W * Eigen::Vector3d(0, 0, pb.c[si].z());
    }
  }
  return W * (modelCentre(pb, i, x) - u);
}

template <class JacT>
Eigen::Vector3d residualAndJacobian(const Problem& pb, int i, const Rigid& x, JacT* J) {
  if (pb.extra == Extra::None) return residualAndJacobian(pb, i, x, Eigen::Matrix3d(x.R.transpose()), J);
  return residualAndJacobian(pb, i, x, x.R.transpose(), J);
}

/// `J`: the caller's buffer for each sample's Jacobian (the dynamic one keeps its storage).
template <class MatT, class VecT, class JacT>
double normalEquationsImpl(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                           double k2, MatT* H, VecT* g, JacT& J) {
  const Eigen::Index k = pb.extra == Extra::None ? 9 : pb.unknowns();
  if (H) H->setZero(k, k);
  if (g) g->setZero(k);
  double cost = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    const Eigen::Vector3d r = residualAndJacobian(pb, i, x, H ? &J : nullptr);
    const double s2 = r.squaredNorm();
    cost += lossValue(loss, s2, k2);
    if (!H) continue;
    const double w = lossWeight(loss, s2, k2);
    addWeightedGram(J, w, *H);
    g->noalias() += w * J.transpose() * r;
  }
  if (H) mirrorUpper(*H);
  return cost;
}

template <class MatT>
using JacOf = std::conditional_t<MatT::ColsAtCompileTime == 9, Jac9,
                                 std::conditional_t<MatT::MaxColsAtCompileTime == 11, JacSmall, Eigen::MatrixXd>>;

template <class MatT, class VecT>
double normalEquationsImpl(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                           double k2, MatT* H, VecT* g) {
  JacOf<MatT> J;
  return normalEquationsImpl(pb, mask, x, loss, k2, H, g, J);
}

/// The normal equations at x: what refineImpl carries from one iteration to the next.
template <class MatT, class VecT>
struct LmPoint {
  double cost = 0;
  MatT H;
  VecT g;
};

/// `start` (optional): the normal equations at x0 under this mask, loss and k, from an earlier
/// refine that ended at x0 (`end`): used instead of evaluating them again, the same bits.
/// `end` (optional): set to the normal equations at the result. `tol`: the relative decrease
/// that counts as converged (robustFit's Cauchy passes take a looser one).
template <class MatT, class VecT>
Rigid refineImpl(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, Loss loss, double k,
                 int max_iterations, int* iterations, const LmPoint<MatT, VecT>* start = nullptr,
                 LmPoint<MatT, VecT>* end = nullptr, double tol = kRefineTolerance) {
  const double k2 = k * k;
  const bool pin_p = !pb.estimate_p && pb.pColumns();  // the rigid 9 x 9 with p given
  // Stopping rules. The rigid model also stops on a step at rounding level and never on the
  // first step's flat gain; the extended models stop on a flat gain alone. Taking the rigid
  // rules for the extensions moves their results by ~1e-11 mm (docs/methods-solve.md).
  const bool rigid_rules = pb.extra == Extra::None;
  Rigid x = x0;
  // Every buffer lives across the iterations (the dynamic ones keep their storage): the
  // same evaluations into the same sizes.
  JacOf<MatT> J;
  LmPoint<MatT, VecT> at, next;
  MatT Hd;
  VecT rhs, d, Hdd;
  Eigen::LDLT<MatT> ldlt(pb.extra == Extra::None ? 9 : pb.unknowns());
  if (start)
    at = *start;
  else
    at.cost = normalEquationsImpl(pb, mask, x, loss, k2, &at.H, &at.g, J);
  const MatT& H = at.H;
  const VecT& g = at.g;
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    if (iterations) ++*iterations;
    Hd = H;
    Hd.diagonal() += lambda * H.diagonal().cwiseMax(1e-300);
    rhs = -g;
    if (pin_p) {
      Hd.template block<3, 6>(6, 0).setZero();
      Hd.template block<6, 3>(0, 6).setZero();
      Hd.template block<3, 3>(6, 6).setIdentity();
      rhs.template segment<3>(6).setZero();
    }
    ldlt.compute(Hd);
    d = ldlt.solve(rhs);
    if (!d.allFinite()) break;
    // Predicted decrease of the (IRLS-)quadratic model below tol of the cost: converged.
    Hdd.noalias() = H * d;
    const double predicted = -g.dot(d) - 0.5 * d.dot(Hdd);
    if (predicted <= tol * at.cost) break;
    const Rigid y = applyStep(pb, x, d);
    next.cost = normalEquationsImpl(pb, mask, y, loss, k2, &next.H, &next.g, J);
    const double cy = next.cost, cost = at.cost;
    const double scale = 1.0 + x.t.norm() + x.p.norm();
    // Converged: the step is at rounding level, or an accepted step gained < tol of the
    // cost (noisy data), which moves the solution far less than its standard deviation.
    const bool tiny =
        rigid_rules && d.template head<3>().norm() < 1e-13 && d.tail(d.size() - 3).norm() < 1e-13 * scale;
    if (cy <= cost) {
      const bool flat = cost - cy <= tol * cost;
      x = y;
      std::swap(at, next);
      lambda = std::max(lambda * 0.1, 1e-12);
      if (tiny || (flat && (it > 0 || !rigid_rules))) break;
    } else {
      if (tiny) break;
      lambda *= 10;
      if (lambda > 1e12) break;
    }
  }
  if (end) *end = at;
  return x;
}

}  // namespace

Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, Jac9* J) {
  return residualAndJacobian(pb, i, x, J);
}
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, Eigen::MatrixXd* J) {
  return residualAndJacobian(pb, i, x, J);
}
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, JacSmall* J) {
  return residualAndJacobian(pb, i, x, J);
}

double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Mat9* H, Vec9* g) {
  return normalEquationsImpl(pb, mask, x, loss, k2, H, g);
}
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  return normalEquationsImpl(pb, mask, x, loss, k2, H, g);
}
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, MatSmall* H, VecSmall* g) {
  return normalEquationsImpl(pb, mask, x, loss, k2, H, g);
}

Rigid applyStep(const Problem& pb, const Rigid& x, const Eigen::Ref<const Eigen::VectorXd>& d) {
  Rigid y = x;
  y.R = x.R * expSO3(d.head<3>());
  y.t = x.t + d.segment<3>(3);
  if (pb.pColumns()) y.p = x.p + d.segment<3>(6);
  const int col = pb.extraColumn();
  if (pb.extra == Extra::Radius) y.radius = x.radius + d(col);
  if (pb.extra == Extra::Scale) {
    y.sx = x.sx + d(col);
    y.sz = x.sz + d(col + 1);
  }
  return y;
}

Rigid refineRigid(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, Loss loss, double k,
                  int max_iterations, int* iterations, const RigidLmPoint* start, RigidLmPoint* end, double tol) {
  SPHERECAL_ASSERT(pb.extra == Extra::None);
  LmPoint<Mat9, Vec9> s, e;
  if (start) {
    s.cost = start->cost;
    s.H = start->H;
    s.g = start->g;
  }
  const Rigid x = refineImpl<Mat9, Vec9>(pb, mask, x0, loss, k, max_iterations, iterations, start ? &s : nullptr, end ? &e : nullptr, tol);
  if (end) {
    end->cost = e.cost;
    end->H = e.H;
    end->g = e.g;
  }
  return x;
}

Rigid refine(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, Loss loss, double k,
             int max_iterations, int* iterations) {
  if (pb.extra == Extra::None)
    return refineImpl<Mat9, Vec9>(pb, mask, x0, loss, k, max_iterations, iterations);
  return refineImpl<Eigen::MatrixXd, Eigen::VectorXd>(pb, mask, x0, loss, k, max_iterations, iterations);
}

}  // namespace spherecal::detail
