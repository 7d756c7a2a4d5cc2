// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/geometry/circle_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "spherecal/error.h"

namespace spherecal {

double tukeyWeight(TukeyWeight kind, double residual, double tau) {
  const double a = std::abs(residual);
  if (!(a < tau)) return 0.0;
  const double u = a / tau;
  if (kind == TukeyWeight::Biweight) {
    const double t = 1.0 - u * u;
    return t * t;
  }
  // Liu 2021 eq. (7) prints (1 - (delta/tau)^3)^3; with a signed delta, negative residuals
  // would weigh more than 1. We take |delta|.
  const double t = 1.0 - u * u * u;
  return t * t * t;
}

double tukeyWeightDerivative(TukeyWeight kind, double residual, double tau) {
  const double a = std::abs(residual);
  if (!(a < tau)) return 0.0;
  const double u = residual / tau;
  if (kind == TukeyWeight::Biweight) return -4.0 * u * (1.0 - u * u) / tau;
  const double t = 1.0 - a * a * a / (tau * tau * tau);
  return -9.0 * u * (a / tau) * t * t / tau;
}

double robustSigma(std::vector<double>& residuals) {
  if (residuals.empty()) return 0.0;
  for (double& r : residuals) r = std::abs(r);
  const std::size_t mid = residuals.size() / 2;
  std::nth_element(residuals.begin(), residuals.begin() + mid, residuals.end());
  double med = residuals[mid];
  if (residuals.size() % 2 == 0) {
    med = 0.5 * (med + *std::max_element(residuals.begin(), residuals.begin() + mid));
  }
  return med / 0.6745;  // Liu 2021 eq. (8)
}

std::vector<double> circleResiduals(const std::vector<Eigen::Vector2d>& points, const Circle& c) {
  std::vector<double> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    d[i] = std::hypot(points[i].x() - c.x, points[i].y() - c.z) - c.r;
  return d;
}

namespace {

void checkPoints(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3)
    throw DegenerateData("circle fit: " + std::to_string(points.size()) +
                         " points, need at least 3");
  // v - v is 0 for a finite v and NaN for inf/NaN: one sum over all coordinates (two lanes
  // with SSE2) tells whether any is not finite; only then is the culprit searched.
  const double* q = points.data()->data();
  const std::size_t m = 2 * points.size();
  double bad = 0;
  std::size_t k = 0;
#if defined(__SSE2__)
  __m128d acc = _mm_setzero_pd();
  for (; k < m; k += 2) {
    const __m128d v = _mm_loadu_pd(q + k);
    acc = _mm_add_pd(acc, _mm_sub_pd(v, v));
  }
  bad = _mm_cvtsd_f64(_mm_add_sd(acc, _mm_unpackhi_pd(acc, acc)));
#endif
  for (; k < m; ++k) bad += q[k] - q[k];
  if (bad == 0) return;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      throw InvalidInput("circle fit: point " + std::to_string(i) + " is not finite");
}

void checkOptions(const CircleFitOptions& o) {
  if (!(o.tuning > 0) || !std::isfinite(o.tuning))
    throw InvalidInput("circle fit: tuning constant " + std::to_string(o.tuning) +
                       ", expected > 0");
  if (o.max_iterations < 0)
    throw InvalidInput("circle fit: max_iterations " + std::to_string(o.max_iterations) +
                       ", expected >= 0");
  if (!(o.tolerance > 0) || !(o.sigma_floor >= 0))
    throw InvalidInput("circle fit: tolerance and sigma_floor must be positive");
}

[[noreturn]] void throwCollinear(std::size_t n) {
  throw DegenerateData("circle fit: the " + std::to_string(n) +
                       " points are collinear or coincident, no circle through them");
}

}  // namespace

