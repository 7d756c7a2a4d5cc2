// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The rigid hand-eye solve, in pieces (internal):
//   hand_eye_problem.cpp      the prepared problem, validation, observability
//   hand_eye_closed_form.cpp  the closed-form start
//   hand_eye_lm.cpp           Levenberg-Marquardt (normal equations, step, refine), robust fit
//   hand_eye_best.cpp         method best: side choice, solveBest (+ covariance)
//   hand_eye_paper.cpp        methods paper-baseline / paper (Liu 2021 eq. 9-13)
//   hand_eye_loo.cpp          honest leave-one-out
//   hand_eye.cpp              the public entry points
//
// Model: detail/hand_eye_lm.h; |R c_i + t - q_i| is formats.md's e_i in both setups
// (eye-in-hand: |R_i (.)| = |.|).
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
#include <optional>
#include <string>
#include <vector>

#include "hand_eye_math.h"
#include "spherecal/error.h"
#include "spherecal/registration/detail/hand_eye_lm.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/observation.h"  // centerWithSide, covarianceWithSide

namespace spherecal::detail {

// --- the prepared problem (hand_eye_problem.cpp) ------------------------------------------

Eigen::Vector3d targetPoint(const Problem& pb, int i, const Eigen::Vector3d& p);  ///< q_i
double residualMm(const Problem& pb, int i, const Rigid& x);  ///< |R c_i + t - q_i|
int countMask(const std::vector<char>& mask);
int minSamples(bool estimate_p);
/// Throws DegenerateData when `mask` cannot determine the unknowns. `context` starts the
/// message ("12 usable samples" / "after rejecting 3 outliers, 4 samples").
void checkObservability(const Problem& pb, const std::vector<char>& mask, bool estimate_p,
                        const HandEyeOptions& opt, const std::string& context);
/// \throws InvalidInput naming the option or observation.
void validate(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);

// --- closed form (hand_eye_closed_form.cpp) ---------------------------------------------

/// Rigid closed form. p given: weighted Umeyama of c_i -> q_i. p unknown: relaxed linear
/// solve of R c_i + t - A_i p = b_i in (vec R, t, p) (15 unknowns), R projected onto SO(3),
/// then (t, p) re-solved with R fixed.
Rigid closedForm(const Problem& pb, const std::vector<char>& mask,
                 const std::optional<Eigen::Vector3d>& p_known);

// --- Levenberg-Marquardt and the robust fit (hand_eye_lm.cpp) ----------------------------

Rigid refine(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, bool estimate_p,
             Loss loss, double k, int max_iterations, int* iterations);

struct RobustFit {
  Rigid x;
  std::vector<char> inlier;
  std::vector<double> s;  // whitened residual norms, every observation
  double scale = 1;
  int iterations = 0;
};

std::vector<double> whitenedNorms(const Problem& pb, const Rigid& x);
double robustScale(const std::vector<double>& s, const std::vector<char>& mask);
/// Robust rigid solve on the samples in `prior`: closed form (or x0), Cauchy IRLS on the
/// whitened residuals (scale from their median), then a chi-square gate and plain least
/// squares on the inliers, repeated until the inlier set is stable.
RobustFit robustFit(const Problem& pb, const std::vector<char>& prior, const Rigid* x0,
                    const HandEyeOptions& opt, const std::string& context);

// --- nuisance parameters (hand_eye_noise.cpp) ------------------------------------------

/// `opt` with robot_sigma set to the estimate (floored for the whitening) and the estimate
/// switched off, for every solve that follows it.
HandEyeOptions withRobotNoise(const HandEyeOptions& opt, const RobotNoiseEstimate& noise);
/// `obs` with every centre covariance scaled by scale^2 (the estimated profile-noise scale).
AlignedVector<HandEyeObservation> withProfileScale(const AlignedVector<HandEyeObservation>& obs, double scale);
/// The observations with rot2 (rad^2) x (|l|^2 I - l l^T) added to each centre covariance
/// (levers: side +1 convention, RobotNoiseEstimate::lever_mm); unchanged when rot2 is 0.
AlignedVector<HandEyeObservation> withRotationNoise(const AlignedVector<HandEyeObservation>& obs,
                                                    const AlignedVector<Eigen::Vector3d>& levers, double rot2);
/// The observations under an estimated noise model: the fits' scale and the orientation part.
AlignedVector<HandEyeObservation> withNoiseModel(const AlignedVector<HandEyeObservation>& obs,
                                                 const RobotNoiseEstimate& noise);

// --- the methods ------------------------------------------------------------------------

struct SideChoice {
  std::vector<Side> sides;
  RobustFit fit;
  Problem pb;
};

/// Sides for kSideAuto observations (hand_eye_best.cpp).
SideChoice chooseSides(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);
/// `predict_only` (a leave-one-out fold): only what a prediction needs (transform, sphere
/// centre, sides, residuals, weights); no reasons, thresholds, condition number or covariance.
void solveBest(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
               HandEyeSolution& sol, bool predict_only = false);
/// `sides`: the automatic sides already chosen by solveBest on the same observations and
/// options (chooseSides is deterministic: the same sides bit for bit); null: chosen here.
void solvePaper(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                HandEyeSolution& sol, const std::vector<Side>* sides = nullptr);
void honestLeaveOneOut(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                       HandEyeSolution& sol);

}  // namespace spherecal::detail
