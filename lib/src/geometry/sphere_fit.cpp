// SPDX-License-Identifier: BSD-3-Clause
// The sphere fit: Kasa start, Tukey IRLS of the geometric residuals (Liu 2021 eq. 6-8 on a
// sphere), sandwich covariance. The weight functions and eq. (8) are robust_weights.cpp's.
#include "spherecal/geometry/sphere_fit.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "spherecal/error.h"

namespace spherecal {

std::vector<double> sphereResiduals(const std::vector<Eigen::Vector3d>& points, const Sphere& s) {
  std::vector<double> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) d[i] = (points[i] - s.center).norm() - s.r;
  return d;
}

Eigen::Vector4d sphereResidualGradient(const Eigen::Vector3d& p, const Sphere& s) {
  const Eigen::Vector3d v = p - s.center;
  const double len = v.norm();
  Eigen::Vector4d j;
  if (len > 0)
    j << -v / len, -1.0;
  else
    j << 0, 0, 0, -1.0;
  return j;
}

namespace {

void checkFinite(const std::vector<Eigen::Vector3d>& points) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite()) throw InvalidInput("sphere fit: point " + std::to_string(i) + " is not finite");
}

void checkOptions(const SphereFitOptions& o) {
  if (!(o.tuning > 0) || !std::isfinite(o.tuning))
    throw InvalidInput("sphere fit: tuning constant " + messageNumber(o.tuning) + ", expected > 0");
  if (o.max_iterations < 0)
    throw InvalidInput("sphere fit: max_iterations " + std::to_string(o.max_iterations) + ", expected >= 0");
  if (!(o.tolerance > 0) || !(o.sigma_floor >= 0) || !(o.fixed_radius >= 0) || !std::isfinite(o.fixed_radius))
    throw InvalidInput("sphere fit: tolerance must be > 0, sigma_floor and fixed_radius >= 0 and finite");
}

/// One linearisation at s: J^T W J, J^T W d, the weighted cost and the weights. J_i is the
/// gradient of d_i over (c, r): (-(p_i - c) / |p_i - c|, -1).
struct Normal {
  Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
  Eigen::Vector4d Jtd = Eigen::Vector4d::Zero();
  double cost = 0;
};

Normal normalAt(const std::vector<Eigen::Vector3d>& pts, const Sphere& s, const std::vector<double>& w) {
  Normal n;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!(w[i] > 0)) continue;
    const double d = (pts[i] - s.center).norm() - s.r;
    const Eigen::Vector4d j = sphereResidualGradient(pts[i], s);
    n.JtJ.noalias() += w[i] * j * j.transpose();
    n.Jtd.noalias() += w[i] * d * j;
    n.cost += w[i] * d * d;
  }
  return n;
}

double costAt(const std::vector<Eigen::Vector3d>& pts, const Sphere& s, const std::vector<double>& w) {
  double c = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (w[i] > 0) {
      const double d = (pts[i] - s.center).norm() - s.r;
      c += w[i] * d * d;
    }
  return c;
}

}  // namespace

Sphere fitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights) {
  if (!weights.empty() && weights.size() != points.size())
    throw InvalidInput("sphere fit: " + std::to_string(weights.size()) + " weights for " +
                       std::to_string(points.size()) + " points");
  checkFinite(points);
  const auto wOf = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double sw = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t used = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!(wOf(i) > 0)) continue;
    sw += wOf(i);
    mean += wOf(i) * points[i];
    ++used;
  }
  if (used < 4)
    throw DegenerateData("sphere fit: " + std::to_string(used) + " points with weight > 0, need at least 4");
  mean /= sw;
  // Centred: |q|^2 = 2 c.q + k, q = p - mean, unknowns (c, k); scaled by the RMS spread.
  double spread = 0;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (wOf(i) > 0) spread += wOf(i) * (points[i] - mean).squaredNorm();
  spread = std::sqrt(spread / sw);
  if (!(spread > 0)) throw DegenerateData("sphere fit: all points coincide, no sphere through them");
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double w = wOf(i);
    if (!(w > 0)) continue;
    const Eigen::Vector3d q = (points[i] - mean) / spread;
    Eigen::Vector4d row;
    row << 2.0 * q, 1.0;
    A.noalias() += w * row * row.transpose();
    b.noalias() += w * q.squaredNorm() * row;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(A);
  // Coplanar points make the system rank 3: relative test on the eigenvalues.
  if (!(eig.eigenvalues()(0) > 1e-12 * eig.eigenvalues()(3)))
    throw DegenerateData("sphere fit: the " + std::to_string(used) + " points are coplanar, no sphere through them");
  const Eigen::Vector4d x = A.ldlt().solve(b);
  Sphere s;
  s.center = mean + spread * x.head<3>();
  const double r2 = x(3) + x.head<3>().squaredNorm();
  if (!(r2 > 0) || !s.center.allFinite())
    throw DegenerateData("sphere fit: the algebraic fit has no real radius");
  s.r = spread * std::sqrt(r2);
  return s;
}

