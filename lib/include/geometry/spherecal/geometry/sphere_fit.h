// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Sphere fits to 3D points (a 3D sensor's view of the calibration sphere): an
/// algebraic start, the Tukey IRLS of Liu 2021 eq. (6)-(8) carried from the circle to the
/// sphere (geometric residuals), at the certified radius or with a free radius, and the
/// covariance of the centre (and radius).
///
/// \code
///   spherecal::SphereFitOptions o;
///   o.fixed_radius = 12.7;  // certified R, mm
///   const spherecal::SphereFit f = spherecal::fitSphere(points, spherecal::fitSphereAlgebraic(points), o);
///   // f.sphere.center, f.covariance.topLeftCorner<3, 3>()
/// \endcode
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// A sphere: centre (x, y, z) and radius r, in the points' units.
struct Sphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double r = 0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

struct SphereFitOptions {
  /// > 0: the radius is held at this value (the certified R) and only the centre is fitted;
  /// 0: the radius is fitted too.
  double fixed_radius = 0;
  bool robust = true;  ///< Tukey IRLS; false: plain geometric least squares
  TukeyWeight weight = TukeyWeight::Biweight;
  /// tau = tuning * sigma, sigma = median|d| / 0.6745 (Liu 2021 eq. 8). 4.685 is the
  /// biweight's classical constant (95 % efficiency under Gaussian noise): a cloud's
  /// candidates are already cut to the segmentation's band, so the fit need not be as
  /// aggressive as the profile's tau = 2 sigma.
  double tuning = 4.685;
  int max_iterations = 50;
  double tolerance = 1e-9;  ///< relative change of (centre, r) to stop, relative to r
  /// Floor of sigma relative to the radius (noise-free data: tau must not collapse to 0).
  double sigma_floor = 1e-10;
};

struct SphereFit {
  Sphere sphere;
  /// Of (x, y, z, r); with a fixed radius the r row and column are 0.
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  std::vector<double> weights;  ///< per input point, in [0, 1]
  std::size_t inliers = 0;      ///< points with weight > 0
  double rms = 0;               ///< RMS geometric distance of the inliers
  double sigma = 0;             ///< robust noise estimate (eq. 8) of the last iteration
  /// At a fixed radius: d centre / d R, how the fitted centre moves per unit of the radius
  /// it is held at (implicit function theorem on the stationarity of sum rho(d_i) at the
  /// solution, tau held). Zero for a full sphere; for a cap seen from one side it points away
  /// from the cap, about 1.3-1.5 times as long as the radius change (a radius error moves a
  /// partial view's centre along the view). Zero for a free-radius fit.
  Eigen::Vector3d center_radius_derivative = Eigen::Vector3d::Zero();
  int iterations = 0;
  bool converged = false;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Signed geometric distances |p_i - c| - r (> 0 outside).
std::vector<double> sphereResiduals(const std::vector<Eigen::Vector3d>& points, const Sphere& s);

/// The gradient of the residual d = |p - c| - r over (c_x, c_y, c_z, r):
/// (-(p - c) / |p - c|, -1); at p = c the direction part is 0. The Jacobian row of fitSphere.
Eigen::Vector4d sphereResidualGradient(const Eigen::Vector3d& p, const Sphere& s);

/// The algebraic (Kasa) sphere: least squares of |p|^2 = 2 c.p + (r^2 - |c|^2), on centred
/// data, optionally weighted. \throws DegenerateData for fewer than 4 points with weight > 0
/// or coplanar points.
Sphere fitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights = {});

/// Geometric fit from `start`: Gauss-Newton (Levenberg-Marquardt damped when a step does not
/// lower the cost) on sum w_i d_i^2, d_i = |p_i - c| - r, with Tukey weights re-estimated
/// every iteration when robust (Liu 2021 eq. 6-8 on the sphere's residuals).
/// Covariance: the M-estimator sandwich n / (n - k) A^-1 B A^-1, A = sum psi'(d_i) J_i J_i^T,
/// B = sum psi(d_i)^2 J_i J_i^T, psi(d) = w(d) d, k = 3 or 4 parameters (as fitCircle); when A
/// is not positive definite, sigma^2 (J^T W J)^-1. At a fixed radius also
/// SphereFit::center_radius_derivative. Thread-safe.
/// \throws DegenerateData for fewer than k + 1 points or a singular problem (all points at
/// one spot); InvalidInput for a non-finite point or bad options.
SphereFit fitSphere(const std::vector<Eigen::Vector3d>& points, const Sphere& start, const SphereFitOptions& options);

}  // namespace spherecal
