// SPDX-License-Identifier: BSD-3-Clause
// Order statistics for the robust scale (Liu 2021 eq. 8): exact medians of |d| by radix
// selection and bracketing, vectorized.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "circle_fit_internal.h"
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
#include <immintrin.h>
#endif

namespace spherecal {
namespace {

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
/// the memory form of the compress is microcoded on some cores), with AVX2 eight.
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
/// With AVX2 eight at a time: the lanes' mask picks a permutation that moves the selected
/// lanes, in order, to the front (kCompress8), then one store. The same values in the same
/// order as the scalar loop (the median needs only the values). Measured (callgrind, which
/// has no AVX-512, 2026-12-24: `batch` of 20 x 30 paper profiles): medianOfAbs 106 M -> 46 M.
struct Compress8 {
  alignas(32) std::uint32_t lane[256][8];
};
constexpr Compress8 makeCompress8() {
  Compress8 t{};
  for (unsigned m = 0; m < 256; ++m) {
    unsigned k = 0;
    for (unsigned j = 0; j < 8; ++j)
      if (m & (1u << j)) t.lane[m][k++] = j;
    for (; k < 8; ++k) t.lane[m][k] = 0;
  }
  return t;
}
constexpr Compress8 kCompress8 = makeCompress8();
__attribute__((target("avx2,popcnt"))) std::size_t compactRange256(const float* v, std::size_t n, float a,
                                                                   float b, float* out) {
  const __m256 va = _mm256_set1_ps(a), vb = _mm256_set1_ps(b);
  std::size_t m = 0, i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 x = _mm256_loadu_ps(v + i);
    const int k = _mm256_movemask_ps(_mm256_and_ps(_mm256_cmp_ps(x, va, _CMP_GE_OQ), _mm256_cmp_ps(x, vb, _CMP_LT_OQ)));
    const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompress8.lane[k]));
    _mm256_storeu_ps(out + m, _mm256_permutevar8x32_ps(x, perm));
    m += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(k)));
  }
  return m + compactRangeScalar(v + i, n - i, a, b, out + m);
}
#endif
std::size_t compactRange(const float* v, std::size_t n, float a, float b, float* out) {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(SPHERECAL_NO_CLONES)
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
  if (avx512) return compactRange512(v, n, a, b, out);
  if (avx2) return compactRange256(v, n, a, b, out);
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

}  // namespace

namespace circle_detail {

/// Liu 2021 eq. (8) from |d| already in buf (non-negative, finite): median / 0.6745, the
/// median being the middle value, or the mean of the two middle values for even n.
/// `guess` > 0, a value believed near the median (the previous iteration's): when the
/// ranks sought lie in [guess / spread, spread guess), two vectorized counting passes and a
/// selection among the few values in that bracket find them; otherwise (or guess = 0)
/// radix selection over all values. The same value either way.
double medianOfAbs(float* buf, std::size_t n, double guess, double spread) {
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

}  // namespace circle_detail
}  // namespace spherecal
