// SPDX-License-Identifier: BSD-3-Clause
// Hand-eye solve from sphere centres (Liu 2021 eq. 1-2, 9-13), both setups.
//
// One model for both setups. With q_i = A_i p + b_i,
//   eye-to-hand (T_BC c_i = T_BE_i p_E):        A_i = R_i,    b_i = t_i
//   eye-in-hand (T_BE_i T_EC c_i = p_B):        A_i = R_i^T,  b_i = -R_i^T t_i
// the unknown X = (R, t) satisfies R c_i + t = q_i, and |R c_i + t - q_i| is formats.md's
// e_i in both setups (eye-in-hand: |R_i (.)| = |.|).
//
// Noise model: cov(c_i) = C_i (from the circle fit; the y part large as r -> R), robot noise
// isotropic sigma_r^2 I. In the robot frame cov(r_i) = R C_i R^T + sigma_r^2 I =
// R (C_i + sigma_r^2 I) R^T, so whitening R^T r_i = c_i - R^T (q_i - t) with the constant
// Cholesky factor of S_i = C_i + sigma_r^2 I is exact and needs no re-factorisation as R
// moves.
//
// Solver choice: a hand-written Levenberg-Marquardt on SE(3) x R^3 with analytic Jacobians
// and IRLS for the robust (Cauchy) stage, instead of Ceres. The problem has 6-9 parameters
// and ~30 3-vector residuals; building a ceres::Problem costs more than solving it, and we
// re-solve n + 1 times for leave-one-out and up to 3 x 6 times for automatic sides. The
// Eigen LM takes ~10 microseconds per solve (bench/results/registration.md).
#include "spherecal/registration/hand_eye.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "spherecal/error.h"
#include "hand_eye_math.h"
#include "spherecal/registration/paired_point.h"