namespace {

/// The IRLS state at the current sphere: residuals, Tukey weights and tau.
struct Reweighted {
  std::vector<double> w, d;
  double tau = 0;
};

/// Residuals, sigma (Liu 2021 eq. 8, into f.sigma), tau and the weights at s.
void reweigh(const std::vector<Eigen::Vector3d>& pts, const Sphere& s, const SphereFitOptions& o, SphereFit& f,
             Reweighted& r) {
  r.d = sphereResiduals(pts, s);
  std::vector<double> a = r.d;
  f.sigma = robustSigma(a);  // Liu 2021 eq. (8)
  r.tau = o.tuning * std::max(f.sigma, o.sigma_floor * s.r);
  for (std::size_t i = 0; i < pts.size(); ++i) r.w[i] = o.robust ? tukeyWeight(o.weight, r.d[i], r.tau) : 1.0;
}

/// The iterations from f.sphere: reweighed, then one Levenberg-Marquardt step on the weighted
/// cost (the radius held when `fixed`); f.iterations and f.converged.
void iterate(const std::vector<Eigen::Vector3d>& pts, const SphereFitOptions& o, bool fixed, SphereFit& f,
             Reweighted& r) {
  double lambda = 1e-6;
  for (f.iterations = 0; f.iterations < o.max_iterations; ++f.iterations) {
    reweigh(pts, f.sphere, o, f, r);
    const Normal ne = normalAt(pts, f.sphere, r.w);
    Eigen::Matrix4d H = ne.JtJ;
    if (fixed) H.row(3).setZero(), H.col(3).setZero(), H(3, 3) = 1.0;
    Eigen::Vector4d g = ne.Jtd;
    if (fixed) g(3) = 0;
    // Levenberg-Marquardt: raise the damping until the step lowers the weighted cost.
    bool improved = false;
    Sphere next = f.sphere;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      Eigen::Matrix4d Hd = H;
      Hd.diagonal() += lambda * H.diagonal().cwiseMax(1e-300);
      const Eigen::Vector4d step = -Hd.ldlt().solve(g);
      if (!step.allFinite()) break;
      next.center = f.sphere.center + step.head<3>();
      next.r = fixed ? f.sphere.r : f.sphere.r + step(3);
      if (next.r > 0 && costAt(pts, next, r.w) <= ne.cost) {
        improved = true;
        lambda = std::max(lambda / 10, 1e-12);
      } else {
        lambda *= 10;
      }
    }
    if (!improved) {  // at the minimum for these weights (or no descent left)
      f.converged = true;
      break;
    }
    const double change = (next.center - f.sphere.center).norm() + std::abs(next.r - f.sphere.r);
    f.sphere = next;
    if (change <= o.tolerance * f.sphere.r) {
      f.converged = true;
      ++f.iterations;
      break;
    }
  }
}

