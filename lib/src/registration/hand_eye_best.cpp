// SPDX-License-Identifier: BSD-3-Clause
// Method `best`: automatic side choice and the robust rigid solve with its covariance.
// Overview: hand_eye_solver.h.
#include <algorithm>
#include <limits>
#include <string>

#include "hand_eye_solver.h"
#include "spherecal/error.h"

namespace spherecal::detail {

namespace {

/// Score to compare fits with different sides: truncated quadratic of the whitened residuals.
double truncatedCost(const std::vector<double>& s, const std::vector<char>& mask, double cap) {
  double c = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (mask[i]) c += std::min(s[i] * s[i], cap * cap);
  return c;
}

}  // namespace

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
      const Problem plus = buildProblem(obs, std::vector<Side>(static_cast<std::size_t>(n), Side::Plus),
                                        opt.setup, opt.robot_sigma);
      for (int i : autos) {
        const Eigen::Vector3d cp = centerWithSide(obs[static_cast<std::size_t>(i)], Side::Plus);
        const Eigen::Vector3d cm = centerWithSide(obs[static_cast<std::size_t>(i)], Side::Minus);
        const Eigen::Vector3d q = targetPoint(plus, i, f.x.p);
        const Side s = (f.x.R * cp + f.x.t - q).norm() <= (f.x.R * cm + f.x.t - q).norm() ? Side::Plus : Side::Minus;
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
    for (int i : autos) sides[static_cast<std::size_t>(i)] = Side::Plus;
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
  for (const Side start : {Side::Plus, Side::Minus}) {
    std::vector<Side> sides = base;
    for (int i : autos) sides[static_cast<std::size_t>(i)] = start;
    try {
      results.push_back(alternate(sides, all));
    } catch (const DegenerateData&) {
      if (start == Side::Minus && results.empty()) throw;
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
               HandEyeSolution& sol, bool predict_only) {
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
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = f.x.R;
  T.translation() = f.x.t;
  sol.transform = ScannerTransform::rigid(T);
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
    if (predict_only) continue;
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
  if (predict_only) return;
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
    for (int i = 0; i < n; ++i) {
      const std::size_t si = static_cast<std::size_t>(i);
      if (!f.inlier[si]) continue;
      Eigen::Matrix<double, 3, 9> J;
      const Eigen::Vector3d r = whitenedJacobian(pb, i, f.x, &J);
      in.J.push_back(J.leftCols(k));
      in.r.push_back(r);
      in.G.push_back(detail::robotErrorGain(opt.setup, pb.W[si], f.x.R, obs[si].T_BE.linear()));
      in.T_BE.push_back(obs[si].T_BE);
      in.c.push_back(pb.c[si]);
      in.W.push_back(pb.W[si]);
      in.r_section.push_back(obs[si].r);
      in.bow.push_back(obs[si].bow_response);
    }
    in.bow_prior = opt.bow_curvature_sd;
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

}  // namespace spherecal::detail