namespace {

/// The algebraic fits on n points with optional weights (nullptr: all 1); weights are
/// assumed valid (finite, >= 0). Two passes: weighted centroid and scale, then the moments.
Circle algebraicFit(const Eigen::Vector2d* p, std::size_t n, AlgebraicFit method,
                    const double* weights) {
  // Weighted centroid and scale: the moments below are then O(1), which keeps the 4x4
  // problems well conditioned for any units and offsets. The scale only normalizes, so it
  // may come from the same pass (shifted by the first point against cancellation).
  const double x0 = p[0].x(), z0 = p[0].y();
  double sw = 0, mx = 0, mz = 0, sq = 0;
  std::size_t positive = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    positive += w > 0;
    const double dx = p[i].x() - x0, dz = p[i].y() - z0;
    sw += w;
    mx += w * dx;
    mz += w * dz;
    sq += w * (dx * dx + dz * dz);
  }
  if (positive < 3)
    throw DegenerateData("circle fit: " + std::to_string(positive) +
                         " points with weight > 0, need at least 3");
  mx /= sw;
  mz /= sw;
  const double s2 = sq / sw - (mx * mx + mz * mz);
  const double spread2 = sq / sw;
  if (!(s2 > 1e-24 * spread2) || !(s2 > 0)) throwCollinear(n);
  mx += x0;
  mz += z0;
  const double is = 1.0 / std::sqrt(s2);
  // Moments of Z = (u^2 + v^2, u, v, 1) on the normalized data; Mu = Mv = 0.
  double Muu = 0, Mvv = 0, Muv = 0, Mzu = 0, Mzv = 0, Mzz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (w == 0) continue;
    const double u = (p[i].x() - mx) * is, v = (p[i].y() - mz) * is;
    const double uu = u * u, vv = v * v, q = uu + vv;
    const double wq = w * q;
    Muu += w * uu;
    Mvv += w * vv;
    Muv += w * u * v;
    Mzu += wq * u;
    Mzv += wq * v;
    Mzz += wq * q;
  }
  const double isw = 1.0 / sw;
  Muu *= isw, Mvv *= isw, Muv *= isw, Mzu *= isw, Mzv *= isw, Mzz *= isw;
  const double Mz = Muu + Mvv;  // 1 up to the rounding of the one-pass scale

  Eigen::Vector4d a;  // A (u^2 + v^2) + B u + C v + D = 0
  if (method == AlgebraicFit::Kasa) {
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

}  // namespace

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
  return algebraicFit(points.data(), n, method, weighted ? weights.data() : nullptr);
}

