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

enum class AlgebraicFit { Kasa, Taubin, Hyper };

struct CircleFitOptions {
  AlgebraicFit start = AlgebraicFit::Hyper;
  bool robust = true;                      ///< Tukey IRLS after the algebraic start
  TukeyWeight weight = TukeyWeight::Biweight;
  double tuning = 2.0;                     ///< tau = tuning * sigma (Liu 2021: 2)
  int max_iterations = 50;
  double tolerance = 1e-9;                 ///< relative change of (x, z, r) to stop
  bool geometric = true;                   ///< finish with a weighted geometric (LM) fit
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

/// Fit a circle to points (x, z). \throws DegenerateData for fewer than 3 points, or
/// collinear/coincident points.
CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options = {});

/// Algebraic fits, optionally weighted (weights.size() == points.size() or empty).
Circle fitCircleAlgebraic(const std::vector<Eigen::Vector2d>& points, AlgebraicFit method,
                          const std::vector<double>& weights = {});

}  // namespace spherecal
