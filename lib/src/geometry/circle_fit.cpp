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

// The passes over the points are plain loops marked `omp simd` (-fopenmp-simd: no OpenMP
// runtime) and compiled with -fno-trapping-math -fno-math-errno (lib/CMakeLists.txt) so
// that sqrt and the masked divisions vectorize; on x86-64 with GCC or Clang each is built
// for AVX-512, AVX2 + FMA and the baseline and chosen at load time. Results agree across
// these builds to rounding (the lanes split the sums differently; FMA rounds once).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
#define SPHERECAL_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define SPHERECAL_CLONES
#endif
#define SPHERECAL_INLINE inline __attribute__((always_inline))
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
#include <immintrin.h>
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

SPHERECAL_CLONES double sumOfSelfDifferences(const double* q, std::size_t m) {
  double bad = 0;
#pragma omp simd reduction(+ : bad)
  for (std::size_t k = 0; k < m; ++k) bad += q[k] - q[k];
  return bad;
}

void checkPoints(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3)
    throw DegenerateData("circle fit: " + std::to_string(points.size()) +
                         " points, need at least 3");
  // v - v is 0 for a finite v and NaN for inf/NaN: one vectorized sum over all
  // coordinates tells whether any is not finite; only then is the culprit searched.
  const double bad = sumOfSelfDifferences(points.data()->data(), 2 * points.size());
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
  std::vector<double> d, w, rho;
  std::vector<float> a;
};
/// At least n entries; grows only, so alternating sizes (warm subset, all points) do not
/// refill the buffer on every call.
template <typename T>
void grow(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}


/// The k-th smallest (0-based) of n non-negative floats, whose bit patterns order as their
/// values: radix selection on the exponent, then the mantissa's top 8 bits, ... (counting
/// and compaction passes, no data-dependent branches), std::nth_element on the last few
/// candidates. Exactly the value nth_element would put at k.
float selectNonNegative(const float* v, std::size_t n, std::size_t k) {
  thread_local std::vector<std::uint32_t> cur, next;
  if (cur.size() < n) cur.resize(n), next.resize(n);  // grow only: no refill per call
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

/// The number of v_i below `hi` and the largest of them (0 if none).
SPHERECAL_CLONES float largestBelow(const float* v, std::size_t n, float hi,
                                    std::size_t& below) {
  float lo = 0.0f;
  std::uint32_t count = 0;
#pragma omp simd reduction(max : lo) reduction(+ : count)
  for (std::size_t i = 0; i < n; ++i) {
    const bool b = v[i] < hi;
    count += b ? 1u : 0u;
    lo = std::max(lo, b ? v[i] : 0.0f);
  }
  below = count;
  return lo;
}

/// The v_i in [a, b), in order, into out (room for n + 16 values); returns their number.
/// Branch-free; with AVX-512 sixteen at a time (compress in a register, then one store:
/// the memory form of the compress is microcoded on some cores).
std::size_t compactRangeScalar(const float* v, std::size_t n, float a, float b, float* out) {
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    out[m] = v[i];
    m += static_cast<std::size_t>((v[i] >= a) & (v[i] < b));
  }
  return m;
}
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
__attribute__((target("avx512f"))) std::size_t compactRange512(const float* v, std::size_t n,
                                                               float a, float b, float* out) {
  const __m512 va = _mm512_set1_ps(a), vb = _mm512_set1_ps(b);
  std::size_t m = 0, i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m512 x = _mm512_loadu_ps(v + i);
    const __mmask16 k = static_cast<__mmask16>(_mm512_cmp_ps_mask(x, va, _CMP_GE_OQ) &
                                               _mm512_cmp_ps_mask(x, vb, _CMP_LT_OQ));
    _mm512_storeu_ps(out + m, _mm512_maskz_compress_ps(k, x));
    m += static_cast<std::size_t>(__builtin_popcount(k));
  }
  return m + compactRangeScalar(v + i, n - i, a, b, out + m);
}
#endif
std::size_t compactRange(const float* v, std::size_t n, float a, float b, float* out) {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  if (avx512) return compactRange512(v, n, a, b, out);
#endif
  return compactRangeScalar(v, n, a, b, out);
}