namespace spherecal {

namespace {

using namespace detail;  // hand_eye_math.h: fmt, skew, expSO3, median, scaledCondition
// Cauchy constant for 95 % efficiency under Gaussian noise.
constexpr double kCauchyC = 2.3849;

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;


std::string fmtVec(const Eigen::Vector3d& v) {
  return "[" + fmt(v(0)) + ", " + fmt(v(1)) + ", " + fmt(v(2)) + "]";
}



Eigen::Vector3d centreWithSide(const HandEyeObservation& o, Side s) {
  return Eigen::Vector3d(o.x, s < 0 ? -o.d : o.d, o.z);
}

// --- the prepared problem ----------------------------------------------------------------

struct Problem {
  Setup setup = Setup::EyeToHand;
  int n = 0;
  AlignedVector<Eigen::Vector3d> c;  // centre in the scanner frame, with its side
  AlignedVector<Eigen::Matrix3d> A;
  AlignedVector<Eigen::Vector3d> b;
  AlignedVector<Eigen::Matrix3d> W;  // L_i^-1, S_i = L_i L_i^T (scanner frame)
};

struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

Problem buildProblem(const AlignedVector<HandEyeObservation>& obs, const std::vector<Side>& sides,
                     Setup setup, double robot_sigma) {
  Problem pb;
  pb.setup = setup;
  pb.n = static_cast<int>(obs.size());
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, 1).asDiagonal();
  for (int i = 0; i < pb.n; ++i) {
    const HandEyeObservation& o = obs[static_cast<std::size_t>(i)];
    const Side s = sides[static_cast<std::size_t>(i)];
    pb.c.push_back(centreWithSide(o, s));
    const Eigen::Matrix3d Ri = o.T_BE.linear();
    const Eigen::Vector3d ti = o.T_BE.translation();
    if (setup == Setup::EyeToHand) {
      pb.A.push_back(Ri);
      pb.b.push_back(ti);
    } else {
      pb.A.push_back(Ri.transpose());
      pb.b.push_back(-Ri.transpose() * ti);
    }
    Eigen::Matrix3d S = o.covariance;
    if (s < 0) S = flip * S * flip;  // covariance given for (x, d, z): y = -d flips y
    S += robot_sigma * robot_sigma * Eigen::Matrix3d::Identity();
    Eigen::LLT<Eigen::Matrix3d> llt(S);
    pb.W.push_back(llt.matrixL().solve(Eigen::Matrix3d::Identity()));
  }
  return pb;
}

Eigen::Vector3d targetPoint(const Problem& pb, int i, const Eigen::Vector3d& p) {
  return pb.A[static_cast<std::size_t>(i)] * p + pb.b[static_cast<std::size_t>(i)];
}

double residualMm(const Problem& pb, int i, const Rigid& x) {
  return (x.R * pb.c[static_cast<std::size_t>(i)] + x.t - targetPoint(pb, i, x.p)).norm();
}

Eigen::Vector3d whitened(const Problem& pb, int i, const Rigid& x) {
  const Eigen::Vector3d u = x.R.transpose() * (targetPoint(pb, i, x.p) - x.t);
  return pb.W[static_cast<std::size_t>(i)] * (pb.c[static_cast<std::size_t>(i)] - u);
}

int countMask(const std::vector<char>& mask) {
  return static_cast<int>(std::count(mask.begin(), mask.end(), 1));
}

// --- observability -----------------------------------------------------------------------

int minSamples(bool estimate_p) { return estimate_p ? 4 : 3; }

/// Throws DegenerateData when `mask` cannot determine the unknowns. `context` starts the
/// message ("12 usable samples" / "after rejecting 3 outliers, 4 samples").
void checkObservability(const Problem& pb, const std::vector<char>& mask, bool estimate_p,
                        const HandEyeOptions& opt, const std::string& context) {
  const int m = countMask(mask);
  const int need = minSamples(estimate_p);
  if (m < need)
    throw DegenerateData(context + ": " + std::to_string(m) + " usable samples, need at least " +
                         std::to_string(need) +
                         (estimate_p ? " (sphere centre estimated: 9 unknowns)"
                                     : " (sphere centre given: 6 unknowns)"));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) mean += pb.c[static_cast<std::size_t>(i)];
  mean /= m;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) {
      const Eigen::Vector3d d = pb.c[static_cast<std::size_t>(i)] - mean;
      cov += d * d.transpose() / m;
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d sd = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  if (sd(1) < opt.min_spread_ratio * sd(2) || sd(2) <= 0)
    throw DegenerateData(context + ": the sphere centres (scanner frame) are nearly collinear " +
                         "(spread " + fmt(sd(1)) + " across a line of spread " + fmt(sd(2)) +
                         "); the rotation about that line is undetermined: vary the sphere's " +
                         "position in the laser plane");
  if (!estimate_p) return;
  // p is separable from t only along directions d with A_i d not constant over i:
  // G = mean (A_i - A_mean)^T (A_i - A_mean); sqrt(eigenvalue) ~ RMS rotation spread (rad).
  Eigen::Matrix3d Am = Eigen::Matrix3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) Am += pb.A[static_cast<std::size_t>(i)] / m;
  Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
  for (int i = 0; i < pb.n; ++i)
    if (mask[static_cast<std::size_t>(i)]) {
      const Eigen::Matrix3d D = pb.A[static_cast<std::size_t>(i)] - Am;
      G += D.transpose() * D / m;
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eg(G);
  const Eigen::Vector3d spread =
      eg.eigenvalues().cwiseMax(0.0).cwiseSqrt() * (180.0 / kPi / std::sqrt(2.0));
  const double min_spread = opt.min_rotation_spread_deg;
  const std::string frame = pb.setup == Setup::EyeToHand ? "flange" : "base";
  if (spread(2) < min_spread)
    throw DegenerateData(context + ": the robot rotations are all equal (RMS spread " +
                         fmt(spread(2), 2) + " deg < " + fmt(min_spread, 2) +
                         " deg): the sphere centre cannot be separated from the translation; " +
                         "vary the tool orientation or give sphere.center");
  if (spread(0) < min_spread) {
    const Eigen::Vector3d axis = eg.eigenvectors().col(0);
    throw DegenerateData(context + ": the robot rotations are all about one axis (" + fmtVec(axis) +
                         " in the " + frame + " frame; spread about other axes " +
                         fmt(spread(0), 2) + " deg < " + fmt(min_spread, 2) +
                         " deg): the sphere centre along it cannot be separated from the " +
                         "translation; rotate about a second axis or give sphere.center");
  }
}

// --- closed form ------------------------------------------------------------------------

