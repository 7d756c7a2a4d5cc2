// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Circle fits in the laser plane (scanner XOZ): algebraic starts, Tukey IRLS
/// (Liu 2021 eq. 4-8), geometric refinement, and the covariance of (x_c, z_c, r).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "spherecal/types.h"

namespace spherecal {

/// A circle in the laser plane: centre (x, z) and radius r, in the points' units.
struct Circle {
  double x = 0, z = 0, r = 0;
};

/// Tukey weight functions. PaperCubic is Liu 2021 eq. (7) as printed, (1-(|d|/tau)^3)^3;
/// Biweight is the classical Tukey biweight (1-(d/tau)^2)^2. Both are 0 for |d| >= tau.
enum class TukeyWeight { PaperCubic, Biweight };
double tukeyWeight(TukeyWeight kind, double residual, double tau);
/// d w / d residual (0 outside (-tau, tau)); used for the M-estimator covariance.
double tukeyWeightDerivative(TukeyWeight kind, double residual, double tau);
/// Liu 2021 eq. (8): median|d| / 0.6745. `residuals` is reordered. 0 for an empty input.
double robustSigma(std::vector<double>& residuals);

enum class AlgebraicFit { Kasa, Taubin, Hyper };

struct CircleFitOptions {
  AlgebraicFit start = AlgebraicFit::Hyper;
  bool robust = true;                      ///< Tukey IRLS after the algebraic start
  TukeyWeight weight = TukeyWeight::Biweight;
  double tuning = 2.0;                     ///< tau = tuning * sigma (Liu 2021: 2)
  int max_iterations = 50;
  /// Relative change of (x, z, r) to stop. The statistical error is ~1e-4 r; the last
  /// (Newton / Gauss-Newton) step after a change this small leaves ~1e-9 r or less.
  double tolerance = 1e-6;
  bool geometric = true;                   ///< finish with a weighted geometric (LM) fit
  /// Floor of sigma relative to the radius: noise-free data give median|d| ~ 1e-16 r, and
  /// tau = c * sigma must not collapse to 0 (division, all weights 0).
  double sigma_floor = 1e-10;
};

/// The value returned by fitCircle.
struct CircleFit {
  Circle circle;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< of (x, z, r)
  std::vector<double> weights;   ///< per input point, in [0, 1]
  std::size_t inliers = 0;       ///< points with weight > 0
  double rms = 0;                ///< RMS geometric distance of the inliers
  double sigma = 0;              ///< robust noise estimate (eq. 8) of the last iteration
  int iterations = 0;
  bool converged = false;
};

/// Fit a circle to points (x, z).
///
/// Stages: the algebraic start (options.start), then
/// - robust && !geometric: Tukey IRLS of the algebraic cost, Liu 2021 eq. (6)-(8): each
///   iteration re-estimates sigma = median|d|/0.6745, tau = tuning * sigma, and solves the
///   weighted algebraic fit (with start = Kasa this is the paper's algorithm exactly);
/// - geometric: Gauss-Newton/LM on sum w_i d_i^2 (d_i = |p_i - c| - r), with Tukey weights
///   re-estimated every iteration when robust (an IRLS M-estimator), unit weights otherwise.
/// Covariance of (x, z, r): unweighted, sigma^2 (J^T J)^-1 with the geometric Jacobian and
/// sigma^2 = sum d^2 / (n - 3); Tukey-weighted, the M-estimator sandwich
/// n/(n-3) A^-1 B A^-1, A = sum psi'(d_i) J_i J_i^T, B = sum psi(d_i)^2 J_i J_i^T,
/// psi(d) = w(d) d (it reduces to sigma^2 (J^T W J)^-1 for 0/1 weights).
/// Thread-safe (no state). \throws DegenerateData for fewer than 3 points, or
/// collinear/coincident points; InvalidInput for a non-finite point or bad options.
CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options = {});
/// Same, starting from `initial` instead of an algebraic fit (used by the SAC model).
CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const Circle& initial,
                    const CircleFitOptions& options);
/// fitCircle(points, options) at several tolerances on the same points, sharing the warm
/// start it makes (a fit of every k-th point at tolerance max(tolerance, 1e-4)): a coarse fit
/// followed by a fine one (fitProfile's shortcut) fits the subset once. fit(t) returns and
/// throws exactly what fitCircle(points, options with tolerance t) does. `points` must outlive
/// the object; not thread-safe (one per thread, as it is one per profile).
class CircleFitSeries final {
public:
  CircleFitSeries(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options)
      : points_(points), options_(options) {}
  CircleFit fit(double tolerance);

private:
  const std::vector<Eigen::Vector2d>& points_;
  CircleFitOptions options_;
  double warm_tolerance_ = -1;  // the warm start's tolerance; < 0: not tried yet
  bool warm_ok_ = false;
  CircleFit warm_;
};
/// Geometric distances |p_i - c| - r (signed: > 0 outside).
std::vector<double> circleResiduals(const std::vector<Eigen::Vector2d>& points, const Circle& c);

/// Algebraic fits, optionally weighted (weights.size() == points.size() or empty):
/// Kasa (Liu 2021 eq. 4), Taubin, and Hyper (Al-Sharadqah & Chernov 2009, unbiased to
/// second order), solved on centred and scaled data. \throws DegenerateData (collinear,
/// fewer than 3 points with weight > 0).
Circle fitCircleAlgebraic(const std::vector<Eigen::Vector2d>& points, AlgebraicFit method,
                          const std::vector<double>& weights = {});

}  // namespace spherecal