/// The numbers of v_i below a and below b.
SPHERECAL_CLONES void countBelow(const float* v, std::size_t n, float a, float b,
                                 std::size_t& below_a, std::size_t& below_b) {
  std::uint32_t ca = 0, cb = 0;
#pragma omp simd reduction(+ : ca, cb)
  for (std::size_t i = 0; i < n; ++i) {
    ca += v[i] < a ? 1u : 0u;
    cb += v[i] < b ? 1u : 0u;
  }
  below_a = ca;
  below_b = cb;
}

/// Liu 2021 eq. (8) from |d| already in buf (non-negative, finite): median / 0.6745, the
/// median being the middle value, or the mean of the two middle values for even n.
/// `guess` > 0, a value believed near the median (the previous iteration's): when the
/// ranks sought lie in [guess / spread, spread guess), two vectorized counting passes and a
/// selection among the few values in that bracket find them; otherwise (or guess = 0)
/// radix selection over all values. The same value either way.
double medianOfAbs(float* buf, std::size_t n, double guess = 0, double spread = 1.2) {
  const std::size_t mid = n / 2;
  const std::size_t first = n % 2 == 0 ? mid - 1 : mid;  // lowest rank needed
  if (guess > 0 && n >= 64) {
    const float a = static_cast<float>(guess / spread), b = static_cast<float>(guess * spread);
    std::size_t below_a = 0, below_b = 0;
    countBelow(buf, n, a, b, below_a, below_b);
    if (below_a <= first && mid < below_b) {
      thread_local std::vector<float> cand;
      if (cand.size() < n + 16) cand.resize(n + 16);
      const std::size_t m = compactRange(buf, n, a, b, cand.data());
      const std::size_t k = mid - below_a;  // m == below_b - below_a
      std::nth_element(cand.begin(), cand.begin() + k, cand.begin() + m);
      double med = cand[k];
      if (n % 2 == 0) med = 0.5 * (med + *std::max_element(cand.begin(), cand.begin() + k));
      return med / 0.6745;
    }
  }
  float hi;
  if (n < 256) {  // few values: introselection beats the radix passes' fixed costs
    std::nth_element(buf, buf + mid, buf + n);
    hi = buf[mid];
  } else {
    hi = selectNonNegative(buf, n, mid);
  }
  double med = hi;
  if (n % 2 == 0) {
    // Rank mid - 1: hi itself when fewer than mid values are below it (a tie), else the
    // largest value below it.
    std::size_t below = 0;
    const float lo = largestBelow(buf, n, hi, below);
    med = 0.5 * (med + (below < mid ? hi : lo));
  }
  return med / 0.6745;
}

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