/// Rigid closed form. p given: weighted Umeyama of c_i -> q_i. p unknown: relaxed linear
/// solve of R c_i + t - A_i p = b_i in (vec R, t, p) (15 unknowns), R projected onto SO(3),
/// then (t, p) re-solved with R fixed.
Rigid closedForm(const Problem& pb, const std::vector<char>& mask,
                 const std::optional<Eigen::Vector3d>& p_known) {
  Rigid x;
  const int m = countMask(mask);
  if (p_known) {
    Eigen::Matrix3Xd src(3, m), tgt(3, m);
    int k = 0;
    for (int i = 0; i < pb.n; ++i)
      if (mask[static_cast<std::size_t>(i)]) {
        src.col(k) = pb.c[static_cast<std::size_t>(i)];
        tgt.col(k++) = targetPoint(pb, i, *p_known);
      }
    const Eigen::Matrix4d T = estimateRigidWeighted(src, tgt, Eigen::VectorXd::Ones(m));
    x.R = T.topLeftCorner<3, 3>();
    x.t = T.topRightCorner<3, 1>();
    x.p = *p_known;
    return x;
  }
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(3 * m, 15);
  Eigen::VectorXd rhs(3 * m);
  int k = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    const Eigen::Vector3d& c = pb.c[static_cast<std::size_t>(i)];
    for (int col = 0; col < 3; ++col)
      M.block<3, 3>(3 * k, 3 * col) = c(col) * Eigen::Matrix3d::Identity();  // vec(R) col-major
    M.block<3, 3>(3 * k, 9).setIdentity();
    M.block<3, 3>(3 * k, 12) = -pb.A[static_cast<std::size_t>(i)];
    rhs.segment<3>(3 * k) = pb.b[static_cast<std::size_t>(i)];
    ++k;
  }
  const Eigen::VectorXd sol = M.colPivHouseholderQr().solve(rhs);
  const Eigen::Matrix3d Rr = Eigen::Map<const Eigen::Matrix3d>(sol.data());
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Rr, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  x.R = svd.matrixU() * d * svd.matrixV().transpose();
  Eigen::MatrixXd N(3 * m, 6);
  k = 0;
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    N.block<3, 3>(3 * k, 0).setIdentity();
    N.block<3, 3>(3 * k, 3) = -pb.A[static_cast<std::size_t>(i)];
    rhs.segment<3>(3 * k) =
        pb.b[static_cast<std::size_t>(i)] - x.R * pb.c[static_cast<std::size_t>(i)];
    ++k;
  }
  const Eigen::VectorXd tp = N.colPivHouseholderQr().solve(rhs);
  x.t = tp.head<3>();
  x.p = tp.tail<3>();
  return x;
}

// --- Levenberg-Marquardt -----------------------------------------------------------------

enum class Loss { Squared, Cauchy };

double lossValue(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? s2 : k2 * std::log1p(s2 / k2);
}
double lossWeight(Loss loss, double s2, double k2) {
  return loss == Loss::Squared ? 1.0 : 1.0 / (1.0 + s2 / k2);
}

/// Normal equations (9 x 9, order: body rotation, t, p) of the whitened problem at x with
/// IRLS weights of `loss`; returns the cost.
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss,
                       double k2, Mat9* H, Vec9* g) {
  if (H) H->setZero();
  if (g) g->setZero();
  double cost = 0;
  const Eigen::Matrix3d Rt = x.R.transpose();
  for (int i = 0; i < pb.n; ++i) {
    if (!mask[static_cast<std::size_t>(i)]) continue;
    const Eigen::Vector3d u = Rt * (targetPoint(pb, i, x.p) - x.t);
    const Eigen::Matrix3d& W = pb.W[static_cast<std::size_t>(i)];
    const Eigen::Vector3d r = W * (pb.c[static_cast<std::size_t>(i)] - u);
    const double s2 = r.squaredNorm();
    cost += lossValue(loss, s2, k2);
    if (!H) continue;
    Eigen::Matrix<double, 3, 9> J;
    J.block<3, 3>(0, 0) = -W * skew(u);
    J.block<3, 3>(0, 3) = W * Rt;
    J.block<3, 3>(0, 6) = -W * Rt * pb.A[static_cast<std::size_t>(i)];
    const double w = lossWeight(loss, s2, k2);
    H->noalias() += w * J.transpose() * J;
    g->noalias() += w * J.transpose() * r;
  }
  return cost;
}

Rigid applyStep(const Rigid& x, const Vec9& d) {
  Rigid y;
  y.R = x.R * expSO3(d.head<3>());
  y.t = x.t + d.segment<3>(3);
  y.p = x.p + d.tail<3>();
  return y;
}

