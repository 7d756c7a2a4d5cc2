// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/registration/paired_point.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {

namespace {

// Relative thickness below which the weighted source spread counts as degenerate: the
// smallest principal standard deviation over the largest (1e-6 of the extent: far below any
// physical scanner, far above rounding noise of coordinates in the 1e3 mm range).
constexpr double kMinSpreadRatio = 1e-6;

struct Centred {
  Eigen::Vector3d source_mean, target_mean;
  Eigen::Matrix3d source_cov;  ///< sum w s~ s~^T / sum w
  Eigen::Matrix3d cross;       ///< sum w t~ s~^T / sum w
  int positive = 0;
};

Centred centre(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
               const Eigen::VectorXd& weights) {
  Centred c;
  const double sum = weights.sum();
  c.source_mean = source * weights / sum;
  c.target_mean = target * weights / sum;
  // The sums of Eigen's `cov += w * s * s^T` (its outer product: entry (a, b) adds
  // (w s_a) s_b) in locals, the source covariance's lower triangle only: its readers (the
  // eigen solver, LDLT) read nothing else; the upper is mirrored for completeness.
  double cov[3][3] = {}, cross[3][3] = {};  // [col][row]
  for (Eigen::Index i = 0; i < source.cols(); ++i) {
    const double w = weights(i);
    if (w <= 0) continue;
    ++c.positive;
    const Eigen::Vector3d s = source.col(i) - c.source_mean;
    const Eigen::Vector3d t = target.col(i) - c.target_mean;
    const double ws[3] = {w * s(0), w * s(1), w * s(2)};
    const double wt[3] = {w * t(0), w * t(1), w * t(2)};
    for (int b = 0; b < 3; ++b) {
      for (int a = b; a < 3; ++a) cov[b][a] += ws[a] * s(b);
      for (int a = 0; a < 3; ++a) cross[b][a] += wt[a] * s(b);
    }
  }
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a < 3; ++a) {
      c.source_cov(a, b) = (a >= b ? cov[b][a] : cov[a][b]) / sum;
      c.cross(a, b) = cross[b][a] / sum;
    }
  return c;
}

// The spread checks below decide on the eigenvalues of the source covariance C (l0 <= l1 <=
// l2, l2 <= tr C), computed by a 3 x 3 eigen solve for the message. Most calls pass by a wide
// margin, which the invariants prove without it: l0 >= 4 det C / tr^2 (l1 l2 <= tr^2 / 4) and
// l1 >= e2 / (3 l2) (e2, the sum of the principal 2 x 2 minors, <= 3 l1 l2). With det C >= 1e-6
// tr^3 (e2 >= 1e-6 tr^2) the ratio l0 / l2 (l1 / l2) is >= 4e-6 (3.3e-7), far above the
// threshold's 1e-12 and the rounding of C, det or e2 (~1e-14 tr^3); below, NaN or tr <= 0 the
// eigen solve decides as before. Reads C's lower triangle only.
constexpr double kSpreadProof = 1e-6;

double lowerTrace(const Eigen::Matrix3d& C) { return C(0, 0) + C(1, 1) + C(2, 2); }

bool provesThick(const Eigen::Matrix3d& C) {
  const double tr = lowerTrace(C);
  const double det = C(0, 0) * (C(1, 1) * C(2, 2) - C(2, 1) * C(2, 1)) -
                     C(1, 0) * (C(1, 0) * C(2, 2) - C(2, 1) * C(2, 0)) +
                     C(2, 0) * (C(1, 0) * C(2, 1) - C(1, 1) * C(2, 0));
  return tr > 0 && std::isfinite(tr) && det >= kSpreadProof * tr * tr * tr;
}

bool provesWide(const Eigen::Matrix3d& C) {
  const double tr = lowerTrace(C);
  const double e2 = (C(0, 0) * C(1, 1) - C(1, 0) * C(1, 0)) + (C(0, 0) * C(2, 2) - C(2, 0) * C(2, 0)) +
                    (C(1, 1) * C(2, 2) - C(2, 1) * C(2, 1));
  return tr > 0 && std::isfinite(tr) && e2 >= kSpreadProof * tr * tr;
}

/// Whether sqrt(l_lo) <= kMinSpreadRatio sqrt(l_2) for C's eigenvalues (into `ev`); the eigen
/// solve runs only when `proven` (provesThick / provesWide) does not already exclude it.
bool spreadTooSmall(const Eigen::Matrix3d& C, bool proven, int lo, Eigen::Vector3d& ev) {
  if (proven) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  ev = eig.eigenvalues().cwiseMax(0.0);
  return std::sqrt(ev(lo)) <= kMinSpreadRatio * std::sqrt(ev(2));
}

