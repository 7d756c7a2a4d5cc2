// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The hand-eye solver, in pieces (internal). One problem, one loop, one leave-one-out:
//   hand_eye_problem.cpp      the prepared problem (optional extras: R_eff, scale), the one
//                             place the robot's sigma^2 I enters, validation, observability
//   hand_eye_lm.cpp           the one Levenberg-Marquardt (normal equations, step, refine)
//   hand_eye_robust.cpp       the robust rigid fit (Cauchy IRLS + chi-square gate), the
//                             extended models' gate, and the side choice built on it
//   hand_eye_closed_form.cpp  the closed-form start
//   hand_eye_report.cpp       what a reported solution adds: gate reasons, covariance
//   hand_eye_best.cpp         method best
//   hand_eye_paper.cpp        methods paper-baseline / paper (Liu 2021 eq. 9-13)
//   hand_eye_models.cpp       models rigid+radius / rigid+scale (the problem with extras)
//   hand_eye_model_choice.cpp the models' comparison by leave-one-out
//   hand_eye_loo.cpp          the one leave-one-out (folds, on threads)
//   hand_eye_loo_fast.cpp     the models' folds from the full solutions (FastFolds)
//   hand_eye_noise.cpp        the noise model estimated from the data, plausibility
//   hand_eye.cpp              the public entry points and solveMethod (a method = a
//                             configuration: which start, which gate, which report)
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
// and IRLS for the robust (Cauchy) stage, instead of Ceres. The problem has 6-11 parameters
// and ~30 3-vector residuals; building a ceres::Problem costs more than solving it, and we
// re-solve n + 1 times for leave-one-out and up to 3 x 6 times for automatic sides. The
// Eigen LM takes ~10 microseconds per solve (bench/results/registration.md).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hand_eye_math.h"
#include "spherecal/error.h"
#include "spherecal/registration/detail/hand_eye_lm.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/registration/observation.h"  // centerWithSide, covarianceWithSide

