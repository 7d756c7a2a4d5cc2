// SPDX-License-Identifier: BSD-3-Clause
// Honest leave-one-out of a hand-eye solve. Overview: hand_eye_solver.h.
#include <algorithm>
#include <cmath>

#include "hand_eye_solver.h"
#include "spherecal/error.h"

namespace spherecal::detail {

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
        solveBest(fold, fold_options, s, true);  // predicts only
      else
        solvePaper(fold, fold_options, s);
    } catch (const DegenerateData&) {
      continue;
    }
    HandEyeObservation held = obs[k];
    if (k < sol.sides.size()) held.side = sol.sides[k];
    const double e = handEyeResidual(opt.setup, s.transform, s.sphere_center, held);
    if (!std::isfinite(e)) continue;
    sum += e;
    mx = std::max(mx, e);
    ++count;
  }
  if (count == 0) return;
  sol.loo_mean = sum / static_cast<double>(count);
  sol.loo_max = mx;
}

}  // namespace spherecal::detail