/// Throws DegenerateData (`head` small " vs " large `tail`) when spreadTooSmall.
void checkSpread(const Eigen::Matrix3d& C, bool proven, int lo, const char* head, const char* vs, const char* tail) {
  Eigen::Vector3d ev;
  if (spreadTooSmall(C, proven, lo, ev))
    throw DegenerateData(head + formatSignificant(std::sqrt(ev(lo)), 4) + vs + formatSignificant(std::sqrt(ev(2)), 4) +
                         tail);
}

}  // namespace

bool affineSourceThick(const Eigen::Matrix3d& C) {
  Eigen::Vector3d ev;
  return !spreadTooSmall(C, provesThick(C), 0, ev);
}

std::string toString(PairedModel model) {
  return model == PairedModel::Affine ? "affine" : "rigid";
}

void checkPairedInput(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                      const Eigen::VectorXd& weights, const std::string& what) {
  if (source.cols() != target.cols())
    throw InvalidInput(what + ": source has " + std::to_string(source.cols()) + " points, target " +
                       std::to_string(target.cols()) + ", expected the same number");
  if (weights.size() != source.cols())
    throw InvalidInput(what + ": " + std::to_string(weights.size()) + " weights for " +
                       std::to_string(source.cols()) + " point pairs, expected one per pair");
  for (Eigen::Index i = 0; i < source.cols(); ++i) {
    if (!source.col(i).allFinite())
      throw InvalidInput(what + ": source point " + std::to_string(i) + " is not finite");
    if (!target.col(i).allFinite())
      throw InvalidInput(what + ": target point " + std::to_string(i) + " is not finite");
    if (!std::isfinite(weights(i)) || weights(i) < 0)
      throw InvalidInput(what + ": weight " + std::to_string(i) + " is " + formatSignificant(weights(i), 4) +
                         ", expected finite and >= 0");
  }
  // No pairs at all is too few pairs (the estimators' DegenerateData), not a bad weight.
  if (source.cols() == 0) throw DegenerateData(what + ": no point pairs, need at least 3 (rigid) or 4 (affine)");
  if (!(weights.sum() > 0))
    throw InvalidInput(what + ": all " + std::to_string(weights.size()) +
                       " weights are zero, expected a positive sum");
}

namespace {

/// estimateAffineWeighted / estimateRigidWeighted on input already checked (checkPairedInput).
Eigen::Matrix4d affineChecked(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                              const Eigen::VectorXd& weights) {
  const Centred c = centre(source, target, weights);
  if (c.positive < 4)
    throw DegenerateData("affine estimation: " + std::to_string(c.positive) +
                         " point pairs with positive weight, need at least 4 (12 unknowns)");
  checkSpread(c.source_cov, provesThick(c.source_cov), 0,
              "affine estimation: source points are coplanar (thickness ", " vs extent ",
              "), the affine map out of their plane is undetermined");
  // Liu 2021 eq. (10) on centred data: A = (sum w t~ s~^T)(sum w s~ s~^T)^-1, t = t_mean - A
  // s_mean.
  const Eigen::Matrix3d A = c.source_cov.ldlt().solve(c.cross.transpose()).transpose();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = A;
  m.topRightCorner<3, 1>() = c.target_mean - A * c.source_mean;
  return m;
}

Eigen::Matrix4d rigidChecked(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                             const Eigen::VectorXd& weights) {
  const Centred c = centre(source, target, weights);
  if (c.positive < 3)
    throw DegenerateData("rigid estimation: " + std::to_string(c.positive) +
                         " point pairs with positive weight, need at least 3");
  checkSpread(c.source_cov, provesWide(c.source_cov), 1, "rigid estimation: source points are collinear (width ",
              " vs length ", "), the rotation about their line is undetermined");
  // Umeyama: cross = U S V^T, R = U diag(1, 1, det(U V^T)) V^T (proper rotation).
  const Eigen::Matrix3d R = nearestRotation(c.cross);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 1>() = c.target_mean - R * c.source_mean;
  return m;
}

Eigen::Matrix4d pairedChecked(PairedModel model, const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                              const Eigen::VectorXd& weights) {
  return model == PairedModel::Affine ? affineChecked(source, target, weights) : rigidChecked(source, target, weights);
}

}  // namespace

Eigen::Matrix4d estimateAffineWeighted(const Eigen::Matrix3Xd& source,
                                       const Eigen::Matrix3Xd& target,
                                       const Eigen::VectorXd& weights) {
  checkPairedInput(source, target, weights, "affine estimation");
  return affineChecked(source, target, weights);
}