Rigid refine(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, bool estimate_p,
             Loss loss, double k, int max_iterations, int* iterations) {
  const double k2 = k * k;
  Rigid x = x0;
  Mat9 H;
  Vec9 g;
  double cost = normalEquations(pb, mask, x, loss, k2, &H, &g);
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    if (iterations) ++*iterations;
    Mat9 Hd = H;
    for (int j = 0; j < 9; ++j) Hd(j, j) += lambda * H(j, j);
    Vec9 rhs = -g;
    if (!estimate_p) {
      Hd.block<3, 6>(6, 0).setZero();
      Hd.block<6, 3>(0, 6).setZero();
      Hd.block<3, 3>(6, 6).setIdentity();
      rhs.tail<3>().setZero();
    }
    const Vec9 d = Hd.ldlt().solve(rhs);
    if (!d.allFinite()) break;
    // Predicted decrease of the (IRLS-)quadratic model below 1e-12 of the cost: converged.
    const double predicted = -g.dot(d) - 0.5 * d.dot(H * d);
    if (predicted <= 1e-12 * cost) break;
    const Rigid y = applyStep(x, d);
    Mat9 Hy;
    Vec9 gy;
    const double cy = normalEquations(pb, mask, y, loss, k2, &Hy, &gy);
    const double scale = 1.0 + x.t.norm() + x.p.norm();
    // Converged: the step is at rounding level, or an accepted step gained < 1e-12 of the
    // cost (noisy data), which moves the solution far less than its standard deviation.
    const bool tiny = d.head<3>().norm() < 1e-13 && d.tail<6>().norm() < 1e-13 * scale;
    if (cy <= cost) {
      const bool flat = cost - cy <= 1e-12 * cost;
      x = y;
      H = Hy;
      g = gy;
      cost = cy;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (tiny || (flat && it > 0)) break;
    } else {
      if (tiny) break;
      lambda *= 10;
      if (lambda > 1e12) break;
    }
  }
  return x;
}


struct RobustFit {
  Rigid x;
  std::vector<char> inlier;
  std::vector<double> s;  // whitened residual norms, every observation
  double scale = 1;
  int iterations = 0;
};

std::vector<double> whitenedNorms(const Problem& pb, const Rigid& x) {
  std::vector<double> s(static_cast<std::size_t>(pb.n));
  for (int i = 0; i < pb.n; ++i) s[static_cast<std::size_t>(i)] = whitened(pb, i, x).norm();
  return s;
}

double robustScale(const std::vector<double>& s, const std::vector<char>& mask) {
  std::vector<double> v;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (mask[i]) v.push_back(s[i]);
  // Floor 1: never call a sample an outlier for residuals its stated covariance explains.
  return std::max(1.0, median(v) / kMedianWhitenedNorm);
}

/// Robust rigid solve on the samples in `prior`: closed form (or x0), Cauchy IRLS on the
/// whitened residuals (scale from their median), then a chi-square gate and plain least
/// squares on the inliers, repeated until the inlier set is stable.
RobustFit robustFit(const Problem& pb, const std::vector<char>& prior, const Rigid* x0,
                    const HandEyeOptions& opt, const std::string& context) {
  const bool estimate_p = !opt.sphere_center.has_value();
  checkObservability(pb, prior, estimate_p, opt, context);
  RobustFit f;
  f.x = x0 ? *x0 : closedForm(pb, prior, opt.sphere_center);
  for (int pass = 0; pass < 2; ++pass) {
    f.scale = robustScale(whitenedNorms(pb, f.x), prior);
    f.x = refine(pb, prior, f.x, estimate_p, Loss::Cauchy, kCauchyC * f.scale, opt.max_iterations,
                 &f.iterations);
  }
  f.s = whitenedNorms(pb, f.x);
  f.scale = robustScale(f.s, prior);
  const double gate = opt.outlier_gate * f.scale;
  f.inlier = prior;
  for (int loop = 0; loop < 6; ++loop) {
    std::vector<char> in(prior.size(), 0);
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = prior[i] && f.s[i] <= gate;
    if (loop > 0 && in == f.inlier) break;
    f.inlier = in;
    const int rejected = countMask(prior) - countMask(in);
    checkObservability(pb, in, estimate_p, opt,
                       context + ", after rejecting " + std::to_string(rejected) + " outliers");
    f.x =
        refine(pb, f.inlier, f.x, estimate_p, Loss::Squared, 0, opt.max_iterations, &f.iterations);
    f.s = whitenedNorms(pb, f.x);
  }
  return f;
}

/// Score to compare fits with different sides: truncated quadratic of the whitened residuals.
double truncatedCost(const std::vector<double>& s, const std::vector<char>& mask, double cap) {
  double c = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (mask[i]) c += std::min(s[i] * s[i], cap * cap);
  return c;
}


// --- validation -------------------------------------------------------------------------

