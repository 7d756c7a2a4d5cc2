// SPDX-License-Identifier: BSD-3-Clause
// The choice among the hand-eye models: each model's honest leave-one-out on the
// dataset itself (the one fold runner, hand_eye_loo.cpp), and the over-fitting guard. The
// models: hand_eye_models.cpp.
#include <algorithm>
#include <cmath>
#include <limits>

#include "hand_eye_math.h"
#include "hand_eye_solver.h"
#include "spherecal/error.h"
#include "spherecal/registration/hand_eye_models.h"

namespace spherecal {

namespace {

using detail::kNaN;
using ModelSolutions = std::vector<HandEyeModelSolution, Eigen::aligned_allocator<HandEyeModelSolution>>;

/// Why a model's solution is no scanner's: a transform that mirrors (rigid+scale with a scale
/// <= 0, an affine with det <= 0). Every scanner maps a right-handed frame to a right-handed
/// one; a mirror fits centres whose sides are wrong (center_side) or poses of a mirrored
/// convention, and hides that. Empty when it is not one.
std::string mirrorReason(const HandEyeModelSolution& s) {
  const std::string fix = ": the transform mirrors the scanner frame, which no scanner does (the centres' sides "
                          "(center_side) or the poses' convention are likely wrong)";
  if (s.scanner_scale && !((*s.scanner_scale)(0) > 0 && (*s.scanner_scale)(1) > 0))
    return "scanner scale s_x " + formatFixed((*s.scanner_scale)(0), 4) + ", s_z " + formatFixed((*s.scanner_scale)(1), 4) + fix;
  if (s.model == HandEyeModel::Affine) {
    const double det = s.solution.transform.matrix().topLeftCorner<3, 3>().determinant();
    if (!(det > 0)) return "determinant " + formatFixed(det, 4) + fix;
  }
  return {};
}

/// Every model on the full set; a model that cannot be solved, or whose solution mirrors
/// (mirrorReason), is scored unavailable with the reason, unless it is the one fixed (then its
/// error is thrown).
void solveFullSet(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& options,
                  const HandEyeModelOptions& mopt, const std::vector<HandEyeModel>& models,
                  const std::optional<HandEyeModel>& fixed, const HandEyeSolution& rigid, ModelSolutions& full,
                  std::vector<HandEyeModelScore>& scores) {
  for (HandEyeModel m : models) {
    HandEyeModelScore sc;
    sc.model = m;
    // rigid+scale's covariance matters only when it is chosen (then it is solved again with
    // it, below, to the same bits); rigid+radius needs its own for the radius check.
    HandEyeOptions model_options = options;
    if (m == HandEyeModel::RigidScale && !fixed) model_options.covariance = false;
    try {
      HandEyeModelSolution s = detail::solveModel(obs, model_options, m, mopt, &rigid);
      const std::string mirror = mirrorReason(s);
      if (!mirror.empty()) throw DegenerateData(mirror);
      full.push_back(std::move(s));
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
}

/// Honest leave-one-out per model: every sample held out in turn (gate-rejected ones too),
/// the whole solve (rigid robust start, this model's gate) run on the others; one rigid
/// solve per fold is shared by the rigid family. With options.fast_leave_one_out a fold is
/// first solved from the full solutions (FastFolds), and the whole solve runs only for the
/// models whose fold that cannot stand for.
void scoreFolds(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& options,
                const HandEyeModelOptions& mopt, const std::vector<HandEyeModel>& models, const ModelSolutions& full,
                std::vector<HandEyeModelScore>& scores) {
  const std::size_t n = obs.size();
  for (HandEyeModelScore& sc : scores) sc.fold_errors.assign(n, kNaN);
  HandEyeOptions fold_options = options;
  fold_options.covariance = false;  // a fold only predicts
  // The radius check refuses a full-set estimate; a fold predicts with whatever it finds, so
  // that every model is scored on the same folds (a fold one model skips would drop its
  // hardest sample from its mean).
  HandEyeModelOptions fold_mopt = mopt;
  fold_mopt.max_radius_sigma_rel = std::numeric_limits<double>::infinity();
  std::vector<std::optional<detail::FastFolds>> fast(models.size());
  if (options.fast_leave_one_out)
    for (std::size_t mi = 0; mi < models.size(); ++mi)
      if (scores[mi].available) fast[mi].emplace(obs, options, full[mi]);
  detail::forEachFold(obs, [&](std::size_t k, const AlignedVector<HandEyeObservation>& fold) {
    std::vector<char> cold(models.size(), 0);
    bool any_cold = false;
    // Tested once per fold, on a model that can use it (its problem is built); when none can,
    // every fold is cold and the cold solve tests it itself.
    bool observable = true;
    for (const auto& f : fast)
      if (f && f->ok()) {
        observable = f->observableWithout(k);
        break;
      }
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      if (!scores[mi].available) continue;
      const double e = fast[mi] && observable ? fast[mi]->error(k) : kNaN;
      if (std::isfinite(e))
        scores[mi].fold_errors[k] = e;
      else
        cold[mi] = 1, any_cold = true;
    }
    if (!any_cold) return;
    std::optional<HandEyeSolution> fold_rigid;
    std::optional<Eigen::Vector3d> fold_p;  // the rigid closed form's centre, shared with affine
    detail::Problem fold_pb;                // the rigid problem, every model's start
    try {
      HandEyeSolution s;
      detail::solveBest(fold, fold_options, s, true, &fold_p, &fold_pb);
      fold_rigid = std::move(s);
    } catch (const DegenerateData&) {
    }
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      if (!cold[mi]) continue;
      const HandEyeModel m = models[mi];
      if (m != HandEyeModel::Affine && !fold_rigid) continue;
      try {
        const HandEyeModelSolution s = detail::solveModel(fold, fold_options, m, fold_mopt,
                                                          fold_rigid ? &*fold_rigid : nullptr, true,
                                                          fold_p ? &*fold_p : nullptr, fold_rigid ? &fold_pb : nullptr);
        HandEyeObservation held = obs[k];
        held.side = full[mi].solution.sides.at(k);
        const double e = detail::predictHeldOut(options, s, held);
        if (std::isfinite(e)) scores[mi].fold_errors[k] = e;
      } catch (const DegenerateData&) {
      }
    }
  });
  for (HandEyeModelScore& sc : scores) {
    if (!detail::foldFigures(sc.fold_errors, sc.loo_mean, sc.loo_max)) {
      sc.loo_mean = sc.loo_max = kNaN;  // no figure: never a 0 mm that reads as measured
      if (sc.available) sc.reason = "no fold of the leave-one-out could be solved";
      sc.available = false;
    }
  }
}

/// Over-fitting guard: models are tried simplest first (rigid; +radius: 1 more unknown;
/// +scale: 2 more; affine: 12 instead of 6); one replaces the current choice only when, over
/// the folds both solved, its held-out errors are lower on average by more than margin_se (2)
/// standard errors of the paired differences (one-sided ~98 % under a normal approximation:
/// the gain is not fold-to-fold noise) and by at least margin_rel (2 %) of the current mean
/// (a gain below that is not worth a model the user must carry). Extra unknowns fit noise,
/// which raises held-out errors, so on data the simpler model explains the extra one rarely
/// passes: the rigid-data test measures that.
std::size_t guardedChoice(const std::vector<HandEyeModel>& models, const std::vector<HandEyeModelScore>& scores,
                          const HandEyeModelOptions& mopt, std::vector<std::string>& notes) {
  std::size_t chosen = 0;
  for (std::size_t mi = 1; mi < models.size(); ++mi) {
    if (!scores[mi].available || !scores[chosen].available) continue;
    std::vector<double> diff;
    double base = 0;
    for (std::size_t k = 0; k < scores[mi].fold_errors.size(); ++k) {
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
    notes.push_back("model " + toString(models[mi]) + (wins ? " replaces " : " does not replace ") +
                    toString(models[chosen]) + ": leave-one-out lower by " + formatFixed(mean, 3) + " mm = " +
                    formatFixed(se > 0 ? mean / se : 0.0, 1) + " standard errors of the fold-wise differences, " +
                    formatFixed(100 * mean / (base / cnt), 1) + " % (guard: > " + formatFixed(mopt.margin_se, 1) + " and > " +
                    formatFixed(100 * mopt.margin_rel, 1) + " %)");
    if (wins) chosen = mi;
  }
  return chosen;
}

}  // namespace

HandEyeModelSolution solveHandEyeModels(const AlignedVector<HandEyeObservation>& given_obs,
                                        const HandEyeOptions& given, const HandEyeModelOptions& mopt) {
  detail::validate(given_obs, given);
  // The noise model once, from the rigid solve; every model and fold uses it.
  const detail::Prepared pr = detail::prepare(given_obs, given);
  const HandEyeOptions& options = pr.options;
  const AlignedVector<HandEyeObservation>& obs = pr.obs;
  std::optional<HandEyeModel> fixed = mopt.model;
  if (mopt.estimate_radius) {
    if (fixed && *fixed != HandEyeModel::RigidRadius)
      throw InvalidInput("model " + toString(*fixed) +
                         " cannot estimate the sphere radius (sphere.radius: estimate needs rigid+radius)");
    fixed = HandEyeModel::RigidRadius;
  }
  const HandEyeSolution rigid = detail::solveMethod(obs, options, HandEyeMethod::Best, false);
  const std::vector<HandEyeModel> models =
      options.leave_one_out ? allHandEyeModels() : std::vector<HandEyeModel>{fixed.value_or(HandEyeModel::Rigid)};
  ModelSolutions full;
  std::vector<HandEyeModelScore> scores;
  solveFullSet(obs, options, mopt, models, fixed, rigid, full, scores);
  if (options.leave_one_out && obs.size() >= 2) scoreFolds(obs, options, mopt, models, full, scores);

  std::size_t chosen = 0;
  std::vector<std::string> guard_notes;
  // The choice refines a rigid calibration the data support; it never rescues one they
  // contradict: when no robot within max_robot_sigma explains the rigid solution
  // (testPlausibility, the test calibrate() applies to its result), an extended model that
  // fits would be absorbing what is wrong in the inputs (poses in m read as mm: the affine's
  // scale; wrong sides: a mirror; a wrong certified radius: R_eff) and hide it. Then rigid is
  // kept, and the caller's plausibility test refuses it with its likely causes.
  const PlausibilityTest rigid_test =
      testPlausibility(given_obs, rigid, options.setup, options.max_robot_sigma, options.sphere_center ? 6 : 9);
  if (fixed) {
    for (std::size_t mi = 0; mi < models.size(); ++mi)
      if (models[mi] == *fixed) chosen = mi;
  } else if (options.leave_one_out && !rigid_test.plausible) {
    guard_notes.push_back("no model but rigid is chosen: the rigid solution is implausible (" + rigid_test.reason +
                          "), and a model with more unknowns would absorb what is wrong in the inputs instead of "
                          "showing it");
  } else if (options.leave_one_out) {
    chosen = guardedChoice(models, scores, mopt, guard_notes);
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
  out.solution.robot_noise = pr.noise;
  return out;
}

}  // namespace spherecal
