// SPDX-License-Identifier: BSD-3-Clause
// One pass over a profile's points at a circle: residuals, Tukey weights and the IRLS /
// M-estimator sums (Liu 2021 eq. 6-8 with the geometric Jacobian), scalar and vectorized.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>

#include "circle_fit_internal.h"

namespace spherecal {
namespace circle_detail {
namespace {

/// float(|d_i|) into a (n entries) for the median, and the distances |p_i - c| into rho
/// for the pass that follows at the same circle: the same values as absToFloat's (both
/// round |d| once, to nearest).
SPHERECAL_CLONES void absResidualsFloat(const double* q, std::size_t n, const Circle& c, float* a,
                                        double* rho) {
  const double cx = c.x, cz = c.z, cr = c.r;
#pragma omp simd
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - cx, dz = q[2 * i + 1] - cz;
    rho[i] = std::sqrt(dx * dx + dz * dz);
    a[i] = static_cast<float>(std::abs(rho[i] - cr));
  }
}

/// float(|d_i|) into a: the median only sets tau.
SPHERECAL_CLONES void absToFloat(const double* d, std::size_t n, float* a) {
#pragma omp simd
  for (std::size_t i = 0; i < n; ++i) a[i] = static_cast<float>(std::abs(d[i]));
}

/// Geometric distances of all points into d (sqrt is correctly rounded in every lane).
SPHERECAL_CLONES void residuals(const double* q, std::size_t n, const Circle& c, double* d) {
  const double cx = c.x, cz = c.z, cr = c.r;
#pragma omp simd
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - cx, dz = q[2 * i + 1] - cz;
    d[i] = std::sqrt(dx * dx + dz * dz) - cr;
  }
}

/// The M-estimator objective rho(d) with d rho / d d = w(d) d (constant beyond tau).
double tukeyRho(TukeyWeight kind, double d, double tau) {
  const double u = std::min(std::abs(d) / tau, 1.0);
  const double u2 = u * u;
  if (kind == TukeyWeight::Biweight) {
    const double t = 1.0 - u2;
    return tau * tau / 6.0 * (1.0 - t * t * t);
  }
  const double u3 = u2 * u;
  return tau * tau * u2 * (0.5 - 0.6 * u3 + 0.375 * u3 * u3 - u3 * u3 * u3 / 11.0);
}
inline void addJJ(double* M, double s, double ux, double uz) {
  // J = (-ux, -uz, -1)
  M[0] += s * ux * ux;
  M[1] += s * ux * uz;
  M[2] += s * ux;
  M[3] += s * uz * uz;
  M[4] += s * uz;
  M[5] += s;
}

/// One pass at c. robust: Tukey weights with tau, else w = 1. `d_known`: d already holds
/// the residuals at c (after a sigma pass). Full: also A, B (Newton, covariance) and the
/// per-point weights into w_out (if given).
template <bool Robust, bool Full>
Sums accumulate(const Eigen::Vector2d* p, std::size_t n, const Circle& c, TukeyWeight kind,
                double tau, const double* d_known, double* w_out) {
  Sums s;
  const double itau2 = Robust ? 1.0 / (tau * tau) : 0.0;
  const double rho_max = Robust ? tukeyRho(kind, tau, tau) : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = p[i].x() - c.x, dz = p[i].y() - c.z;
    double rho, d;
    if (d_known) {
      d = d_known[i];
      rho = d + c.r;
    } else {
      rho = std::sqrt(dx * dx + dz * dz);
      d = rho - c.r;
    }
    double w = 1.0, dpsi = 1.0;
    if (Robust) {
      const double a2 = d * d * itau2;
      if (!(a2 < 1.0)) {
        s.cost += rho_max;
        if (Full && w_out) w_out[i] = 0.0;
        continue;
      }
      if (kind == TukeyWeight::Biweight) {
        const double t = 1.0 - a2;
        w = t * t;
        dpsi = t * (1.0 - 5.0 * a2);  // d (w d) / d d
        s.cost += tau * tau / 6.0 * (1.0 - w * t);
      } else {
        w = tukeyWeight(kind, d, tau);
        dpsi = w + d * tukeyWeightDerivative(kind, d, tau);
        s.cost += tukeyRho(kind, d, tau);
      }
    } else {
      s.cost += d * d;
    }
    if (rho == 0) w = 0.0;  // the centre itself: no defined direction, no information
    if (Full && w_out) w_out[i] = w;
    if (rho == 0) continue;
    if (Full) {
      ++s.inliers;
      s.ss += d * d;
    }
    const double ir = 1.0 / rho;
    const double ux = dx * ir, uz = dz * ir;
    addJJ(s.H, w, ux, uz);
    const double wd = w * d;
    s.g[0] -= wd * ux;
    s.g[1] -= wd * uz;
    s.g[2] -= wd;
    if (Robust && Full) {
      addJJ(s.A, dpsi, ux, uz);
      addJJ(s.B, wd * wd, ux, uz);
    }
  }
  return s;
}

