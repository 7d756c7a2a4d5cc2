// SPDX-License-Identifier: BSD-3-Clause
// The choice among the hand-eye models (issue 10): each model's honest leave-one-out on the
// dataset itself, and the over-fitting guard. The models: hand_eye_models.cpp.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

#include "hand_eye_math.h"
#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/registration/detail/fold_threads.h"
#include "spherecal/registration/hand_eye_models.h"

namespace spherecal {

using detail::fmt;
namespace {
using detail::kNaN;
std::atomic<unsigned> g_fold_threads{1};
}  // namespace

namespace detail {
void setFoldThreads(unsigned threads) { g_fold_threads = threads ? threads : 1; }
unsigned foldThreads() { return g_fold_threads; }
}  // namespace detail

HandEyeModelSolution solveHandEyeModels(const AlignedVector<HandEyeObservation>& given_obs,
                                        const HandEyeOptions& given, const HandEyeModelOptions& mopt) {
  // The noise model once, from the rigid solve (issue 23); every model and fold uses it.
  const RobotNoiseEstimate noise = estimateRobotNoise(given_obs, given);
  const HandEyeOptions options = detail::withRobotNoise(given, noise);
  const AlignedVector<HandEyeObservation> obs = detail::withNoiseModel(given_obs, noise);
  std::optional<HandEyeModel> fixed = mopt.model;
  if (mopt.estimate_radius) {
    if (fixed && *fixed != HandEyeModel::RigidRadius)
      throw InvalidInput("model " + toString(*fixed) +
                         " cannot estimate the sphere radius (sphere.radius: estimate needs rigid+radius)");
    fixed = HandEyeModel::RigidRadius;
  }
  const HandEyeSolution rigid = detail::solveWithMethod(obs, options, HandEyeMethod::Best);
  const std::vector<HandEyeModel> models =
      options.leave_one_out ? allHandEyeModels() : std::vector<HandEyeModel>{fixed.value_or(HandEyeModel::Rigid)};
  std::vector<HandEyeModelSolution, Eigen::aligned_allocator<HandEyeModelSolution>> full;
  std::vector<HandEyeModelScore> scores;
  for (HandEyeModel m : models) {
    HandEyeModelScore sc;
    sc.model = m;
    // rigid+scale's covariance matters only when it is chosen (then it is solved again with
    // it, below, to the same bits); rigid+radius needs its own for the radius check.
    HandEyeOptions model_options = options;
    if (m == HandEyeModel::RigidScale && !fixed) model_options.covariance = false;
    try {
      full.push_back(detail::solveModel(obs, model_options, m, mopt, &rigid));
      sc.available = true;
    } catch (const DegenerateData& e) {
      if (fixed && m == *fixed) throw DegenerateData(toString(m) + ": " + e.what());
      full.emplace_back();
      sc.reason = e.what();
    } catch (const InvalidInput& e) {
      if (fixed && m == *fixed) throw;
      full.emplace_back();
      sc.reason = e.what();
    }
    scores.push_back(sc);
  }

  // Honest leave-one-out per model: every sample held out in turn (gate-rejected ones too),
  // the whole solve (rigid robust start, this model's gate) run on the others; one rigid
  // solve per fold is shared by the rigid family.
  const std::size_t n = obs.size();
  if (options.leave_one_out && n >= 2) {
    for (HandEyeModelScore& sc : scores) sc.fold_errors.assign(n, kNaN);
    HandEyeOptions fold_options = options;
    fold_options.covariance = false;  // a fold only predicts
    auto runFold = [&](std::size_t k, AlignedVector<HandEyeObservation>& fold) {
      fold.clear();
      for (std::size_t j = 0; j < n; ++j)
        if (j != k) fold.push_back(obs[j]);
      std::optional<HandEyeSolution> fold_rigid;
      try {
        fold_rigid = detail::solveWithMethod(fold, fold_options, HandEyeMethod::Best, true);
      } catch (const DegenerateData&) {
      }
      for (std::size_t mi = 0; mi < models.size(); ++mi) {
        if (!scores[mi].available) continue;
        const HandEyeModel m = models[mi];
        if (m != HandEyeModel::Affine && !fold_rigid) continue;
        try {
          // The radius check refuses a full-set estimate; a fold predicts with whatever it
          // finds, so that every model is scored on the same folds (a fold one model skips
          // would drop its hardest sample from its mean).
          HandEyeModelOptions fold_mopt = mopt;
          fold_mopt.max_radius_sigma_rel = std::numeric_limits<double>::infinity();
          const HandEyeModelSolution s =
              detail::solveModel(fold, fold_options, m, fold_mopt, fold_rigid ? &*fold_rigid : nullptr, true);
          HandEyeObservation held = obs[k];
          held.side = full[mi].solution.sides.at(k);
          const double e = detail::predictHeldOut(options, s, held);
          if (std::isfinite(e)) scores[mi].fold_errors[k] = e;
        } catch (const DegenerateData&) {
        }
      }
    };
    const unsigned threads = static_cast<unsigned>(std::min<std::size_t>(detail::foldThreads(), n));
    if (threads <= 1) {
      AlignedVector<HandEyeObservation> fold;
      for (std::size_t k = 0; k < n; ++k) runFold(k, fold);
    } else {
      // Folds on several threads, each into its own slot; an error other than a refused
      // fold is rethrown for the lowest fold, as the serial loop would have.
      std::vector<std::exception_ptr> errors(n);
      std::atomic<std::size_t> next{0};
      auto worker = [&] {
        AlignedVector<HandEyeObservation> fold;
        for (std::size_t k; (k = next.fetch_add(1)) < n;) {
          try {
            runFold(k, fold);
          } catch (...) {
            errors[k] = std::current_exception();
          }
        }
      };
      std::vector<std::thread> pool;
      for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
      worker();
      for (std::thread& t : pool) t.join();
      for (const std::exception_ptr& e : errors)
        if (e) std::rethrow_exception(e);
    }
    for (HandEyeModelScore& sc : scores) {
      double sum = 0, mx = 0;
      int count = 0;
      for (double e : sc.fold_errors)
        if (std::isfinite(e)) {
          sum += e;
          mx = std::max(mx, e);
          ++count;
        }
      if (count == 0) {
        if (sc.available) sc.reason = "no fold of the leave-one-out could be solved";
        sc.available = false;
        continue;
      }
      sc.loo_mean = sum / count;
      sc.loo_max = mx;
    }
  }

  // Choice. Over-fitting guard: models are tried simplest first (rigid; +radius: 1 more
  // unknown; +scale: 2 more; affine: 12 instead of 6); one replaces the current choice only when, over the
  // folds both solved, its held-out errors are lower on average by more than margin_se (2)
  // standard errors of the paired differences (one-sided ~98 % under a normal approximation:
  // the gain is not fold-to-fold noise) and by at least margin_rel (2 %) of the current mean
  // (a gain below that is not worth a model the user must carry). Extra unknowns fit noise,
  // which raises held-out errors, so on data the simpler model explains the extra one
  // rarely passes: the rigid-data test measures that.
  std::size_t chosen = 0;
  std::vector<std::string> guard_notes;
  if (fixed) {
    for (std::size_t mi = 0; mi < models.size(); ++mi)
      if (models[mi] == *fixed) chosen = mi;
  } else if (options.leave_one_out) {
    for (std::size_t mi = 1; mi < models.size(); ++mi) {
      if (!scores[mi].available || !scores[chosen].available) continue;
      std::vector<double> diff;
      double base = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double a = scores[chosen].fold_errors[k], b = scores[mi].fold_errors[k];
        if (std::isfinite(a) && std::isfinite(b)) {
          diff.push_back(a - b);
          base += a;
        }
      }
      if (diff.size() < 3) continue;
      const double cnt = static_cast<double>(diff.size());
      double mean = 0, var = 0;
      for (double v : diff) mean += v / cnt;
      for (double v : diff) var += (v - mean) * (v - mean) / (cnt - 1);
      const double se = std::sqrt(var / cnt);
      const bool wins = mean > mopt.margin_se * se && mean > mopt.margin_rel * base / cnt;
      guard_notes.push_back("model " + toString(models[mi]) + (wins ? " replaces " : " does not replace ") +
                            toString(models[chosen]) + ": leave-one-out lower by " + fmt(mean) + " mm = " +
                            fmt(se > 0 ? mean / se : 0.0, 1) + " standard errors of the fold-wise differences, " +
                            fmt(100 * mean / (base / cnt), 1) + " % (guard: > " + fmt(mopt.margin_se, 1) +
                            " and > " + fmt(100 * mopt.margin_rel, 1) + " %)");
      if (wins) chosen = mi;
    }
  }
  if (models[chosen] == HandEyeModel::RigidScale && !fixed && options.covariance && scores[chosen].available)
    full[chosen] = detail::solveModel(obs, options, models[chosen], mopt, &rigid);
  if (!scores[chosen].available && !full[chosen].solution.residuals.empty()) scores[chosen].available = true;
  HandEyeModelSolution out = full[chosen];
  scores[chosen].chosen = true;
  if (options.leave_one_out && scores[chosen].loo_mean > 0) {
    out.solution.loo_mean = scores[chosen].loo_mean;
    out.solution.loo_max = scores[chosen].loo_max;
  }
  for (const HandEyeModelScore& sc : scores)
    if (!sc.available && !sc.reason.empty())
      out.solution.notes.push_back("model " + toString(sc.model) + " not compared: " + sc.reason);
  for (const std::string& note : guard_notes) out.solution.notes.push_back(note);
  for (std::size_t mi = 0; mi < models.size(); ++mi) {
    scores[mi].sphere_radius_effective = full[mi].sphere_radius_effective;
    scores[mi].scanner_scale = full[mi].scanner_scale;
  }
  out.scores = scores;
  out.solution.robot_noise = noise;
  return out;
}


}  // namespace spherecal
