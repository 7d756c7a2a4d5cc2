// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Paired-point estimators on Eigen types (no PCL): column i of `source` corresponds to
/// column i of `target`, and the result maps source into target. These are the numerical
/// core of the PCL-shaped classes in transformation_estimation_paired.h and of the hand-eye
/// solver; use them directly when the points are not in a pcl::PointCloud.
///
/// \code
///   Eigen::Matrix3Xd c(3, n), q(3, n);  // sphere centres: scanner frame, robot frame
///   Eigen::Matrix4d T = spherecal::estimateRigidWeighted(c, q, Eigen::VectorXd::Ones(n));
///   spherecal::ReweightResult rw = spherecal::estimateReweighted(c, q, w, PairedModel::Affine);
/// \endcode
///
/// Weights: size n, finite, >= 0, with at least the model's minimum number positive; their
/// scale does not matter. Violations throw InvalidInput naming the offending index; too few
/// points or a degenerate spread (coplanar for affine, collinear for rigid) throws
/// DegenerateData. Thread safety: pure functions.
#include <Eigen/Core>
#include <string>

namespace spherecal {

/// Which transform a paired-point estimator fits.
enum class PairedModel {
  Affine,  ///< general 3x4 (12 unknowns, >= 4 non-coplanar points), Liu 2021 eq. 9-10
  Rigid,   ///< rotation (det = +1) + translation (>= 3 non-collinear points)
};
std::string toString(PairedModel model);  ///< "affine" | "rigid"

/// Checks the input of every estimator below. \throws InvalidInput (size mismatch, non-finite
/// coordinate, negative / non-finite weight, all weights zero); `what` prefixes the message.
void checkPairedInput(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                      const Eigen::VectorXd& weights, const std::string& what);

/// Liu 2021 eq. (9)-(10): min sum_i w_i |A [s_i; 1] - t_i|^2 over a general 3x4 A (not
/// rigid). Solved on centred coordinates (better conditioned than the paper's normal
/// equations in raw mm). Returns [A; 0 0 0 1]. \throws InvalidInput, DegenerateData (fewer
/// than 4 positive weights, or the weighted source points are coplanar).
Eigen::Matrix4d estimateAffineWeighted(const Eigen::Matrix3Xd& source,
                                       const Eigen::Matrix3Xd& target,
                                       const Eigen::VectorXd& weights);

/// The spread test estimateAffineWeighted refuses coplanar source points by, on their weighted
/// covariance C (any positive scale): false when the smallest principal spread is at most
/// kMinSpreadRatio of the largest. For callers that solve eq. 10 their own way and must refuse
/// where it would (the leave-one-out's folds from the full solution).
bool affineSourceThick(const Eigen::Matrix3d& C);

/// Weighted rigid fit (Umeyama 1991 without scale): min sum_i w_i |R s_i + t - t_i|^2 with
/// det R = +1 (the reflection a plain SVD may return is corrected). \throws InvalidInput,
/// DegenerateData (fewer than 3 positive weights, or collinear weighted source points).
Eigen::Matrix4d estimateRigidWeighted(const Eigen::Matrix3Xd& source,
                                      const Eigen::Matrix3Xd& target,
                                      const Eigen::VectorXd& weights);

/// Fit `model` with `weights` (dispatch to the two functions above).
Eigen::Matrix4d estimatePaired(PairedModel model, const Eigen::Matrix3Xd& source,
                               const Eigen::Matrix3Xd& target, const Eigen::VectorXd& weights);

/// e_i = |M [s_i; 1] - t_i| (Liu 2021 eq. 11).
Eigen::VectorXd pairedResiduals(const Eigen::Matrix4d& matrix, const Eigen::Matrix3Xd& source,
                                const Eigen::Matrix3Xd& target);

/// One step of Liu 2021 eq. (12)-(13): threshold 2 e_mean over the pairs with prior > 0;
/// w_i = prior_i (2 e_mean - e_i) / (2 e_mean) below it, 0 at or above it; normalised so
/// the weights sum to the number of pairs with prior > 0 (eq. 13's n). When e_mean <=
/// `floor` (exact data: the residuals are rounding noise) the prior is returned normalised.
/// `threshold` receives 2 e_mean. The prior generalises the paper (which has prior = 1) so
/// callers can exclude pairs.
Eigen::VectorXd paperReweight(const Eigen::VectorXd& residuals, const Eigen::VectorXd& prior,
                              double floor = 0, double* threshold = nullptr);

struct ReweightOptions {
  int max_iterations = 100;  ///< eq. 11-13 applied at most this often
  double tolerance = 1e-9;   ///< stop when max |w_new - w| <= tolerance (weights sum to n)
};

struct ReweightResult {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  Eigen::VectorXd weights;    ///< final eq. 13 weights (sum n), 0 = rejected
  Eigen::VectorXd residuals;  ///< e_i of `matrix`, all pairs
  double threshold = 0;       ///< last 2 e_mean
  int iterations = 0;         ///< solves after the initial one
  bool converged = false;     ///< weights stopped changing (false: cycle / iteration cap)
};

/// Liu 2021 eq. (11)-(13) iterated to convergence: solve with `prior`, then repeatedly
/// reweight (paperReweight) and re-solve. The paper applies the reweighting once; we iterate
/// until the weights are stable (a fixed point), which is what "iterated to convergence"
/// means in our docs. If a reweighting would leave fewer pairs than the model needs, the
/// iteration stops at the previous solution (converged = false). \throws as estimatePaired.
ReweightResult estimateReweighted(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::VectorXd& prior, PairedModel model,
                                  const ReweightOptions& options = {});

}  // namespace spherecal