namespace {

/// Per-thread scratch: no allocation per call once warm (fits run on many threads in batch).
struct Scratch {
  std::vector<double> d, w;
  std::vector<float> a;
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

/// Liu 2021 eq. (8) on |d|, in a reused float buffer (the median only sets tau).
double medianSigma(const double* d, std::size_t n, std::vector<float>& buf) {
  buf.resize(n);
  for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<float>(std::abs(d[i]));
  const std::size_t mid = n / 2;
  std::nth_element(buf.begin(), buf.begin() + mid, buf.end());
  double med = buf[mid];
  if (n % 2 == 0) med = 0.5 * (med + *std::max_element(buf.begin(), buf.begin() + mid));
  return med / 0.6745;
}

/// The k-th smallest (0-based) of n non-negative floats, whose bit patterns order as their
/// values: radix selection on the exponent, then the mantissa's top 8 bits, ... (counting
/// and compaction passes, no data-dependent branches), std::nth_element on the last few
/// candidates. Exactly the value nth_element would put at k.
[[maybe_unused]] float selectNonNegative(const float* v, std::size_t n, std::size_t k) {
  thread_local std::vector<std::uint32_t> cur, next;
  cur.resize(n);
  next.resize(n);
  std::memcpy(cur.data(), v, n * sizeof(float));
  std::size_t m = n;
  for (int shift = 23; shift >= 0 && m > 32; shift -= 8) {
    std::uint32_t hist[256] = {};
    for (std::size_t i = 0; i < m; ++i) ++hist[(cur[i] >> shift) & 255u];
    std::size_t below = 0;
    std::uint32_t bin = 0;
    for (; bin < 255 && below + hist[bin] <= k; ++bin) below += hist[bin];
    std::size_t j = 0;
    for (std::size_t i = 0; i < m; ++i) {
      next[j] = cur[i];
      j += ((cur[i] >> shift) & 255u) == bin;
    }
    k -= below;
    m = j;
    cur.swap(next);
  }
  std::nth_element(cur.begin(), cur.begin() + k, cur.begin() + m);
  float out;
  std::memcpy(&out, &cur[k], sizeof out);
  return out;
}

/// Liu 2021 eq. (8) from |d| already in buf (non-negative, finite).
[[maybe_unused]] double medianOfAbs(std::vector<float>& buf) {
  const std::size_t n = buf.size(), mid = n / 2;
  const float hi = selectNonNegative(buf.data(), n, mid);
  double med = hi;
  if (n % 2 == 0) {
    // Rank mid - 1: hi itself when fewer than mid values are below it (a tie), else the
    // largest value below it. One branch-free pass.
    std::size_t below = 0;
    float lo = 0.0f;
    for (std::size_t i = 0; i < n; ++i) {
      const float v = buf[i];
      below += v < hi;
      lo = v < hi && v > lo ? v : lo;
    }
    med = 0.5 * (med + (below < mid ? hi : lo));
  }
  return med / 0.6745;
}

/// float(|d_i|) into a (n entries) for the median, without keeping d: the same values as
/// medianSigma's (both round |d| once, to nearest).
[[maybe_unused]] void absResidualsFloat(const Eigen::Vector2d* p, std::size_t n, const Circle& c, float* a) {
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128d cx = _mm_set1_pd(c.x), cz = _mm_set1_pd(c.z), cr = _mm_set1_pd(c.r);
  const __m128d sign = _mm_set1_pd(-0.0);
  const double* q = p->data();
  for (; i + 4 <= n; i += 4) {
    __m128d r[2];
    for (int h = 0; h < 2; ++h) {
      const __m128d u = _mm_loadu_pd(q + 2 * i + 4 * h), v = _mm_loadu_pd(q + 2 * i + 4 * h + 2);
      const __m128d dx = _mm_sub_pd(_mm_unpacklo_pd(u, v), cx);
      const __m128d dz = _mm_sub_pd(_mm_unpackhi_pd(u, v), cz);
      const __m128d d =
          _mm_sub_pd(_mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dz, dz))), cr);
      r[h] = _mm_andnot_pd(sign, d);
    }
    _mm_storeu_ps(a + i, _mm_movelh_ps(_mm_cvtpd_ps(r[0]), _mm_cvtpd_ps(r[1])));
  }
#endif
  for (; i < n; ++i) {
    const double dx = p[i].x() - c.x, dz = p[i].y() - c.z;
    a[i] = static_cast<float>(std::abs(std::sqrt(dx * dx + dz * dz) - c.r));
  }
}

/// Geometric distances of all points into d.
void residuals(const Eigen::Vector2d* p, std::size_t n, const Circle& c, double* d) {
  std::size_t i = 0;
#if defined(__SSE2__)
  // Two points per instruction; sqrtpd is correctly rounded, so d is bit-identical to the
  // scalar loop's.
  const __m128d cx = _mm_set1_pd(c.x), cz = _mm_set1_pd(c.z), cr = _mm_set1_pd(c.r);
  const double* q = p->data();
  for (; i + 2 <= n; i += 2) {
    const __m128d a = _mm_loadu_pd(q + 2 * i), b = _mm_loadu_pd(q + 2 * i + 2);
    const __m128d dx = _mm_sub_pd(_mm_unpacklo_pd(a, b), cx);
    const __m128d dz = _mm_sub_pd(_mm_unpackhi_pd(a, b), cz);
    _mm_storeu_pd(d + i, _mm_sub_pd(_mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dz, dz))), cr));
  }