/// At the final weights: the inliers, RMS and weights, the sandwich covariance over the k
/// fitted parameters (3 at a fixed radius, else 4) and, at a fixed radius, d centre / d R.
void describeFit(const std::vector<Eigen::Vector3d>& pts, const SphereFitOptions& o, bool fixed, int k,
                 const Reweighted& r, SphereFit& f) {
  // Covariance (sandwich) over the fitted parameters.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero(), B = Eigen::Matrix4d::Zero(), JtWJ = Eigen::Matrix4d::Zero();
  // The exact Hessian of sum rho(d_i) over the centre: A's Gauss-Newton block plus
  // psi(d_i) (I - u_i u_i^T) / |p_i - c| from the direction's own change.
  Eigen::Matrix3d curvature = Eigen::Matrix3d::Zero();
  double ss = 0, sw = 0;
  f.inliers = 0;
  double sum2 = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!(r.w[i] > 0)) continue;
    ++f.inliers;
    sum2 += r.d[i] * r.d[i];
    const Eigen::Vector4d j = sphereResidualGradient(pts[i], f.sphere);
    const double psi = r.w[i] * r.d[i];
    const double dpsi = o.robust ? r.w[i] + tukeyWeightDerivative(o.weight, r.d[i], r.tau) * r.d[i] : 1.0;
    A.noalias() += dpsi * j * j.transpose();
    B.noalias() += psi * psi * j * j.transpose();
    const double rho = (pts[i] - f.sphere.center).norm();
    if (rho > 0) curvature.noalias() += psi / rho * (Eigen::Matrix3d::Identity() - j.head<3>() * j.head<3>().transpose());
    JtWJ.noalias() += r.w[i] * j * j.transpose();
    ss += r.w[i] * r.d[i] * r.d[i];
    sw += r.w[i];
  }
  f.weights = r.w;
  f.rms = f.inliers > 0 ? std::sqrt(sum2 / static_cast<double>(f.inliers)) : 0.0;
  if (f.inliers < static_cast<std::size_t>(k + 1))
    throw DegenerateData("sphere fit: " + std::to_string(f.inliers) + " inliers, need at least " +
                         std::to_string(k + 1));
  const Eigen::Index m = k;
  const Eigen::MatrixXd Ak = A.topLeftCorner(m, m), Bk = B.topLeftCorner(m, m);
  const double dof = static_cast<double>(f.inliers) / static_cast<double>(f.inliers - static_cast<std::size_t>(k));
  Eigen::MatrixXd C;
  const Eigen::LLT<Eigen::MatrixXd> llt(Ak);
  if (llt.info() == Eigen::Success) {
    const Eigen::MatrixXd Ainv = llt.solve(Eigen::MatrixXd::Identity(m, m));
    C = dof * Ainv * Bk * Ainv;
  } else {
    const Eigen::LLT<Eigen::MatrixXd> l2(JtWJ.topLeftCorner(m, m));
    if (l2.info() != Eigen::Success) throw DegenerateData("sphere fit: singular problem (the points do not fix the sphere)");
    const double s2 = ss / std::max(sw - k, 1.0);
    C = s2 * l2.solve(Eigen::MatrixXd::Identity(m, m));
  }
  f.covariance.setZero();
  f.covariance.topLeftCorner(m, m) = C;
  if (fixed) {
    // F(c, R) = sum psi(d_i) dd_i/dc = 0 at the solution, dd_i/dR = -1: dc/dR = -H^-1 dF/dR
    // with H = dF/dc and dF/dR = -sum psi'(d_i) dd_i/dc, which is A's (centre, radius) block.
    const Eigen::Matrix3d H = A.topLeftCorner<3, 3>() + curvature;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    const Eigen::Vector3d dF_dR = A.topRightCorner<3, 1>();
    if (ldlt.info() == Eigen::Success) f.center_radius_derivative = -ldlt.solve(dF_dR);
  }
  if (!f.covariance.allFinite() || !f.sphere.center.allFinite())
    throw DegenerateData("sphere fit: the fit diverged to a non-finite sphere");
}

}  // namespace

SphereFit fitSphere(const std::vector<Eigen::Vector3d>& pts, const Sphere& start, const SphereFitOptions& o) {
  checkOptions(o);
  checkFinite(pts);
  const bool fixed = o.fixed_radius > 0;
  const int k = fixed ? 3 : 4;
  const std::size_t n = pts.size();
  if (n < static_cast<std::size_t>(k + 1))
    throw DegenerateData("sphere fit: " + std::to_string(n) + " points, need at least " + std::to_string(k + 1));
  SphereFit f;
  f.sphere = start;
  if (fixed) f.sphere.r = o.fixed_radius;
  if (!f.sphere.center.allFinite() || !(f.sphere.r > 0))
    throw InvalidInput("sphere fit: the start is not a finite sphere with r > 0");
  Reweighted r;
  r.w.assign(n, 1.0);
  iterate(pts, o, fixed, f, r);
  reweigh(pts, f.sphere, o, f, r);
  describeFit(pts, o, fixed, k, r, f);
  return f;
}

}  // namespace spherecal
