// SPDX-License-Identifier: BSD-3-Clause
// The gates of the hand-eye solve: the robust rigid fit (Cauchy IRLS + chi-square gate), the
// extended models' gate, and the side choice built on the rigid fit. Every least-squares
// step is the one Levenberg-Marquardt (refine). Overview: hand_eye_solver.h.
#include <algorithm>
#include <limits>
#include <string>

#include "hand_eye_solver.h"

namespace spherecal::detail {

namespace {

/// Where the Cauchy passes stop: a predicted (or accepted) decrease below this fraction of the
/// cost. They only choose the robust scale and, through the gate, the first inlier set; the
/// least squares on the inliers after them runs to kRefineTolerance (1e-12), and its result is the
/// solution. 1e-8 instead of 1e-12 saves 6 % of a batch; the gate thresholds move by at most
/// 1.5e-4 of their value, no inlier set changed on any preset or real set (1e-6 changed one
/// fold's; bench/README.md, "The robust stage's tolerance").
constexpr double kRobustStageTolerance = 1e-8;

/// Score to compare fits with different sides: truncated quadratic of the whitened residuals.
double truncatedCost(const std::vector<double>& s, const std::vector<char>& mask, double cap) {
  double c = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (mask[i]) c += std::min(s[i] * s[i], cap * cap);
  return c;
}

/// From `sides`, alternate "fit, then choose each auto sign by the smaller residual" until
/// the signs are stable (at most 8 rounds).
SideChoice alternateSides(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                          const std::vector<int>& autos, std::vector<Side> sides,
                          const std::vector<char>& first_mask) {
  const std::size_t n = obs.size();
  const std::vector<char> all(n, 1);
  SideChoice sc;
  sc.pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
  RobustFit f = robustFit(sc.pb, first_mask, nullptr, opt, "automatic sides");
  for (int round = 0; round < 8; ++round) {
    bool changed = false;
    const Problem plus = buildProblem(obs, std::vector<Side>(n, Side::Plus), opt.setup, opt.robot_sigma, !opt.sphere_center);
    for (int i : autos) {
      const std::size_t si = static_cast<std::size_t>(i);
      const Eigen::Vector3d cp = centerWithSide(obs[si], Side::Plus);
      const Eigen::Vector3d cm = centerWithSide(obs[si], Side::Minus);
      const Eigen::Vector3d q = targetPoint(plus, i, f.x.p);
      const Side s = (f.x.R * cp + f.x.t - q).norm() <= (f.x.R * cm + f.x.t - q).norm() ? Side::Plus : Side::Minus;
      if (s != sides[si]) changed = true;
      sides[si] = s;
    }
    if (!changed && round > 0) break;
    sc.pb = buildProblem(obs, sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
    f = robustFit(sc.pb, all, &f.x, opt, "automatic sides");
  }
  sc.sides = sides;
  sc.fit = f;
  return sc;
}

}  // namespace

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

RobustFit robustFit(const Problem& pb, const std::vector<char>& prior, const Rigid* x0,
                    const HandEyeOptions& opt, const std::string& context) {
  const bool estimate_p = !opt.sphere_center.has_value();
  checkObservability(pb, prior, estimate_p, opt, context);
  RobustFit f;
  f.x = x0 ? *x0 : closedForm(pb, prior, opt.sphere_center);
  if (!x0 && estimate_p) f.closed_form_p = f.x.p;
  // The second pass re-reads the scale at the first's result; when it is the same (both at the
  // floor 1, often), its refine starts from the normal equations the first ended at.
  RigidLmPoint end;
  for (int pass = 0; pass < 2; ++pass) {
    const double scale = robustScale(whitenedNorms(pb, f.x), prior);
    const bool same = pass > 0 && scale == f.scale;
    f.scale = scale;
    f.x = refineRigid(pb, prior, f.x, Loss::Cauchy, kCauchyC * f.scale, opt.max_iterations, &f.iterations,
                      same ? &end : nullptr, pass == 0 ? &end : nullptr, kRobustStageTolerance);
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
    f.x = refine(pb, f.inlier, f.x, Loss::Squared, 0, opt.max_iterations, &f.iterations);
    f.s = whitenedNorms(pb, f.x);
  }
  return f;
}

RobustFit extendedFit(const Problem& pb, const std::vector<char>& prior, const Rigid& x0,
                      const HandEyeOptions& opt, const std::string& name) {
  const std::size_t n = prior.size();
  const std::vector<char> all(n, 1);
  const int need = minHandEyeObservations(pb.estimate_p);
  RobustFit f;
  f.inlier = prior;
  f.x = refine(pb, f.inlier, x0, Loss::Squared, 0, opt.max_iterations, &f.iterations);
  for (int loop = 0; loop < 6; ++loop) {
    f.s = whitenedNorms(pb, f.x);
    f.scale = robustScale(f.s, all);
    std::vector<char> in(n, 0);
    for (std::size_t i = 0; i < n; ++i) in[i] = f.s[i] <= opt.outlier_gate * f.scale;
    if (in == f.inlier) break;
    if (countMask(in) < need)
      throw DegenerateData(name + ": after the gate, fewer than " + std::to_string(need) + " samples remain");
    f.inlier = in;
    f.x = refine(pb, f.inlier, f.x, Loss::Squared, 0, opt.max_iterations, &f.iterations);
  }
  f.s = whitenedNorms(pb, f.x);
  return f;
}

/// Sides for kSideAuto observations. Starts: (a) the known-side samples plus the auto ones
/// with the smallest d (where the sign barely matters), (b) all auto = +1, (c) all auto = -1;
/// from each, alternateSides; keep the start whose result has the lowest truncated whitened
/// cost.
SideChoice chooseSides(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  const int n = static_cast<int>(obs.size());
  std::vector<int> autos;
  std::vector<Side> base;
  for (int i = 0; i < n; ++i) {
    base.push_back(obs[static_cast<std::size_t>(i)].side);
    if (base.back() == kSideAuto) autos.push_back(i);
  }
  const std::vector<char> all(static_cast<std::size_t>(n), 1);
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
      if (base[static_cast<std::size_t>(i)] != kSideAuto) mask[static_cast<std::size_t>(i)] = 1, ++count;
    const int want = std::max(minHandEyeObservations(!opt.sphere_center) + 3, count + static_cast<int>(autos.size()) / 3);
    std::vector<Side> sides = base;
    for (int i : autos) sides[static_cast<std::size_t>(i)] = Side::Plus;
    for (std::size_t k = 0; k < by_d.size() && count < want; ++k, ++count) mask[static_cast<std::size_t>(by_d[k])] = 1;
    try {
      results.push_back(alternateSides(obs, opt, autos, sides, mask));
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
      results.push_back(alternateSides(obs, opt, autos, sides, all));
    } catch (const DegenerateData&) {
      if (start == Side::Minus && results.empty()) throw;
    }
  }
  double best_scale = std::numeric_limits<double>::infinity();
  for (const SideChoice& r : results) best_scale = std::min(best_scale, r.fit.scale);
  const double cap = opt.outlier_gate * best_scale;
  std::size_t best = 0;
  for (std::size_t k = 1; k < results.size(); ++k)
    if (truncatedCost(results[k].fit.s, all, cap) < truncatedCost(results[best].fit.s, all, cap)) best = k;
  return results[best];
}

SideChoice rigidStart(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  for (const HandEyeObservation& o : obs)
    if (o.side == kSideAuto) return chooseSides(obs, opt);
  SideChoice sc;
  for (const HandEyeObservation& o : obs) sc.sides.push_back(o.side);
  sc.pb = buildProblem(obs, sc.sides, opt.setup, opt.robot_sigma, !opt.sphere_center);
  const std::vector<char> all(obs.size(), 1);
  sc.fit = robustFit(sc.pb, all, nullptr, opt, std::to_string(obs.size()) + " samples");
  return sc;
}

}  // namespace spherecal::detail
