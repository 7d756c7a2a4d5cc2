// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Private to the geometry room: what the circle fit's translation units share
/// (circle_fit.cpp: checks and the warm start; circle_irls.cpp: the IRLS driver; algebraic_fit.cpp: Kasa/Taubin/Hyper;
/// order_statistics.cpp: the median of eq. 8; circle_passes.cpp: the vectorized passes).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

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

namespace spherecal {
namespace circle_detail {

/// DegenerateData (fewer than 3) or InvalidInput (a non-finite point, named by index).
void checkPoints(const std::vector<Eigen::Vector2d>& points);
[[noreturn]] void throwCollinear(std::size_t n);

/// The algebraic fits on n points with optional weights (nullptr: all 1); weights are
/// assumed valid (finite, >= 0).
Circle algebraicFit(const Eigen::Vector2d* p, std::size_t n, AlgebraicFit method, const double* weights);

/// Liu 2021 eq. (8) from |d| already in buf (non-negative, finite): median / 0.6745.
/// `guess` > 0: a value believed near the median (order_statistics.cpp).
double medianOfAbs(float* buf, std::size_t n, double guess = 0, double spread = 1.2);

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
Eigen::Matrix3d toMatrix(const double* M);
/// One pass at c (circle_passes.cpp): robust = Tukey weights with tau, else w = 1;
/// d_known: the residuals at c already; full: also A, B and the weights into w_out;
/// rho_in: |p_i - c| already known; absd_out: float |d_i| for sigma at this circle.
Sums accumulateAny(bool robust, bool full, const Eigen::Vector2d* p, std::size_t n, const Circle& c,
                   TukeyWeight kind, double tau, const double* d_known, double* w_out,
                   const double* rho_in = nullptr, float* absd_out = nullptr);
/// tukeyWeight of each residual into w; returns the number of positive weights.
std::size_t tukeyWeightsOf(TukeyWeight kind, const double* d, std::size_t n, double tau, double* w);
/// float(|d_i|) into a and |p_i - c| into rho (q: x, z interleaved).
void absResidualsFloatOf(const double* q, std::size_t n, const Circle& c, float* a, double* rho);
/// float(|d_i|) into a.
void absToFloatOf(const double* d, std::size_t n, float* a);
/// Geometric distances of all points into d.
void residualsOf(const double* q, std::size_t n, const Circle& c, double* d);
double relChange(const Circle& a, const Circle& b);
/// Solve M x = -g for symmetric M; false if M is not positive definite.
bool solveStep(const double* M, const double* g, Eigen::Vector3d& step);

/// The fit from circle c (circle_irls.cpp): the IRLS of `o` and the result's fields; `warm`:
/// c is a converged fit of a decimated subset (fitCircle's warm start), close enough for
/// Newton steps from the first pass, and its sigma starts the iteration.
CircleFit fitFrom(const Eigen::Vector2d* p, std::size_t n, Circle c, const CircleFitOptions& o,
                  const CircleFit* warm = nullptr);

}  // namespace circle_detail
}  // namespace spherecal