Eigen::Matrix4d estimateRigidWeighted(const Eigen::Matrix3Xd& source,
                                      const Eigen::Matrix3Xd& target,
                                      const Eigen::VectorXd& weights) {
  checkPairedInput(source, target, weights, "rigid estimation");
  return rigidChecked(source, target, weights);
}

Eigen::Matrix4d estimatePaired(PairedModel model, const Eigen::Matrix3Xd& source,
                               const Eigen::Matrix3Xd& target, const Eigen::VectorXd& weights) {
  return model == PairedModel::Affine ? estimateAffineWeighted(source, target, weights)
                                      : estimateRigidWeighted(source, target, weights);
}

namespace {

/// pairedResiduals into `e` (sized already: estimateReweighted's iterations keep its storage).
void pairedResidualsInto(const Eigen::Matrix4d& matrix, const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         Eigen::VectorXd& e) {
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    e(i) = (matrix.topLeftCorner<3, 3>() * source.col(i) + matrix.topRightCorner<3, 1>() -
            target.col(i))
               .norm();
}

/// paperReweight into `w` (any size before).
void paperReweightInto(const Eigen::VectorXd& residuals, const Eigen::VectorXd& prior, double floor,
                       double* threshold, Eigen::VectorXd& w) {
  SPHERECAL_ASSERT(residuals.size() == prior.size());
  int n = 0;
  double sum_e = 0;
  for (Eigen::Index i = 0; i < residuals.size(); ++i)
    if (prior(i) > 0) {
      ++n;
      sum_e += residuals(i);
    }
  SPHERECAL_ASSERT(n > 0);
  const double mean = sum_e / n;
  const double thr = 2 * mean;  // Liu 2021 eq. (12): threshold 2 e_mean
  if (threshold) *threshold = thr;
  w = prior;
  if (mean > floor)
    for (Eigen::Index i = 0; i < w.size(); ++i)
      w(i) = (prior(i) > 0 && residuals(i) < thr) ? prior(i) * (thr - residuals(i)) / thr : 0.0;
  const double s = w.sum();
  if (s > 0) w *= n / s;  // eq. (13): W = n w / sum w
}

}  // namespace

Eigen::VectorXd pairedResiduals(const Eigen::Matrix4d& matrix, const Eigen::Matrix3Xd& source,
                                const Eigen::Matrix3Xd& target) {
  Eigen::VectorXd e(source.cols());
  pairedResidualsInto(matrix, source, target, e);
  return e;
}

Eigen::VectorXd paperReweight(const Eigen::VectorXd& residuals, const Eigen::VectorXd& prior,
                              double floor, double* threshold) {
  Eigen::VectorXd w;
  paperReweightInto(residuals, prior, floor, threshold, w);
  return w;
}

ReweightResult estimateReweighted(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::VectorXd& prior, PairedModel model,
                                  const ReweightOptions& options) {
  checkPairedInput(source, target, prior, "reweighted " + toString(model) + " estimation");
  const int needed = model == PairedModel::Affine ? 4 : 3;
  // Rounding floor for e_mean: exact data leaves residuals of ~1e-16 of the coordinates.
  const double floor = 1e-12 * (1.0 + target.cwiseAbs().maxCoeff());
  ReweightResult r;
  r.weights = prior * (double((prior.array() > 0).count()) / prior.sum());
  r.matrix = estimatePaired(model, source, target, r.weights);
  r.residuals = pairedResiduals(r.matrix, source, target);
  Eigen::VectorXd w;  // the iterations' weights: one buffer, swapped with r.weights on success
  for (int it = 0; it < options.max_iterations; ++it) {
    double thr = 0;
    paperReweightInto(r.residuals, prior, floor, &thr, w);
    r.threshold = thr;
    if ((w.array() > 0).count() < needed) return r;  // would be degenerate: keep previous
    const double change = (w - r.weights).cwiseAbs().maxCoeff();
    if (it > 0 && change <= options.tolerance) {
      r.converged = true;
      return r;
    }
    Eigen::Matrix4d m;
    try {
      // paperReweight's weights pass checkPairedInput by construction (finite, in [0, n],
      // at least `needed` positive), the points were checked above.
      m = pairedChecked(model, source, target, w);
    } catch (const DegenerateData&) {
      return r;  // the surviving pairs are degenerate: keep the previous solution
    }
    r.weights.swap(w);
    r.matrix = m;
    pairedResidualsInto(m, source, target, r.residuals);
    r.iterations = it + 1;
    if (change <= options.tolerance) {
      r.converged = true;
      return r;
    }
  }
  return r;
}

}  // namespace spherecal