#endif
  for (; i < n; ++i) {
    const double dx = p[i].x() - c.x, dz = p[i].y() - c.z;
    d[i] = std::sqrt(dx * dx + dz * dz) - c.r;
  }
}

double relChange(const Circle& a, const Circle& b) {
  const double scale = std::max(std::abs(b.r), 1e-300);
  return std::max({std::abs(a.x - b.x), std::abs(a.z - b.z), std::abs(a.r - b.r)}) / scale;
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

/// Sums of one pass over the points at a circle: the IRLS normal equations
/// H = sum w J J^T, g = sum w d J, the M-estimator Hessian A = sum psi' J J^T and
/// B = sum psi^2 J J^T (sandwich), the objective, inlier count and sum of squares.
struct Sums {
  double H[6] = {0, 0, 0, 0, 0, 0};  // xx, xz, xr, zz, zr, rr
  double A[6] = {0, 0, 0, 0, 0, 0};
  double B[6] = {0, 0, 0, 0, 0, 0};
  double g[3] = {0, 0, 0};
  double cost = 0, ss = 0;
  std::size_t inliers = 0;
};

inline void addJJ(double* M, double s, double ux, double uz) {
  // J = (-ux, -uz, -1)
  M[0] += s * ux * ux;
  M[1] += s * ux * uz;
  M[2] += s * ux;
  M[3] += s * uz * uz;
  M[4] += s * uz;
  M[5] += s;
}

Eigen::Matrix3d toMatrix(const double* M) {
  Eigen::Matrix3d m;
  m << M[0], M[1], M[2], M[1], M[3], M[4], M[2], M[4], M[5];
  return m;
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
    if (Full && w_out) w_out[i] = w;
    if (rho == 0) continue;  // the centre itself: no defined direction, no information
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

void addSums(Sums& s, const Sums& t) {
  for (int k = 0; k < 6; ++k) s.H[k] += t.H[k], s.A[k] += t.A[k], s.B[k] += t.B[k];
  for (int k = 0; k < 3; ++k) s.g[k] += t.g[k];
  s.cost += t.cost;
  s.ss += t.ss;
  s.inliers += t.inliers;
}

#if defined(__SSE2__)
inline double hsum(__m128d v) {
  return _mm_cvtsd_f64(_mm_add_sd(v, _mm_unpackhi_pd(v, v)));
}

/// The same pass as accumulate<Robust, Full> for the biweight (or unit weights), two
/// points per SSE2 instruction (baseline x86-64) and branch-free: t = max(0, 1 - d^2/tau^2)
/// is 0 outside the core, so w = t^2, psi' = t (1 - 5 d^2/tau^2) and the objective
/// tau^2/6 (1 - w t) need no test. A point at the centre (rho = 0) is masked out of the
/// sums, as in the scalar pass. The sums are the scalar pass's up to rounding (two partial
/// sums per quantity); an odd last point goes through the scalar pass.
template <bool Robust, bool Full>
Sums accumulateSse2(const Eigen::Vector2d* p, std::size_t n, const Circle& c, double tau,
                    double* w_out) {
  const __m128d cx = _mm_set1_pd(c.x), cz = _mm_set1_pd(c.z), cr = _mm_set1_pd(c.r);
  const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd(), five = _mm_set1_pd(5.0);
  const __m128d itau2 = _mm_set1_pd(Robust ? 1.0 / (tau * tau) : 0.0);
  __m128d H0 = zero, H1 = zero, H2 = zero, H3 = zero, H4 = zero, H5 = zero;
  __m128d A0 = zero, A1 = zero, A2 = zero, A3 = zero, A4 = zero, A5 = zero;
  __m128d B0 = zero, B1 = zero, B2 = zero, B3 = zero, B4 = zero, B5 = zero;
  __m128d g0 = zero, g1 = zero, g2 = zero, cost = zero, ss = zero, cnt = zero;
  const double* q = p->data();
  const std::size_t pairs = n / 2;
  for (std::size_t k = 0; k < pairs; ++k) {
    const __m128d a = _mm_loadu_pd(q + 4 * k), b = _mm_loadu_pd(q + 4 * k + 2);
    const __m128d dx = _mm_sub_pd(_mm_unpacklo_pd(a, b), cx);
    const __m128d dz = _mm_sub_pd(_mm_unpackhi_pd(a, b), cz);
    const __m128d rho = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dz, dz)));
    const __m128d d = _mm_sub_pd(rho, cr);
    const __m128d valid = _mm_cmpgt_pd(rho, zero);
    // 1/rho is inf for rho = 0; the mask zeroes it (and every sum below through it).
    const __m128d ir = _mm_and_pd(valid, _mm_div_pd(one, rho));
    const __m128d ux = _mm_mul_pd(dx, ir), uz = _mm_mul_pd(dz, ir);
    __m128d w = one, t = one, a2 = zero;
    if (Robust) {
      a2 = _mm_mul_pd(_mm_mul_pd(d, d), itau2);
      t = _mm_max_pd(zero, _mm_sub_pd(one, a2));
      w = _mm_mul_pd(t, t);
      cost = _mm_add_pd(cost, _mm_sub_pd(one, _mm_mul_pd(w, t)));
    } else {
      cost = _mm_add_pd(cost, _mm_mul_pd(d, d));
    }
    if (Full && w_out) _mm_storeu_pd(w_out + 2 * k, w);
    const __m128d wv = _mm_and_pd(valid, w);
    const __m128d wux = _mm_mul_pd(wv, ux), wuz = _mm_mul_pd(wv, uz);
    H0 = _mm_add_pd(H0, _mm_mul_pd(wux, ux));
    H1 = _mm_add_pd(H1, _mm_mul_pd(wux, uz));
    H2 = _mm_add_pd(H2, wux);
    H3 = _mm_add_pd(H3, _mm_mul_pd(wuz, uz));
    H4 = _mm_add_pd(H4, wuz);
    H5 = _mm_add_pd(H5, wv);
    const __m128d wd = _mm_mul_pd(wv, d);
    g0 = _mm_sub_pd(g0, _mm_mul_pd(wd, ux));
    g1 = _mm_sub_pd(g1, _mm_mul_pd(wd, uz));
    g2 = _mm_sub_pd(g2, wd);
    if (Full) {
      const __m128d in = Robust ? _mm_and_pd(valid, _mm_cmpgt_pd(t, zero)) : valid;
      cnt = _mm_add_pd(cnt, _mm_and_pd(in, one));
      ss = _mm_add_pd(ss, _mm_and_pd(in, _mm_mul_pd(d, d)));
      if (Robust) {
        const __m128d dp = _mm_and_pd(valid, _mm_mul_pd(t, _mm_sub_pd(one, _mm_mul_pd(five, a2))));
        const __m128d dux = _mm_mul_pd(dp, ux), duz = _mm_mul_pd(dp, uz);
        A0 = _mm_add_pd(A0, _mm_mul_pd(dux, ux));
        A1 = _mm_add_pd(A1, _mm_mul_pd(dux, uz));
        A2 = _mm_add_pd(A2, dux);
        A3 = _mm_add_pd(A3, _mm_mul_pd(duz, uz));
        A4 = _mm_add_pd(A4, duz);
        A5 = _mm_add_pd(A5, dp);
        const __m128d b2 = _mm_mul_pd(wd, wd);  // valid-masked through wd
        const __m128d bux = _mm_mul_pd(b2, ux), buz = _mm_mul_pd(b2, uz);
        B0 = _mm_add_pd(B0, _mm_mul_pd(bux, ux));
        B1 = _mm_add_pd(B1, _mm_mul_pd(bux, uz));
        B2 = _mm_add_pd(B2, bux);
        B3 = _mm_add_pd(B3, _mm_mul_pd(buz, uz));
        B4 = _mm_add_pd(B4, buz);
        B5 = _mm_add_pd(B5, b2);
      }
    }
  }
  Sums s;
  const __m128d Hv[6] = {H0, H1, H2, H3, H4, H5}, Av[6] = {A0, A1, A2, A3, A4, A5},
                Bv[6] = {B0, B1, B2, B3, B4, B5};
  for (int k = 0; k < 6; ++k) s.H[k] = hsum(Hv[k]), s.A[k] = hsum(Av[k]), s.B[k] = hsum(Bv[k]);
  s.g[0] = hsum(g0), s.g[1] = hsum(g1), s.g[2] = hsum(g2);
  s.cost = Robust ? tau * tau / 6.0 * hsum(cost) : hsum(cost);
  s.ss = hsum(ss);
  s.inliers = static_cast<std::size_t>(hsum(cnt));
  if (n % 2)
    addSums(s, accumulate<Robust, Full>(p + n - 1, 1, c, TukeyWeight::Biweight, tau, nullptr,
                                        w_out ? w_out + n - 1 : nullptr));
  return s;
}
#endif

