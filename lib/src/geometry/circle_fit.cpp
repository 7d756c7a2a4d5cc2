// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/geometry/circle_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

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

Circle fitCircleAlgebraic(const std::vector<Eigen::Vector2d>& points, AlgebraicFit method,
                          const std::vector<double>& weights) {
  const std::size_t n = points.size();
  const bool weighted = !weights.empty();
  if (weighted && weights.size() != n)
    throw InvalidInput("circle fit: " + std::to_string(weights.size()) + " weights for " +
                       std::to_string(n) + " points");
  // Weighted centroid and scale: the moments below are then O(1), which keeps the 4x4
  // problems well conditioned for any units and offsets.
  double sw = 0, mx = 0, mz = 0;
  std::size_t positive = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weighted ? weights[i] : 1.0;
    if (!(w >= 0) || !std::isfinite(w))
      throw InvalidInput("circle fit: weight " + std::to_string(i) + " is " + std::to_string(w) +
                         ", expected finite and >= 0");
    if (w > 0) ++positive;
    sw += w;
    mx += w * points[i].x();
    mz += w * points[i].y();
  }
  if (positive < 3)
    throw DegenerateData("circle fit: " + std::to_string(positive) +
                         " points with weight > 0, need at least 3");
  mx /= sw;
  mz /= sw;
  double s2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weighted ? weights[i] : 1.0;
    s2 += w * ((points[i].x() - mx) * (points[i].x() - mx) +
               (points[i].y() - mz) * (points[i].y() - mz));
  }
  s2 /= sw;
  if (!(s2 > 0)) throwCollinear(n);
  const double s = std::sqrt(s2);
  // Moments of Z = (u^2 + v^2, u, v, 1) on the normalized data; Mu = Mv = 0, Mz = 1.
  double Muu = 0, Mvv = 0, Muv = 0, Mzu = 0, Mzv = 0, Mzz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weighted ? weights[i] : 1.0;
    if (w == 0) continue;
    const double u = (points[i].x() - mx) / s, v = (points[i].y() - mz) / s;
    const double q = u * u + v * v;
    Muu += w * u * u;
    Mvv += w * v * v;
    Muv += w * u * v;
    Mzu += w * q * u;
    Mzv += w * q * v;
    Mzz += w * q * q;
  }
  Muu /= sw, Mvv /= sw, Muv /= sw, Mzu /= sw, Mzv /= sw, Mzz /= sw;
  const double Mz = 1.0;  // = Muu + Mvv by construction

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
  c.x = mx + s * u0;
  c.z = mz + s * v0;
  c.r = s * std::sqrt(r2);
  if (!std::isfinite(c.x) || !std::isfinite(c.z) || !std::isfinite(c.r)) throwCollinear(n);
  return c;
}

namespace {

struct Workspace {
  std::vector<double> d, w, tmp;
};

/// Residuals into ws.d; Tukey weights into ws.w (robust) or 1. Returns sigma (eq. 8).
double computeWeights(const std::vector<Eigen::Vector2d>& p, const Circle& c,
                      const CircleFitOptions& o, bool robust, Workspace& ws) {
  const std::size_t n = p.size();
  ws.d.resize(n);
  ws.w.resize(n);
  for (std::size_t i = 0; i < n; ++i) ws.d[i] = std::sqrt((p[i].x() - c.x) * (p[i].x() - c.x) + (p[i].y() - c.z) * (p[i].y() - c.z)) - c.r;
  if (!robust) {
    std::fill(ws.w.begin(), ws.w.end(), 1.0);
    return 0.0;
  }
  ws.tmp = ws.d;
  const double sigma = robustSigma(ws.tmp);
  const double tau = o.tuning * std::max(sigma, o.sigma_floor * std::abs(c.r));
  for (std::size_t i = 0; i < n; ++i) ws.w[i] = tukeyWeight(o.weight, ws.d[i], tau);
  return sigma;
}

double relChange(const Circle& a, const Circle& b) {
  const double scale = std::max(std::abs(b.r), 1e-300);
  return std::max({std::abs(a.x - b.x), std::abs(a.z - b.z), std::abs(a.r - b.r)}) / scale;
}

std::size_t countPositive(const std::vector<double>& w) {
  return static_cast<std::size_t>(std::count_if(w.begin(), w.end(), [](double x) { return x > 0; }));
}

/// One damped Gauss-Newton step on sum w d^2 with fixed weights; returns false when no
/// decrease could be found (at a minimum to machine precision).
bool geometricStep(const std::vector<Eigen::Vector2d>& p, const std::vector<double>& w,
                   Circle& c) {
  const std::size_t n = p.size();
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Jtd = Eigen::Vector3d::Zero();
  double cost = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (w[i] == 0) continue;
    const double dx = p[i].x() - c.x, dz = p[i].y() - c.z;
    const double rho = std::sqrt(dx * dx + dz * dz);
    if (rho == 0) continue;  // the centre itself: no defined direction, no information
    const Eigen::Vector3d J(-dx / rho, -dz / rho, -1.0);
    const double d = rho - c.r;
    JtJ.noalias() += w[i] * J * J.transpose();
    Jtd.noalias() += w[i] * d * J;
    cost += w[i] * d * d;
  }
  double lambda = 0;
  for (int attempt = 0; attempt < 8; ++attempt) {
    Eigen::Matrix3d A = JtJ;
    A.diagonal() *= (1.0 + lambda);
    Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    const Eigen::Vector3d step = -ldlt.solve(Jtd);
    if (!step.allFinite()) return false;
    Circle t{c.x + step(0), c.z + step(1), c.r + step(2)};
    double tc = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (w[i] == 0) continue;
      const double d = std::sqrt((p[i].x() - t.x) * (p[i].x() - t.x) + (p[i].y() - t.z) * (p[i].y() - t.z)) - t.r;
      tc += w[i] * d * d;
    }
    if (tc <= cost) {
      c = t;
      return true;
    }
    lambda = lambda == 0 ? 1e-3 : lambda * 10;
  }
  return false;
}