void validate(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  validateHandEyeOptions(opt);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const HandEyeObservation& o = obs[i];
    const std::string where = "observation " + std::to_string(i) + ": ";
    if (!std::isfinite(o.x) || !std::isfinite(o.z) || !std::isfinite(o.d))
      throw InvalidInput(where + "centre (x, d, z) is not finite");
    if (o.d < 0) throw InvalidInput(where + "d = " + fmt(o.d) + ", expected >= 0");
    if (o.side != 1 && o.side != -1 && o.side != kSideAuto)
      throw InvalidInput(where + "side " + std::to_string(o.side) +
                         ", expected +1, -1 or auto (0)");
    if (!o.T_BE.matrix().allFinite()) throw InvalidInput(where + "robot pose is not finite");
    const Eigen::Matrix3d R = o.T_BE.linear();
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
    if (orth > 1e-6 || R.determinant() < 0)
      throw InvalidInput(
          where + "robot pose rotation is not orthonormal (|R^T R - I| = " + fmt(orth, 9) + ")");
    const Eigen::Matrix3d& C = o.covariance;
    if (!C.allFinite() || (C - C.transpose()).norm() > 1e-9 * (1 + C.norm()))
      throw InvalidInput(where + "centre covariance is not finite and symmetric");
    const Eigen::Matrix3d S = C + opt.robot_sigma * opt.robot_sigma * Eigen::Matrix3d::Identity();
    Eigen::LLT<Eigen::Matrix3d> llt(S);
    if (llt.info() != Eigen::Success || S.diagonal().minCoeff() <= 0)
      throw InvalidInput(where + "centre covariance (+ robot noise) is not positive definite");
  }
}

// --- Best ------------------------------------------------------------------------------

struct SideChoice {
  std::vector<Side> sides;
  RobustFit fit;
  Problem pb;
};

/// Sides for kSideAuto observations. Starts: (a) the known-side samples plus the auto ones
/// with the smallest d (where the sign barely matters), (b) all auto = +1, (c) all auto = -1;
/// from each, alternate "fit, then choose each auto sign by the smaller residual" until the
/// signs are stable; keep the start whose result has the lowest truncated whitened cost.
SideChoice chooseSides(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  const int n = static_cast<int>(obs.size());
  std::vector<int> autos;
  for (int i = 0; i < n; ++i)
    if (obs[static_cast<std::size_t>(i)].side == kSideAuto) autos.push_back(i);
  std::vector<Side> base(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    base[static_cast<std::size_t>(i)] = obs[static_cast<std::size_t>(i)].side;
  const std::vector<char> all(static_cast<std::size_t>(n), 1);

  auto alternate = [&](std::vector<Side> sides, const std::vector<char>& first_mask) {
    SideChoice sc;
    sc.pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma);
    RobustFit f = robustFit(sc.pb, first_mask, nullptr, opt, "automatic sides");
    for (int round = 0; round < 8; ++round) {
      bool changed = false;
      const Problem plus = buildProblem(obs, std::vector<Side>(static_cast<std::size_t>(n), +1),
                                        opt.setup, opt.robot_sigma);
      for (int i : autos) {
        const Eigen::Vector3d cp = centreWithSide(obs[static_cast<std::size_t>(i)], +1);
        const Eigen::Vector3d cm = centreWithSide(obs[static_cast<std::size_t>(i)], -1);
        const Eigen::Vector3d q = targetPoint(plus, i, f.x.p);
        const Side s = (f.x.R * cp + f.x.t - q).norm() <= (f.x.R * cm + f.x.t - q).norm() ? +1 : -1;
        if (s != sides[static_cast<std::size_t>(i)]) changed = true;
        sides[static_cast<std::size_t>(i)] = s;
      }
      if (!changed && round > 0) break;
      sc.pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma);
      f = robustFit(sc.pb, all, &f.x, opt, "automatic sides");
    }
    sc.sides = sides;
    sc.fit = f;
    return sc;
  };

  std::vector<SideChoice> results;
  // (a) small-d start; accepted at once when it explains the data (robust scale <= 1.5 and
  // at most a fifth of the samples rejected), else compared with the global starts.
  {
    std::vector<int> by_d = autos;
    std::sort(by_d.begin(), by_d.end(), [&](int a, int b) {
      return obs[static_cast<std::size_t>(a)].d < obs[static_cast<std::size_t>(b)].d;
    });
    std::vector<char> mask(static_cast<std::size_t>(n), 0);
    int count = 0;
    for (int i = 0; i < n; ++i)
      if (base[static_cast<std::size_t>(i)] != kSideAuto)
        mask[static_cast<std::size_t>(i)] = 1, ++count;
    const int want =
        std::max(minSamples(!opt.sphere_center) + 3, count + static_cast<int>(autos.size()) / 3);
    std::vector<Side> sides = base;
    for (int i : autos) sides[static_cast<std::size_t>(i)] = +1;
    for (std::size_t k = 0; k < by_d.size() && count < want; ++k, ++count)
      mask[static_cast<std::size_t>(by_d[k])] = 1;
    try {
      results.push_back(alternate(sides, mask));
      const RobustFit& f = results.back().fit;
      if (f.scale <= 1.5 && 5 * (n - countMask(f.inlier)) <= n) return results.back();
    } catch (const DegenerateData&) {
      // the small-d subset alone is too weak: rely on the global starts below
    }
  }
  for (const Side start : {+1, -1}) {
    std::vector<Side> sides = base;
    for (int i : autos) sides[static_cast<std::size_t>(i)] = start;
    try {
      results.push_back(alternate(sides, all));
    } catch (const DegenerateData&) {
      if (start == -1 && results.empty()) throw;
    }
  }
  double best_scale = std::numeric_limits<double>::infinity();
  for (const SideChoice& r : results) best_scale = std::min(best_scale, r.fit.scale);
  const double cap = opt.outlier_gate * best_scale;
  std::size_t best = 0;
  for (std::size_t k = 1; k < results.size(); ++k)
    if (truncatedCost(results[k].fit.s, all, cap) < truncatedCost(results[best].fit.s, all, cap))
      best = k;
  return results[best];
}