Sums accumulateAny(bool robust, bool full, const Eigen::Vector2d* p, std::size_t n,
                   const Circle& c, TukeyWeight kind, double tau, const double* d_known,
                   double* w_out) {
#if defined(__SSE2__)
  if (!robust || kind == TukeyWeight::Biweight) {
    if (robust)
      return full ? accumulateSse2<true, true>(p, n, c, tau, w_out)
                  : accumulateSse2<true, false>(p, n, c, tau, w_out);
    return full ? accumulateSse2<false, true>(p, n, c, tau, w_out)
                : accumulateSse2<false, false>(p, n, c, tau, w_out);
  }
#endif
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

/// The fit state: circle, tau policy, and the result's fields.
class Fitter {
 public:
  Fitter(const Eigen::Vector2d* p, std::size_t n, const CircleFitOptions& o)
      : p_(p), n_(n), o_(o), s_(scratch()) {
    s_.d.resize(n);
  }

  /// Liu 2021 eq. (8) at c, floored; sets tau.
  void estimateSigma(const Circle& c) {
#if defined(__SSE2__)
    if (o_.geometric && o_.weight == TukeyWeight::Biweight) {
      // The SSE2 pass recomputes d (bit-identical), so d need not be kept.
      s_.a.resize(n_);
      absResidualsFloat(p_, n_, c, s_.a.data());
      sigma_ = medianOfAbs(s_.a);
      tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
      d_fresh_ = false;
      moved_ = 0;
      ++sigma_updates_;
      return;
    }
#endif
    residuals(p_, n_, c, s_.d.data());
    sigma_ = medianSigma(s_.d.data(), n_, s_.a);
    tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
    d_fresh_ = true;
    moved_ = 0;
    ++sigma_updates_;
  }

  /// Sigma (hence tau) is re-estimated in the first kSigmaUpdates iterations, then frozen.
  /// The fixed point stays the self-consistent one of eq. (6)-(8): at convergence, if the
  /// circle moved enough since the last estimate to change the median by more than
  /// eps = tolerance r / (sigma / sqrt(n)) relative (the estimate moves by about eps
  /// times its standard error when tau changes by eps relative), sigma is
  /// re-estimated and the iteration continues. |d_i| moves by at most |dc| + |dr|, and so
  /// does their median.
  bool sigmaIsConsistent(const Circle& c) {
    // Floored at 1e-6: the median is taken in float (rounding ~6e-8 relative).
    const double eps = std::max(1e-6, o_.tolerance * std::abs(c.r) *
                                          std::sqrt(double(n_)) / std::max(sigma_, 1e-300));
    if (moved_ / 0.6745 <= eps * sigma_) return true;
    const double old = sigma_;
    estimateSigma(c);
    return std::abs(sigma_ - old) <= eps * std::max(old, 1e-300);
  }

  void noteMove(const Circle& a, const Circle& b) {
    moved_ += std::hypot(a.x - b.x, a.z - b.z) + std::abs(a.r - b.r);
  }

  const Eigen::Vector2d* p_;
  std::size_t n_;
  const CircleFitOptions& o_;
  Scratch& s_;
  double sigma_ = 0, tau_ = 0, moved_ = 0;
  bool d_fresh_ = false;
  int sigma_updates_ = 0;
};

constexpr int kSigmaUpdates = 3;

CircleFit fitFrom(const Eigen::Vector2d* p, std::size_t n, Circle c, const CircleFitOptions& o) {
  Fitter f(p, n, o);
  Scratch& ws = f.s_;
  int iterations = 0;
  bool converged = !o.robust && !o.geometric;  // a closed-form fit is converged by definition
  if (o.robust && !o.geometric) {
    // Liu 2021 eq. (6)-(8): reweighted algebraic fits.
    ws.w.resize(n);
    for (; iterations < o.max_iterations; ++iterations) {
      if (iterations < kSigmaUpdates) {
        f.estimateSigma(c);
      } else {
        residuals(p, n, c, ws.d.data());
      }
      std::size_t positive = 0;
      for (std::size_t i = 0; i < n; ++i) {
        ws.w[i] = tukeyWeight(o.weight, ws.d[i], f.tau_);
        positive += ws.w[i] > 0;
      }
      if (positive < 3) break;
      Circle next;
      try {
        next = algebraicFit(p, n, o.start, ws.w.data());
      } catch (const DegenerateData&) {
        break;  // the weighted core became degenerate: keep the last good circle
      }
      const double change = relChange(next, c);
      f.noteMove(next, c);
      c = next;
      if (change < o.tolerance && f.sigmaIsConsistent(c)) {
        converged = true;
        ++iterations;
        break;
      }
    }
  }
  // The result's fields come from the pass at the final circle, or at the circle before
  // the last step when that step was below the tolerance (its effect on weights, RMS and
  // covariance is of that order).
  CircleFit out;
  out.weights.resize(n);
  Sums last;
  bool have_last = false;
  if (o.geometric) {
    // Geometric IRLS: each iteration is one pass (residuals, weights, normal equations)
    // and a 3x3 solve. Once sigma is frozen the step is Newton's on sum rho(d) (A =
    // sum psi' J J^T: quadratic convergence near the optimum) when A is positive definite
    // and the step is not wild, else the IRLS (Gauss-Newton on sum w d^2) step. A step that
    // increases the objective (same tau) is halved.
    bool have_prev = false;
    double prev_cost = 0;
    Circle prev = c;
    Eigen::Vector3d last_step = Eigen::Vector3d::Zero();
    int halvings = 0;
    if (o.robust && o.max_iterations > 0) f.estimateSigma(c);
    for (; iterations < o.max_iterations; ++iterations) {
      const double* dk = f.d_fresh_ ? ws.d.data() : nullptr;
      f.d_fresh_ = false;
      const bool newton = o.robust && f.sigma_updates_ >= kSigmaUpdates;
      const bool full = newton || !o.robust;
      Sums s = accumulateAny(o.robust, full, p, n, c, o.weight, f.tau_, dk, out.weights.data());
      if (have_prev && s.cost > prev_cost * (1 + 1e-12) + 1e-300 && halvings < 30) {
        // The last step went uphill: back off halfway along it.
        ++halvings;
        last_step *= 0.5;
        c = Circle{prev.x + last_step(0), prev.z + last_step(1), prev.r + last_step(2)};
        continue;
      }
      halvings = 0;
      Eigen::Vector3d step;
      bool ok = solveStep(s.H, s.g, step);
      if (newton) {
        Eigen::Vector3d nstep;
        if (solveStep(s.A, s.g, nstep) && (!ok || nstep.norm() <= 3 * step.norm() + 1e-300)) {
          step = nstep;
          ok = true;
        }
      }
      if (!ok) break;
      prev = c;
      prev_cost = s.cost;
      have_prev = true;
      last_step = step;
      c = Circle{c.x + step(0), c.z + step(1), c.r + step(2)};
      f.noteMove(c, prev);
      const double change = relChange(c, prev);
      if (change < o.tolerance) {
        const double tau = f.tau_;
        if (!o.robust || f.sigmaIsConsistent(c)) {
          converged = true;
          ++iterations;
          if (full && f.tau_ == tau) {
            last = s;
            have_last = true;
          }
          break;
        }
        have_prev = false;  // tau changed: objectives are not comparable
      } else if (o.robust && f.sigma_updates_ < kSigmaUpdates) {
        f.estimateSigma(c);
        have_prev = false;
      }
    }
  }
  out.circle = c;
  if (o.robust && f.sigma_updates_ == 0) f.estimateSigma(c);
  if (!have_last)
    last = accumulateAny(o.robust, true, p, n, c, o.weight, f.tau_, nullptr, out.weights.data());
  const Sums& s = last;
  out.inliers = o.robust ? static_cast<std::size_t>(std::count_if(
                               out.weights.begin(), out.weights.end(), [](double x) { return x > 0; }))
                         : n;
  const double m = static_cast<double>(out.inliers);
  out.rms = s.inliers > 0 ? std::sqrt(s.ss / double(s.inliers)) : 0.0;
  const double dof = m > 3 ? m / (m - 3) : 1.0;
  if (!o.robust) {
    std::fill(out.weights.begin(), out.weights.end(), 1.0);
    out.sigma = m > 3 ? std::sqrt(s.ss / (m - 3)) : 0.0;
    Eigen::LDLT<Eigen::Matrix3d> ldlt(toMatrix(s.H));
    if (ldlt.info() == Eigen::Success && ldlt.isPositive())
      out.covariance = out.sigma * out.sigma * ldlt.solve(Eigen::Matrix3d::Identity());
  } else {
    out.sigma = f.sigma_;
    Eigen::LLT<Eigen::Matrix3d> llt(toMatrix(s.A));
    Eigen::Matrix3d cov = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
    if (llt.info() == Eigen::Success) {
      const Eigen::Matrix3d Ai = llt.solve(Eigen::Matrix3d::Identity());
      cov = dof * Ai * toMatrix(s.B) * Ai;
    }
    if (!cov.allFinite()) {
      // Too few points in the Tukey core for the sandwich: sigma^2 (J^T W J)^-1.
      Eigen::LDLT<Eigen::Matrix3d> ldlt(toMatrix(s.H));
      cov = f.sigma_ * f.sigma_ * ldlt.solve(Eigen::Matrix3d::Identity());
    }
    if (cov.allFinite()) out.covariance = 0.5 * (cov + cov.transpose());
  }
  out.iterations = iterations;
  out.converged = converged;
  return out;
}

}  // namespace

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  return fitFrom(points.data(), points.size(),
                 algebraicFit(points.data(), points.size(), options.start, nullptr), options);
}

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const Circle& initial,
                    const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  if (!std::isfinite(initial.x) || !std::isfinite(initial.z) || !(initial.r > 0) ||
      !std::isfinite(initial.r))
    throw InvalidInput("circle fit: initial circle (" + std::to_string(initial.x) + ", " +
                       std::to_string(initial.z) + ", r " + std::to_string(initial.r) +
                       ") is not a finite circle with r > 0");
  return fitFrom(points.data(), points.size(), initial, options);
}

}  // namespace spherecal