CircleFit finish(const std::vector<Eigen::Vector2d>& p, const Circle& c, const CircleFitOptions& o,
                 bool robust, Workspace& ws) {
  CircleFit out;
  out.circle = c;
  const double sigma = computeWeights(p, c, o, robust, ws);
  const std::size_t n = p.size();
  out.weights = ws.w;
  out.inliers = countPositive(ws.w);
  double ss = 0;
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero(), A = Eigen::Matrix3d::Zero(),
                  B = Eigen::Matrix3d::Zero(), JtWJ = Eigen::Matrix3d::Zero();
  const double tau = o.tuning * std::max(sigma, o.sigma_floor * std::abs(c.r));
  for (std::size_t i = 0; i < n; ++i) {
    if (ws.w[i] == 0) continue;
    const double dx = p[i].x() - c.x, dz = p[i].y() - c.z;
    const double rho = std::sqrt(dx * dx + dz * dz);
    if (rho == 0) continue;
    const Eigen::Vector3d J(-dx / rho, -dz / rho, -1.0);
    const double d = ws.d[i];
    ss += d * d;
    const Eigen::Matrix3d JJ = J * J.transpose();
    if (robust) {
      const double psi = ws.w[i] * d;
      const double dpsi = ws.w[i] + d * tukeyWeightDerivative(o.weight, d, tau);
      A.noalias() += dpsi * JJ;
      B.noalias() += psi * psi * JJ;
      JtWJ.noalias() += ws.w[i] * JJ;
    } else {
      JtJ += JJ;
    }
  }
  const double m = static_cast<double>(out.inliers);
  out.rms = m > 0 ? std::sqrt(ss / m) : 0.0;
  const double dof = m > 3 ? m / (m - 3) : 1.0;
  if (!robust) {
    out.sigma = m > 3 ? std::sqrt(ss / (m - 3)) : 0.0;
    Eigen::LDLT<Eigen::Matrix3d> ldlt(JtJ);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive())
      out.covariance = out.sigma * out.sigma * ldlt.solve(Eigen::Matrix3d::Identity());
  } else {
    out.sigma = sigma;
    Eigen::LLT<Eigen::Matrix3d> llt(A);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
    if (llt.info() == Eigen::Success) {
      const Eigen::Matrix3d Ai = llt.solve(Eigen::Matrix3d::Identity());
      cov = dof * Ai * B * Ai;
    }
    if (!cov.allFinite()) {
      // Too few points in the Tukey core for the sandwich: sigma^2 (J^T W J)^-1.
      Eigen::LDLT<Eigen::Matrix3d> ldlt(JtWJ);
      cov = sigma * sigma * ldlt.solve(Eigen::Matrix3d::Identity());
    }
    if (cov.allFinite()) out.covariance = 0.5 * (cov + cov.transpose());
  }
  return out;
}

CircleFit fitFrom(const std::vector<Eigen::Vector2d>& p, Circle c, const CircleFitOptions& o) {
  Workspace ws;
  int iterations = 0;
  bool converged = !o.robust && !o.geometric;  // a closed-form fit is converged by definition
  if (o.robust && !o.geometric) {
    // Liu 2021 eq. (6)-(8): reweighted algebraic fits.
    for (; iterations < o.max_iterations; ++iterations) {
      computeWeights(p, c, o, true, ws);
      if (countPositive(ws.w) < 3) break;
      Circle next;
      try {
        next = fitCircleAlgebraic(p, o.start, ws.w);
      } catch (const DegenerateData&) {
        break;  // the weighted core became degenerate: keep the last good circle
      }
      const double change = relChange(next, c);
      c = next;
      if (change < o.tolerance) {
        converged = true;
        ++iterations;
        break;
      }
    }
  }
  if (o.geometric) {
    for (; iterations < o.max_iterations; ++iterations) {
      computeWeights(p, c, o, o.robust, ws);
      if (countPositive(ws.w) < 3) break;
      const Circle before = c;
      const bool moved = geometricStep(p, ws.w, c);
      if (!moved || relChange(c, before) < o.tolerance) {
        converged = true;
        ++iterations;
        break;
      }
    }
  }
  CircleFit out = finish(p, c, o, o.robust, ws);
  out.iterations = iterations;
  out.converged = converged;
  return out;
}

}  // namespace

CircleFit fitCircle(const std::vector<Eigen::Vector2d>& points, const CircleFitOptions& options) {
  checkPoints(points);
  checkOptions(options);
  return fitFrom(points, fitCircleAlgebraic(points, options.start), options);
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
  return fitFrom(points, initial, options);
}

}  // namespace spherecal