void solveBest(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
               HandEyeSolution& sol) {
  const int n = static_cast<int>(obs.size());
  const bool estimate_p = !opt.sphere_center.has_value();
  const std::vector<char> all(static_cast<std::size_t>(n), 1);
  bool any_auto = false;
  for (const HandEyeObservation& o : obs) any_auto |= o.side == kSideAuto;
  Problem pb;
  RobustFit f;
  std::vector<Side> sides;
  if (any_auto) {
    SideChoice sc = chooseSides(obs, opt);
    pb = std::move(sc.pb);
    f = std::move(sc.fit);
    sides = sc.sides;
  } else {
    for (const HandEyeObservation& o : obs) sides.push_back(o.side);
    pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma);
    f = robustFit(pb, all, nullptr, opt, std::to_string(n) + " samples");
  }
  sol.sides = sides;
  sol.matrix.setIdentity();
  sol.matrix.topLeftCorner<3, 3>() = f.x.R;
  sol.matrix.topRightCorner<3, 1>() = f.x.t;
  sol.sphere_center = f.x.p;
  sol.sphere_center_estimated = estimate_p;
  sol.iterations = f.iterations;
  sol.robust_scale = f.scale;
  const double gate = opt.outlier_gate * f.scale;
  for (int i = 0; i < n; ++i) {
    const double e = residualMm(pb, i, f.x);
    sol.residuals.push_back(e);
    const bool in = f.inlier[static_cast<std::size_t>(i)];
    sol.weights.push_back(in ? 1.0 : 0.0);
    const double s_i = f.s[static_cast<std::size_t>(i)];
    sol.thresholds_mm.push_back(s_i > 0 ? gate * e / s_i : std::numeric_limits<double>::quiet_NaN());
    if (in) {
      sol.reasons.emplace_back();
    } else {
      const double s = f.s[static_cast<std::size_t>(i)];
      const double thr_mm = s > 0 ? gate * e / s : 0;
      sol.reasons.push_back("residual " + fmt(e) + " mm > threshold " + fmt(thr_mm) +
                            " mm (whitened " + fmt(s, 2) + " > gate " + fmt(gate, 2) + ")");
    }
  }
  // Covariance and observability at the solution (plain least squares on the inliers).
  Mat9 H;
  Vec9 g;
  normalEquations(pb, f.inlier, f.x, Loss::Squared, 0, &H, &g);
  const int k = estimate_p ? 9 : 6;
  const int m = countMask(f.inlier);
  const Eigen::MatrixXd Hk = H.topLeftCorner(k, k);
  sol.condition_number = scaledCondition(Hk);
  const int dof = 3 * m - k;
  if (dof > 0 && opt.covariance) {
    // s^2 (J^T J)^-1, or with the residuals' excess as smooth robot error (issue 10)
    detail::CovarianceInput in;
    const Eigen::Matrix3d Rt = f.x.R.transpose();
    for (int i = 0; i < n; ++i) {
      const std::size_t si = static_cast<std::size_t>(i);
      if (!f.inlier[si]) continue;
      const Eigen::Vector3d u = Rt * (targetPoint(pb, i, f.x.p) - f.x.t);
      const Eigen::Matrix3d& W = pb.W[si];
      Eigen::Matrix<double, 3, 9> J;
      J.block<3, 3>(0, 0) = -W * skew(u);
      J.block<3, 3>(0, 3) = W * Rt;
      J.block<3, 3>(0, 6) = -W * Rt * pb.A[si];
      in.J.push_back(J.leftCols(k));
      in.r.push_back(W * (pb.c[si] - u));
      in.G.push_back(detail::robotErrorGain(opt.setup, W, f.x.R, obs[si].T_BE.linear()));
      in.T_BE.push_back(obs[si].T_BE);
    }
    Mat9 cov = Mat9::Zero();
    cov.topLeftCorner(k, k) = detail::honestCovariance(in);
    Mat9 T = Mat9::Identity();
    T.topLeftCorner<3, 3>() = f.x.R;  // body-frame rotation -> parent-frame axes
    sol.covariance = T * cov * T.transpose();
    sol.covariance_valid = sol.covariance.allFinite();
    const Vec9 sd = sol.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    sol.sigma_rotation_deg = Eigen::Vector3d(sd.head<3>() * 180.0 / kPi);
    sol.sigma_translation_mm = Eigen::Vector3d(sd.segment<3>(3));
    if (estimate_p) sol.sigma_sphere_center_mm = Eigen::Vector3d(sd.tail<3>());
  }
}

