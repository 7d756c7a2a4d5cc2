// SPDX-License-Identifier: BSD-3-Clause
// The one honest leave-one-out of the hand-eye solve: the fold runner every method and model
// goes through, on threads. Overview: hand_eye_solver.h.
#include <algorithm>
#include <atomic>
#include <cmath>

#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/parallel.h"
#include "spherecal/registration/detail/fold_threads.h"

namespace spherecal::detail {

namespace {
std::atomic<unsigned> g_fold_threads{1};
}  // namespace

void setFoldThreads(unsigned threads) { g_fold_threads = threads ? threads : 1; }
unsigned foldThreads() { return g_fold_threads; }

/// Leave-one-out as a user would measure it: every observation is held out in
/// turn, the ones the full solve rejected included, and the whole solve (start, robust
/// weights, gate or eq. 11-13 reweighting, automatic sides, sphere centre) runs on the
/// others. Each fold is a cold solve, so the figure is exactly that of re-running the
/// calibration without the sample (bench/realdata/loo.cpp); a warm start from the full
/// solution would be cheaper but can keep the full solve's inlier set and side choices,
/// which makes the figure read low. Folds run on foldThreads() threads, each into its own
/// slot, so the figures do not depend on the thread count.
void forEachFold(const AlignedVector<HandEyeObservation>& obs,
                 const std::function<void(std::size_t, const AlignedVector<HandEyeObservation>&)>& fold) {
  const std::size_t n = obs.size();
  auto run = [&](std::size_t k, AlignedVector<HandEyeObservation>& rest) {
    rest.clear();
    for (std::size_t j = 0; j < n; ++j)
      if (j != k) rest.push_back(obs[j]);
    fold(k, rest);
  };
  const unsigned threads = static_cast<unsigned>(std::min<std::size_t>(foldThreads(), n));
  if (threads <= 1) {
    AlignedVector<HandEyeObservation> rest;
    rest.reserve(n);
    for (std::size_t k = 0; k < n; ++k) run(k, rest);
    return;
  }
  // An error other than a refused fold is rethrown for the lowest fold, as the serial loop
  // would have (parallelFor); each worker thread keeps one buffer for its folds.
  parallelFor(n, threads, [&](std::size_t k) {
    thread_local AlignedVector<HandEyeObservation> rest;
    run(k, rest);
  });
}

bool foldFigures(const std::vector<double>& errors, double& mean, double& max) {
  double sum = 0, mx = 0;
  int count = 0;
  for (double e : errors)
    if (std::isfinite(e)) {
      sum += e;
      mx = std::max(mx, e);
      ++count;
    }
  if (count == 0) return false;
  mean = sum / count;
  max = mx;
  return true;
}

/// One method's folds: the held-out sample is predicted on the side the full solve gave it;
/// folds the solver refuses (too few samples left, degenerate poses) give no figure.
void honestLeaveOneOut(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                       HandEyeMethod method, HandEyeSolution& sol) {
  const std::size_t n = obs.size();
  if (n < 2) return;
  // A fold only predicts: no covariance. It cannot nest a leave-one-out: leave_one_out is read
  // by the entry points alone, never by solveMethod.
  HandEyeOptions fold_options = opt;
  fold_options.covariance = false;
  std::vector<double> errors(n, kNaN);
  forEachFold(obs, [&](std::size_t k, const AlignedVector<HandEyeObservation>& fold) {
    HandEyeSolution s;
    try {
      s = solveMethod(fold, fold_options, method, true);
    } catch (const DegenerateData&) {
      return;
    }
    HandEyeObservation held = obs[k];
    if (k < sol.sides.size()) held.side = sol.sides[k];
    errors[k] = handEyeResidual(opt.setup, s.transform, s.sphere_center, held);
  });
  double mean = 0, max = 0;
  if (!foldFigures(errors, mean, max)) return;
  sol.loo_mean = mean;
  sol.loo_max = max;
}

}  // namespace spherecal::detail