namespace spherecal::detail {

// --- the prepared problem (hand_eye_problem.cpp) ------------------------------------------

/// q_i = A_i p + b_i (inline: the LM's every evaluation calls it per sample).
inline Eigen::Vector3d targetPoint(const Problem& pb, int i, const Eigen::Vector3d& p) {
  return pb.A[static_cast<std::size_t>(i)] * p + pb.b[static_cast<std::size_t>(i)];
}
double residualMm(const Problem& pb, int i, const Rigid& x);  ///< |R c_i(theta) + t - q_i|
int countMask(const std::vector<char>& mask);
/// Throws DegenerateData when `mask` cannot determine the unknowns. `context` starts the
/// message ("12 usable samples" / "after rejecting 3 outliers, 4 samples").
void checkObservability(const Problem& pb, const std::vector<char>& mask, bool estimate_p,
                        const HandEyeOptions& opt, const std::string& context);
/// \throws InvalidInput naming the option or observation.
void validate(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);

// --- the rigid LM's end point (hand_eye_lm.cpp) --------------------------------------------

/// refine's convergence: a predicted or accepted decrease below this fraction of the cost.
constexpr double kRefineTolerance = 1e-12;

/// The normal equations of the rigid problem at a refine's result: cost, H, g.
struct RigidLmPoint {
  double cost = 0;
  Mat9 H;
  Vec9 g;
};
/// refine on the rigid problem (pb.extra None). `start` (optional): the normal equations at x0
/// under this mask, loss and k, from an earlier refine that ended at x0 (its `end`): used
/// instead of evaluating them again (the same bits). `end` (optional): set to those at the
/// result.
/// `tol`: the relative decrease that counts as converged (kRefineTolerance for every solution).
Rigid refineRigid(const Problem& pb, const std::vector<char>& mask, const Rigid& x0, Loss loss, double k,
                  int max_iterations, int* iterations, const RigidLmPoint* start, RigidLmPoint* end,
                  double tol = kRefineTolerance);

// --- closed form (hand_eye_closed_form.cpp) ---------------------------------------------

/// Rigid closed form. p given: weighted Umeyama of c_i -> q_i. p unknown: relaxed linear
/// solve of R c_i + t - A_i p = b_i in (vec R, t, p) (15 unknowns), R projected onto SO(3),
/// then (t, p) re-solved with R fixed.
Rigid closedForm(const Problem& pb, const std::vector<char>& mask,
                 const std::optional<Eigen::Vector3d>& p_known);

// --- the gates (hand_eye_robust.cpp) -----------------------------------------------------

struct RobustFit {
  Rigid x;
  std::optional<Eigen::Vector3d> closed_form_p;  // the closed-form start's sphere centre (x0 null, p estimated)
  std::vector<char> inlier;
  std::vector<double> s;  // whitened residual norms, every observation
  double scale = 1;
  int iterations = 0;
};

std::vector<double> whitenedNorms(const Problem& pb, const Rigid& x);
/// Median whitened norm over `mask` / its expectation for a consistent sample, floored at 1.
double robustScale(const std::vector<double>& s, const std::vector<char>& mask);
/// Robust rigid solve on the samples in `prior`: closed form (or x0), Cauchy IRLS on the
/// whitened residuals (scale from their median), then a chi-square gate and plain least
/// squares on the inliers, repeated until the inlier set is stable.
RobustFit robustFit(const Problem& pb, const std::vector<char>& prior, const Rigid* x0,
                    const HandEyeOptions& opt, const std::string& context);
/// A problem with extras from the rigid robust solution: least squares on its inliers, then
/// the same chi-square gate on this problem's own whitened residuals (scale re-read from all
/// samples each round) until the inlier set is stable. `name` starts the refusal message.
RobustFit extendedFit(const Problem& pb, const std::vector<char>& prior, const Rigid& x0,
                      const HandEyeOptions& opt, const std::string& name);

struct SideChoice {
  std::vector<Side> sides;
  RobustFit fit;
  Problem pb;
};

/// The rigid robust start of method best: sides as given, or chosen for kSideAuto
/// observations (chooseSides), and the robust fit on them.
SideChoice rigidStart(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);
SideChoice chooseSides(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);

// --- what a reported solution adds (hand_eye_report.cpp) ---------------------------------

/// Residuals (mm) and weights of `f` into `sol`; unless `predict_only`, the gate's threshold
/// and the reason per rejected sample (`model`: appended to the reason when not empty).
void reportGate(const Problem& pb, const RobustFit& f, double gate, bool predict_only, const std::string& model,
                HandEyeSolution& sol);
/// The inliers' Jacobians, residuals and gains for honestCovariance, in the problem's order.
CovarianceInput covarianceInput(const Problem& pb, const std::vector<char>& mask, const Rigid& x,
                                const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);

// --- nuisance parameters (hand_eye_noise.cpp) ------------------------------------------

/// estimateRobotNoise on observations and options already checked (validate): prepare's.
RobotNoiseEstimate estimateNoise(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);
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

/// The problem's facts under the noise model every solve of one dataset shares: estimated
/// once (method best; the paper methods take robot_sigma as given), then fixed for the full
/// solve, the models and every fold.
struct Prepared {
  RobotNoiseEstimate noise;
  HandEyeOptions options;  ///< withRobotNoise: the estimate in, estimation off
  AlignedVector<HandEyeObservation> obs;  ///< withNoiseModel
};
/// On observations and options the entry point checked (validate, once per call).
Prepared prepare(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt);

// --- the methods ------------------------------------------------------------------------

/// `predict_only` (a leave-one-out fold): only what a prediction needs (transform, sphere
/// centre, sides, residuals, weights); no reasons, thresholds, condition number or covariance.
/// `closed_form_p` (optional): set to the rigid closed form's sphere centre on all samples
/// when the robust fit started from it (every side given, centre estimated), else reset.
/// `problem` (optional): set to the rigid problem solved (buildProblem on `obs` with the
/// solution's sides and `opt`'s setup, robot sigma and centre), for the models that follow.
void solveBest(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
               HandEyeSolution& sol, bool predict_only = false,
               std::optional<Eigen::Vector3d>* closed_form_p = nullptr, Problem* problem = nullptr);
/// `sides`: the automatic sides already chosen by solveBest on the same observations and
/// options (chooseSides is deterministic: the same sides bit for bit); null: chosen here.
/// `closed_form_p`: solveBest's closed_form_p on the same observations and options, the
/// centre this method would compute first (the same closedForm on the same problem); null:
/// computed here. `predict_only`: as solveBest (no reasons, thresholds, condition number,
/// translation sigmas). `problem`: solveBest's problem on the same observations and options
/// when `sides` is its solution's (the problem buildProblem gives here, bit for bit); null:
/// built here.
void solvePaper(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt, HandEyeMethod method,
                HandEyeSolution& sol, const std::vector<Side>* sides = nullptr,
                const Eigen::Vector3d* closed_form_p = nullptr, bool predict_only = false,
                const Problem* problem = nullptr);
/// One method on options whose noise model is already in (prepare), no leave-one-out.
/// `sides`, `closed_form_p`, `problem`: as solvePaper's (method paper / paper-baseline).
HandEyeSolution solveMethod(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                            HandEyeMethod method, bool predict_only, const std::vector<Side>* sides = nullptr,
                            const Eigen::Vector3d* closed_form_p = nullptr, const Problem* problem = nullptr);

// --- the one leave-one-out (hand_eye_loo.cpp) -------------------------------------------

/// Calls fold(k, obs without k) for every k, on foldThreads() threads (each fold writes only
/// its own slot k); an error other than DegenerateData is rethrown for the lowest fold.
void forEachFold(const AlignedVector<HandEyeObservation>& obs,
                 const std::function<void(std::size_t, const AlignedVector<HandEyeObservation>&)>& fold);
/// Mean and max of the finite fold errors, in fold order; false when none is finite.
bool foldFigures(const std::vector<double>& errors, double& mean, double& max);
/// The extended models' system in fixed-capacity storage (at most 11 unknowns: no heap, Eigen's
/// small-matrix products), for the folds from the full solution (FastFolds); the arithmetic of
/// the dynamic forms, up to the rounding of Eigen's products.
using MatSmall = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 11, 11>;
using VecSmall = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 11, 1>;
using JacSmall = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 11>;
Eigen::Vector3d whitenedJacobian(const Problem& pb, int i, const Rigid& x, JacSmall* J);
double normalEquations(const Problem& pb, const std::vector<char>& mask, const Rigid& x, Loss loss, double k2,
                       MatSmall* H, VecSmall* g);

/// The models' folds started from their full solution (hand_eye_loo_fast.cpp): the fold's last
/// stage instead of the whole solve from scratch. The rigid family: least squares on the full
/// solve's inliers without sample k, Gauss-Newton from the full solution to refine's
/// tolerance, only for a model whose gate rejected nothing on the full set. Datasets with
/// automatic sides: every fold cold. The affine: its centre from the closed
/// form's normal equations downdated by sample k, then eq. 11-13 as estimateReweighted runs
/// them. error(k) is NaN where that cannot stand for the cold fold (the gate would change, too few inliers are left, a system is singular or its points coplanar,
/// Gauss-Newton does not converge or its cost rises); the caller then runs the cold fold, as
/// for every model of a fold that fails observableWithout.
class FastFolds {
 public:
  FastFolds(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt, const HandEyeModelSolution& full);
  double error(std::size_t k) const;
  /// False when every fold of this model is left to the cold solve (error is always NaN).
  bool ok() const { return ok_; }
  /// Whether the cold fold without sample k passes the observability test every model's
  /// solve starts with (checkObservability on the others); when not, every model's fold is
  /// left to the cold solve, which refuses it. Needs ok().
  bool observableWithout(std::size_t k) const;

 private:
  template <class MatT, class VecT, class JacT>
  bool leastSquaresFold(std::size_t k, const MatT& H0, const VecT& g0, Rigid& xk) const;
  bool sameGate(std::size_t k, const Rigid& xk) const;
  double affineFold(std::size_t k) const;

  const AlignedVector<HandEyeObservation>& obs_;
  const HandEyeOptions& opt_;
  HandEyeModel model_;
  bool ok_ = false;
  Problem pb_;
  Rigid x_;
  std::vector<char> inlier_;
  Mat9 H9_;
  Vec9 g9_;
  MatSmall H_;
  VecSmall g_;
  Eigen::Matrix<double, 15, 15> G_;  // the affine's closed form: relaxed normal equations
  Eigen::Matrix<double, 15, 1> h_;
  Eigen::Matrix<double, 6, 6> N6_;   // and its (t, p) re-solve's
};

/// Honest leave-one-out of one method into sol.loo_mean / loo_max.
void honestLeaveOneOut(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                       HandEyeMethod method, HandEyeSolution& sol);

}  // namespace spherecal::detail
