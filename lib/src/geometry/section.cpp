// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/geometry/section.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "spherecal/error.h"

namespace spherecal {

namespace {
}  // namespace

SectionCenter sectionToSphereCenter(const CircleFit& fit, double sphere_radius, Side side) {
  if (side != Side::Plus && side != Side::Minus)
    throw InvalidInput("section to sphere centre: side " + std::to_string(static_cast<int>(side)) +
                       ", expected +1 (+y) or -1 (-y)");
  if (!(sphere_radius > 0) || !std::isfinite(sphere_radius))
    throw DegenerateData("section to sphere centre: sphere radius " + formatNumber(sphere_radius, "%.4g") +
                         ", expected > 0");
  const Circle& c = fit.circle;
  if (!(c.r > 0) || !std::isfinite(c.r) || !std::isfinite(c.x) || !std::isfinite(c.z))
    throw DegenerateData("section to sphere centre: section circle (" + formatNumber(c.x, "%.4g") + ", " +
                         formatNumber(c.z, "%.4g") + ", r " + formatNumber(c.r, "%.4g") + ") is not a finite circle");
  const double R = sphere_radius;
  const double var_r = std::max(fit.covariance(2, 2), 0.0);
  const double sigma_r = std::sqrt(var_r);
  SectionCenter out;
  const double excess = c.r - R;
  // r above R is allowed within 3 sigma_r (plus rounding) and clipped to the equator.
  if (excess > 3.0 * sigma_r + 1e-12 * R) {
    throw DegenerateData("section radius " + formatNumber(c.r, "%.4g") + " mm exceeds sphere radius " + formatNumber(R, "%.4g") +
                         " mm by " +
                         (sigma_r > 0 ? formatNumber(excess / sigma_r, "%.1f") + " sigma"
                                      : std::string("more than rounding (sigma_r = 0)")) +
                         " (sigma_r " + formatNumber(sigma_r, "%.4g") + " mm)");
  }
  if (excess >= 0) {
    out.clipped = excess > 0;
    out.d = 0;
  } else {
    out.d = std::sqrt((R - c.r) * (R + c.r));
  }
  out.sigma_d = sectionDepthSd(c.r, out.d, R, sigma_r);
  const double s = sign(side);
  out.center = Eigen::Vector3d(c.x, s * out.d, c.z);
  // Jacobian of (x, y, z) wrt (x_c, z_c, r): y = s d, dd/dr = -r/d, replaced by
  // -sigma_d/sigma_r where the floor applies, so that var(y) = sigma_d^2 consistently.
  const double k = sigma_r > 0 ? out.sigma_d / sigma_r : (out.d > 0 ? c.r / out.d : 0.0);
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J(0, 0) = 1;
  J(1, 2) = -s * k;
  J(2, 1) = 1;
  out.covariance = J * fit.covariance * J.transpose();
  return out;
}

}  // namespace spherecal