/// The same pass as accumulate<Robust, Full> for the biweight (or unit weights), written
/// branch-free for the vectorizer: t = max(0, 1 - d^2/tau^2) is 0 outside the core, so
/// w = t^2, psi' = t (1 - 5 d^2/tau^2) and the objective tau^2/6 (1 - w t) need no test; a
/// point at the centre (rho = 0) is masked out of the sums, as in the scalar pass. The
/// zz entries follow from ux^2 + uz^2 = 1: M_zz = M_rr - M_xx. `omp simd` lets the sums
/// be split into lanes (the only difference from the scalar pass: rounding). Full needs
/// w_out.
template <bool Robust, bool Full, bool RhoIn, bool AbsOut>
SPHERECAL_INLINE Sums passKernel(const double* q, std::size_t n, const Circle& c, double tau,
                                 double* w_out, const double* rho_in, float* absd_out) {
  const double cx = c.x, cz = c.z, cr = c.r;
  const double itau2 = Robust ? 1.0 / (tau * tau) : 0.0;
  double H0 = 0, H1 = 0, H2 = 0, H4 = 0, H5 = 0, A0 = 0, A1 = 0, A2 = 0, A4 = 0, A5 = 0;
  double B0 = 0, B1 = 0, B2 = 0, B4 = 0, B5 = 0, g0 = 0, g1 = 0, g2 = 0, cost = 0, ss = 0,
         cnt = 0;
#pragma omp simd reduction(+ : H0, H1, H2, H4, H5, A0, A1, A2, A4, A5, B0, B1, B2, B4, B5, \
                           g0, g1, g2, cost, ss, cnt)
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - cx, dz = q[2 * i + 1] - cz;
    const double rho = RhoIn ? rho_in[i] : std::sqrt(dx * dx + dz * dz);
    const double d = rho - cr;
    if (AbsOut) absd_out[i] = static_cast<float>(std::abs(d));
    const bool valid = rho > 0;
    const double inv = 1.0 / rho;  // inf at the centre, masked next
    const double ir = valid ? inv : 0.0;
    const double ux = dx * ir, uz = dz * ir;
    double w = 1.0, t = 1.0, a2 = 0.0;
    if (Robust) {
      a2 = d * d * itau2;
      t = std::max(0.0, 1.0 - a2);
      w = t * t;
      cost += 1.0 - w * t;
    } else {
      cost += d * d;
    }
    const double wv = valid ? w : 0.0;
    if (Full) w_out[i] = wv;
    const double wux = wv * ux, wuz = wv * uz, wd = wv * d;
    H0 += wux * ux;
    H1 += wux * uz;
    H2 += wux;
    H4 += wuz;
    H5 += wv;
    g0 -= wd * ux;
    g1 -= wd * uz;
    g2 -= wd;
    if (Full) {
      const double tv = valid ? t : 0.0;  // (a bool && here defeats GCC 12's vectorizer)
      cnt += tv > 0 ? 1.0 : 0.0;
      ss += tv > 0 ? d * d : 0.0;
      if (Robust) {
        const double dp = valid ? t * (1.0 - 5.0 * a2) : 0.0;
        const double dux = dp * ux, duz = dp * uz;
        A0 += dux * ux;
        A1 += dux * uz;
        A2 += dux;
        A4 += duz;
        A5 += dp;
        const double b2 = wd * wd;
        const double bux = b2 * ux, buz = b2 * uz;
        B0 += bux * ux;
        B1 += bux * uz;
        B2 += bux;
        B4 += buz;
        B5 += b2;
      }
    }
  }
  Sums s;
  const double Hv[6] = {H0, H1, H2, H5 - H0, H4, H5}, Av[6] = {A0, A1, A2, A5 - A0, A4, A5},
               Bv[6] = {B0, B1, B2, B5 - B0, B4, B5};
  for (int k = 0; k < 6; ++k) s.H[k] = Hv[k], s.A[k] = Av[k], s.B[k] = Bv[k];
  s.g[0] = g0, s.g[1] = g1, s.g[2] = g2;
  s.cost = Robust ? tau * tau / 6.0 * cost : cost;
  s.ss = ss;
  s.inliers = static_cast<std::size_t>(cnt);
  return s;
}