// --- the paper's methods ----------------------------------------------------------------

void solvePaper(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                HandEyeSolution& sol) {
  const int n = static_cast<int>(obs.size());
  const bool reweight = opt.method == HandEyeMethod::Paper;
  const std::string name = toString(opt.method);
  const std::vector<char> all(static_cast<std::size_t>(n), 1);
  if (n < 4)
    throw DegenerateData(name + ": " + std::to_string(n) +
                         " usable samples, need at least 4 (affine: 12 unknowns)");
  // Sides: the affine model can absorb a global mirror of y, so automatic sides are chosen
  // with the rigid robust solve whatever the method.
  std::vector<Side> sides;
  bool any_auto = false;
  for (const HandEyeObservation& o : obs) {
    sides.push_back(o.side);
    any_auto |= o.side == kSideAuto;
  }
  if (any_auto) {
    sides = chooseSides(obs, opt).sides;
    sol.notes.push_back("automatic sides chosen with the rigid robust solve (method best)");
  }
  const Problem pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma);
  Eigen::Vector3d p;
  if (opt.sphere_center) {
    p = *opt.sphere_center;
  } else {
    checkObservability(pb, all, true, opt, name + ", sphere centre estimation");
    p = closedForm(pb, all, std::nullopt).p;
    sol.notes.push_back(
        "sphere centre not given: estimated first with the rigid closed form "
        "(relaxed linear solve projected onto SO(3)), then held fixed");
  }
  Eigen::Matrix3Xd src(3, n), tgt(3, n);
  for (int i = 0; i < n; ++i) {
    src.col(i) = pb.c[static_cast<std::size_t>(i)];
    tgt.col(i) = targetPoint(pb, i, p);
  }
  auto solveWith = [&](const Eigen::VectorXd& prior, ReweightResult* out) {
    try {
      if (reweight) {
        *out = estimateReweighted(src, tgt, prior, PairedModel::Affine);
      } else {
        out->matrix = estimateAffineWeighted(src, tgt, prior);
        out->weights = prior;
        out->residuals = pairedResiduals(out->matrix, src, tgt);
      }
    } catch (const DegenerateData& e) {
      throw DegenerateData(name + ": " + e.what());
    }
  };
  ReweightResult r;
  solveWith(Eigen::VectorXd::Ones(n), &r);
  sol.matrix = r.matrix;
  sol.sphere_center = p;
  sol.sphere_center_estimated = !opt.sphere_center;
  sol.sides = sides;
  sol.iterations = r.iterations;
  for (int i = 0; i < n; ++i) {
    sol.residuals.push_back(r.residuals(i));
    sol.weights.push_back(r.weights(i));
    sol.thresholds_mm.push_back(reweight ? r.threshold : std::numeric_limits<double>::quiet_NaN());
    sol.reasons.push_back(r.weights(i) > 0
                              ? std::string()
                              : "residual " + fmt(r.residuals(i)) + " mm >= threshold " +
                                    fmt(r.threshold) + " mm (2 x mean, Liu 2021 eq. 12)");
  }
  // Observability and translation uncertainty of the weighted linear solve (per output row).
  Eigen::MatrixXd X(n, 4);
  X << src.transpose(), Eigen::VectorXd::Ones(n);
  const Eigen::MatrixXd N = X.transpose() * r.weights.asDiagonal() * X;
  sol.condition_number = scaledCondition(N);
  const int used = static_cast<int>((r.weights.array() > 0).count());
  if (used > 4) {
    const Eigen::Matrix4d Ninv = N.ldlt().solve(Eigen::Matrix4d::Identity());
    Eigen::Vector3d st;
    for (int row = 0; row < 3; ++row) {
      double ss = 0;
      for (int i = 0; i < n; ++i) {
        const double e =
            r.matrix.row(row).head<3>().dot(src.col(i)) + r.matrix(row, 3) - tgt(row, i);
        ss += r.weights(i) * e * e;
      }
      // weights sum to n: sum w e^2 / (used - 4) estimates the per-unit-weight variance
      st(row) = std::sqrt(ss / (used - 4) * Ninv(3, 3));
    }
    sol.sigma_translation_mm = st;
  }
}