Sums accumulateAny(bool robust, bool full, const Eigen::Vector2d* p, std::size_t n,
                   const Circle& c, TukeyWeight kind, double tau, const double* d_known,
                   double* w_out, const double* rho_in = nullptr, float* absd_out = nullptr) {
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

/// Solve M x = -g for symmetric M; false if M is not positive definite.
bool solveStep(const double* M, const double* g, Eigen::Vector3d& step) {
  Eigen::LLT<Eigen::Matrix3d> llt(toMatrix(M));
  if (llt.info() != Eigen::Success) return false;
  step = -llt.solve(Eigen::Vector3d(g[0], g[1], g[2]));
  return step.allFinite();
}

/// Sigma (eq. 8) is re-estimated in the first kSigmaUpdates iterations, then frozen and
/// checked at convergence (Fitter::sigmaIsConsistent).
constexpr int kSigmaUpdates = 3;
/// Sigma's self-consistency at convergence, relative to the tolerance's own scale: tau
/// then changes the estimate by about kConsistency * tolerance * r * (the estimate's
/// standard error in units of sigma / sqrt(n), ~1-3 on arcs). 1.0 let two runs on the same
/// points in another order (other warm-start subsets) differ by ~3 tolerance * r; 0.1
/// keeps them within one tolerance for ~0.3 more passes and 0.6 more medians per fit
/// (measured over 200 arcs of 800 points, 5 % spikes).
constexpr double kConsistency = 0.1;
/// The fit state: circle, tau policy, and the result's fields.
class Fitter {
 public:
  Fitter(const Eigen::Vector2d* p, std::size_t n, const CircleFitOptions& o)
      : p_(p), n_(n), o_(o), s_(scratch()) {
    grow(s_.d, n);
  }

  /// Liu 2021 eq. (8) at c, floored; sets tau.
  void estimateSigma(const Circle& c) {
    if (o_.geometric && o_.weight == TukeyWeight::Biweight) {
      // The vector pass recomputes d from rho, so d need not be kept.
      grow(s_.a, n_);
      grow(s_.rho, n_);
      absResidualsFloat(p_->data(), n_, c, s_.a.data(), s_.rho.data());
      rho_at_ = c;
      rho_valid_ = true;
      absd_valid_ = false;
      sigma_ = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
      tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
      d_fresh_ = false;
      moved_ = 0;
      ++sigma_updates_;
      return;
    }
    residuals(p_->data(), n_, c, s_.d.data());
    grow(s_.a, n_);
    absToFloat(s_.d.data(), n_, s_.a.data());
    absd_valid_ = false;
    sigma_ = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
    tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
    d_fresh_ = true;
    moved_ = 0;
    ++sigma_updates_;
  }

  /// How far the last sigma may be from the next median, as a factor (it only narrows the
  /// selection; a miss falls back to selecting over all values): in the first iterations
  /// (or from the warm subset's 100 points, ~10 % standard error) sigma moves by tens of
  /// percent; once frozen, a new estimate is a consistency check that passes only within
  /// 0.1 % - 3 % (kConsistency), so 5 % nearly always holds and leaves ~1/4 of the
  /// candidates (measured: 34 instead of ~130 of 800 with 5 % spikes).
  double guessSpread() const { return sigma_updates_ >= kSigmaUpdates ? 1.05 : 1.2; }

  /// The pass at c: with rho from the residual pass at the same circle when there was one
  /// (no second sqrt), and for the robust full pass |d| kept for sigmaIsConsistent.
  Sums pass(bool full, const Circle& c, const double* d_known, double* w_out) {
    const bool same = rho_valid_ && c.x == rho_at_.x && c.z == rho_at_.z && c.r == rho_at_.r;
    const bool keep = o_.robust && full && o_.geometric && o_.weight == TukeyWeight::Biweight;
    if (keep) grow(s_.a, n_);
    Sums s = accumulateAny(o_.robust, full, p_, n_, c, o_.weight, tau_, d_known, w_out,
                           same ? s_.rho.data() : nullptr, keep ? s_.a.data() : nullptr);
    absd_valid_ = keep;
    if (keep) absd_at_ = c;
    return s;
  }

  /// Sigma (hence tau) is re-estimated in the first kSigmaUpdates iterations, then frozen.
  /// The fixed point stays the self-consistent one of eq. (6)-(8): at convergence, if the
  /// circle moved enough since the last estimate to change the median by more than
  /// eps = kConsistency tolerance r / (sigma / sqrt(n)) relative (the estimate moves by
  /// about eps times its standard error when tau changes by eps relative), sigma is
  /// re-estimated and the iteration continues. |d_i| moves by at most |dc| + |dr|, and so
  /// does their median.
  bool sigmaIsConsistent(const Circle& c) {
    // Floored at 1e-6: the median is taken in float (rounding ~6e-8 relative).
    const double eps = std::max(1e-6, kConsistency * o_.tolerance * std::abs(c.r) *
                                          std::sqrt(double(n_)) / std::max(sigma_, 1e-300));
    if (moved_ / 0.6745 <= eps * sigma_) return true;
    if (absd_valid_) {
      // The last full pass left |d| at its circle: sigma there, and |d_i| at c differ
      // from those by at most the move since, which bounds the median's change too.
      const double there = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
      const double gap = std::hypot(c.x - absd_at_.x, c.z - absd_at_.z) + std::abs(c.r - absd_at_.r);
      if (std::abs(there - sigma_) + gap / 0.6745 <= eps * sigma_) return true;
    }
    const double old = sigma_, old_tau = tau_;
    estimateSigma(c);
    if (!(std::abs(sigma_ - old) <= eps * std::max(old, 1e-300))) return false;
    // Consistent: keep the sigma the last iteration used, so that its pass (weights,
    // covariance) describes the reported fit and need not be repeated.
    sigma_ = old;
    tau_ = old_tau;
    return true;
  }

  void noteMove(const Circle& a, const Circle& b) {
    moved_ += std::hypot(a.x - b.x, a.z - b.z) + std::abs(a.r - b.r);
  }

  const Eigen::Vector2d* p_;
  std::size_t n_;
  const CircleFitOptions& o_;
  Scratch& s_;
  double sigma_ = 0, tau_ = 0, moved_ = 0;
  Circle rho_at_, absd_at_;  // where s_.rho and the |d| in s_.a were taken
  bool rho_valid_ = false, absd_valid_ = false;
  bool d_fresh_ = false;
  int sigma_updates_ = 0;
};



/// `warm`: c is a converged fit of a decimated subset (fitCircle's warm start), close
/// enough for Newton steps from the first pass.
CircleFit fitFrom(const Eigen::Vector2d* p, std::size_t n, Circle c, const CircleFitOptions& o,
                  const CircleFit* warm = nullptr) {
  Fitter f(p, n, o);
  if (warm) {
    // The subset's sigma for the first (Newton) step only: the subset's circle is still a
    // fraction of sigma away, which inflates median|d| by a few percent, more than the
    // consistency check allows. Sigma on all points follows at the circle after that step.
    f.sigma_ = warm->sigma;
    f.tau_ = o.tuning * std::max(f.sigma_, o.sigma_floor * std::abs(c.r));
    f.sigma_updates_ = kSigmaUpdates - 1;
  }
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
        residuals(p->data(), n, c, ws.d.data());
      }
      if (tukeyWeights(o.weight, ws.d.data(), n, f.tau_, ws.w.data()) < 3) break;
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
    if (o.robust && o.max_iterations > 0 && !warm) f.estimateSigma(c);
    for (; iterations < o.max_iterations; ++iterations) {
      const double* dk = f.d_fresh_ ? ws.d.data() : nullptr;
      f.d_fresh_ = false;
      const bool newton = o.robust && (f.sigma_updates_ >= kSigmaUpdates || warm);
      const bool full = newton || !o.robust;
      Sums s = f.pass(full, c, dk, out.weights.data());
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
  // The pass counts the points with weight > 0 (a point at the centre has weight 0).
  out.inliers = o.robust ? s.inliers : n;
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

namespace {

/// The warm start: a fit of every k-th point only (about kWarmPoints of them) brings the
/// circle and sigma to within a few standard errors of the full fit at a fraction of the
/// cost; the iteration on all points then needs only its last (Newton) steps. The estimator
/// is unchanged: the fixed point, sigma's self-consistency (eq. 8 on all points) and the
/// tolerance are those of the full data. Measured (bench/results/fit.md): 800-point arcs
/// with 5 % spikes, results within 1e-9 r of the cold start, 3 passes over all points
/// instead of ~7.
constexpr std::size_t kWarmPoints = 100;
constexpr double kWarmTolerance = 1e-4;  // ~ the subset's own statistical error, relative

bool warmFit(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& o,
             CircleFit& warm) {
  const std::size_t n = points.size();
  if (!o.robust || !o.geometric || o.max_iterations == 0 || n < 4 * kWarmPoints) return false;
  const std::size_t stride = n / kWarmPoints;
  thread_local std::vector<Eigen::Vector2d> sub;
  sub.clear();
  for (std::size_t i = stride / 2; i < n; i += stride) sub.push_back(points[i]);
  CircleFitOptions wo = o;
  wo.tolerance = std::max(o.tolerance, kWarmTolerance);
  try {
    warm = fitFrom(sub.data(), sub.size(), algebraicFit(sub.data(), sub.size(), o.start, nullptr),
                   wo);
  } catch (const DegenerateData&) {
    return false;  // the subset is degenerate: start from all points
  }
  return warm.converged && 2 * warm.inliers >= sub.size();
}

}  // namespace

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  CircleFit warm;
  if (warmFit(points, options, warm))
    return fitFrom(points.data(), points.size(), warm.circle, options, &warm);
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
