// SPDX-License-Identifier: BSD-3-Clause
// Tukey weights (Liu 2021 eq. 7, and the classical biweight) and the robust scale (eq. 8).
#include <algorithm>
#include <cmath>

#include "spherecal/geometry/circle_fit.h"
#include "spherecal/geometry/so3.h"  // median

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
  return median(residuals) / 0.6745;  // Liu 2021 eq. (8)
}

}  // namespace spherecal