/// Leave-one-out as a user would measure it (issue 10): every observation is held out in
/// turn, the ones the full solve rejected included, and the method's whole solve (start,
/// robust weights, gate or eq. 11-13 reweighting, automatic sides, sphere centre) runs on
/// the others; the held-out sample is predicted on the side the full solve gave it. Folds
/// the solver refuses (too few samples left, degenerate poses) give no figure. Each fold is
/// a cold solve, so the figure is exactly that of re-running the calibration without the
/// sample (bench/realdata/loo.cpp); a warm start from the full solution would be cheaper
/// but can keep the full solve's inlier set and side choices, which is what made the old
/// figure read low.
void honestLeaveOneOut(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                       HandEyeSolution& sol) {
  const std::size_t n = obs.size();
  if (n < 2) return;
  HandEyeOptions fold_options = opt;
  fold_options.leave_one_out = false;
  fold_options.covariance = false;
  AlignedVector<HandEyeObservation> fold;
  fold.reserve(n - 1);
  double sum = 0, mx = 0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) {
    fold.clear();
    for (std::size_t j = 0; j < n; ++j)
      if (j != k) fold.push_back(obs[j]);
    HandEyeSolution s;
    try {
      if (opt.method == HandEyeMethod::Best)
        solveBest(fold, fold_options, s);
      else
        solvePaper(fold, fold_options, s);
    } catch (const DegenerateData&) {
      continue;
    }
    HandEyeObservation held = obs[k];
    if (k < sol.sides.size()) held.side = sol.sides[k];
    const double e = handEyeResidual(opt.setup, s.matrix, s.sphere_center, held);
    if (!std::isfinite(e)) continue;
    sum += e;
    mx = std::max(mx, e);
    ++count;
  }
  if (count == 0) return;
  sol.loo_mean = sum / static_cast<double>(count);
  sol.loo_max = mx;
}

}  // namespace

HandEyeMethod parseHandEyeMethod(const std::string& name) {
  if (name == "paper-baseline") return HandEyeMethod::PaperBaseline;
  if (name == "paper") return HandEyeMethod::Paper;
  if (name == "best") return HandEyeMethod::Best;
  throw InvalidInput("unknown method '" + name + "', expected paper-baseline, paper or best");
}

std::string toString(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::PaperBaseline:
      return "paper-baseline";
    case HandEyeMethod::Paper:
      return "paper";
    case HandEyeMethod::Best:
      break;
  }
  return "best";
}

HandEyeSolution solveHandEye(const AlignedVector<HandEyeObservation>& observations,
                             const HandEyeOptions& options) {
  validate(observations, options);
  HandEyeSolution sol;
  if (options.method == HandEyeMethod::Best)
    solveBest(observations, options, sol);
  else
    solvePaper(observations, options, sol);
  if (options.leave_one_out) honestLeaveOneOut(observations, options, sol);
  return sol;
}

double handEyeResidual(Setup setup, const Eigen::Matrix4d& matrix,
                       const Eigen::Vector3d& sphere_center, const HandEyeObservation& obs) {
  auto one = [&](Side s) {
    const Eigen::Vector3d c = centreWithSide(obs, s);
    const Eigen::Vector3d mc = matrix.topLeftCorner<3, 3>() * c + matrix.topRightCorner<3, 1>();
    if (setup == Setup::EyeToHand) return (mc - obs.T_BE * sphere_center).norm();
    return (obs.T_BE * mc - sphere_center).norm();
  };
  if (obs.side == kSideAuto) return std::min(one(+1), one(-1));
  return one(obs.side);
}

}  // namespace spherecal