/// The vector pass, compiled for AVX-512, AVX2 + FMA and the x86-64 baseline (SSE2) and
/// picked at load time (target_clones); elsewhere one portable build. rho_in: the distances
/// |p_i - c| already known (a residual pass at the same circle): the same values, no sqrt.
/// absd_out (robust full passes only): float |d_i|, for sigma at this circle.
SPHERECAL_CLONES Sums passVector(bool robust, bool full, const double* q, std::size_t n,
                                 const Circle& c, double tau, double* w_out,
                                 const double* rho_in, float* absd_out) {
  const bool known = rho_in != nullptr;
  if (robust && full) {
    if (absd_out)
      return known ? passKernel<true, true, true, true>(q, n, c, tau, w_out, rho_in, absd_out)
                   : passKernel<true, true, false, true>(q, n, c, tau, w_out, rho_in, absd_out);
    return known ? passKernel<true, true, true, false>(q, n, c, tau, w_out, rho_in, nullptr)
                 : passKernel<true, true, false, false>(q, n, c, tau, w_out, rho_in, nullptr);
  }
  if (robust)
    return known ? passKernel<true, false, true, false>(q, n, c, tau, w_out, rho_in, nullptr)
                 : passKernel<true, false, false, false>(q, n, c, tau, w_out, rho_in, nullptr);
  if (full)
    return known ? passKernel<false, true, true, false>(q, n, c, tau, w_out, rho_in, nullptr)
                 : passKernel<false, true, false, false>(q, n, c, tau, w_out, rho_in, nullptr);
  return known ? passKernel<false, false, true, false>(q, n, c, tau, w_out, rho_in, nullptr)
               : passKernel<false, false, false, false>(q, n, c, tau, w_out, rho_in, nullptr);
}

/// tukeyWeight of each residual, branch-free; returns the number of positive weights.
SPHERECAL_CLONES std::size_t tukeyWeights(TukeyWeight kind, const double* d, std::size_t n,
                                          double tau, double* w) {
  const double itau = 1.0 / tau;
  std::size_t positive = 0;
  if (kind == TukeyWeight::Biweight) {
#pragma omp simd reduction(+ : positive)
    for (std::size_t i = 0; i < n; ++i) {
      const double u = d[i] * itau;
      const double t = std::max(0.0, 1.0 - u * u);
      w[i] = t * t;
      positive += t > 0 ? 1 : 0;
    }
  } else {
#pragma omp simd reduction(+ : positive)
    for (std::size_t i = 0; i < n; ++i) {
      const double u = std::abs(d[i]) * itau;
      const double t = std::max(0.0, 1.0 - u * u * u);  // Liu 2021 eq. (7), |d|
      w[i] = t * t * t;
      positive += t > 0 ? 1 : 0;
    }
  }
  return positive;
}

}  // namespace

double relChange(const Circle& a, const Circle& b) {
  const double scale = std::max(std::abs(b.r), 1e-300);
  return std::max({std::abs(a.x - b.x), std::abs(a.z - b.z), std::abs(a.r - b.r)}) / scale;
}


Eigen::Matrix3d toMatrix(const double* M) {
  Eigen::Matrix3d m;
  m << M[0], M[1], M[2], M[1], M[3], M[4], M[2], M[4], M[5];
  return m;
}

Sums accumulateAny(bool robust, bool full, const Eigen::Vector2d* p, std::size_t n,
                   const Circle& c, TukeyWeight kind, double tau, const double* d_known,
                   double* w_out, const double* rho_in, float* absd_out) {
  if (!robust || kind == TukeyWeight::Biweight) {
    if (full && !w_out) {
      thread_local std::vector<double> sink;
      if (sink.size() < n) sink.resize(n);
      w_out = sink.data();
    }
    return passVector(robust, full, p->data(), n, c, tau, w_out, rho_in,
                      robust && full ? absd_out : nullptr);
  }
  if (robust)
    return full ? accumulate<true, true>(p, n, c, kind, tau, d_known, w_out)
                : accumulate<true, false>(p, n, c, kind, tau, d_known, w_out);
  return full ? accumulate<false, true>(p, n, c, kind, tau, d_known, w_out)
              : accumulate<false, false>(p, n, c, kind, tau, d_known, w_out);
}

/// Solve M x = -g for symmetric M; false if M is not positive definite.
bool solveStep(const double* M, const double* g, Eigen::Vector3d& step) {
  Eigen::LLT<Eigen::Matrix3d> llt(toMatrix(M));
  if (llt.info() != Eigen::Success) return false;
  step = -llt.solve(Eigen::Vector3d(g[0], g[1], g[2]));
  return step.allFinite();
}

std::size_t tukeyWeightsOf(TukeyWeight kind, const double* d, std::size_t n, double tau, double* w) {
  return tukeyWeights(kind, d, n, tau, w);
}
void absResidualsFloatOf(const double* q, std::size_t n, const Circle& c, float* a, double* rho) {
  absResidualsFloat(q, n, c, a, rho);
}
void absToFloatOf(const double* d, std::size_t n, float* a) { absToFloat(d, n, a); }
void residualsOf(const double* q, std::size_t n, const Circle& c, double* d) { residuals(q, n, c, d); }

}  // namespace circle_detail
}  // namespace spherecal
