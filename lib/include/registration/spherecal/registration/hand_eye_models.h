// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Hand-eye models beyond the rigid solve, compared by honest leave-one-out.
///
/// | model          | unknowns beyond (R, t[, p])            | paper                       |
/// |----------------|----------------------------------------|-----------------------------|
/// | `rigid`        | none (method best, hand_eye.h)         | eq. 1-2 with R in SO(3)     |
/// | `rigid+radius` | effective sphere radius R_eff          | eq. 3 with R_eff for R      |
/// | `rigid+scale`  | scanner scale s_x, s_z (in-plane)      | a constrained eq. 9         |
/// | `affine`       | the full 3x4 matrix                    | eq. 9-13 (method paper)     |
///
/// The chosen model's 4x4 is `[R diag(s_x, 1, s_z) | t]` (rigid+scale), `[R | t]` (rigid,
/// rigid+radius) or the paper's affine; every residual and every later use (apply, verify)
/// applies it to c_i as it stands, with d_i = sqrt(R_eff^2 - r_i^2) under rigid+radius.
#include <optional>
#include <string>
#include <vector>

#include "spherecal/registration/hand_eye.h"

namespace spherecal {

enum class HandEyeModel { Rigid, RigidRadius, RigidScale, Affine };
/// "rigid", "rigid+radius", "rigid+scale", "affine". \throws InvalidInput naming the text.
HandEyeModel parseHandEyeModel(const std::string& name);
std::string toString(HandEyeModel model);
/// Every model, simplest first (the order of the over-fitting guard).
std::vector<HandEyeModel> allHandEyeModels();

struct HandEyeModelOptions {
  /// The model to use; empty: chosen by honest leave-one-out (needs HandEyeOptions::
  /// leave_one_out; without it, rigid).
  std::optional<HandEyeModel> model;
  /// The sphere radius is unknown (manifest `radius: estimate`): rigid+radius is used, and a
  /// radius the data cannot determine throws DegenerateData.
  bool estimate_radius = false;
  /// rigid+radius is refused (DegenerateData when chosen or estimated, left out of the
  /// comparison otherwise) when R_eff's standard deviation exceeds this fraction of R.
  double max_radius_sigma_rel = 0.01;
  /// Over-fitting guard: a model with more unknowns replaces a simpler one only when its
  /// fold-wise leave-one-out errors are lower by more than `margin_se` standard errors of
  /// the paired differences and by at least `margin_rel` of the simpler model's mean.
  double margin_se = 2.0, margin_rel = 0.02;
};

struct HandEyeModelScore {
  HandEyeModel model = HandEyeModel::Rigid;
  bool available = false;  ///< false: the model could not be solved on the full set
  std::string reason;      ///< why not available
  double loo_mean = 0, loo_max = 0;
  std::vector<double> fold_errors;  ///< per observation; NaN where the fold gave no solution
  bool chosen = false;
  /// The model's full-set R_eff (rigid+radius) or (s_x, s_z) (rigid+scale).
  std::optional<double> sphere_radius_effective;
  std::optional<Eigen::Vector2d> scanner_scale;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

struct HandEyeModelSolution {
  HandEyeModel model = HandEyeModel::Rigid;
  HandEyeSolution solution;  ///< the chosen model's; matrix includes the scale
  std::optional<double> sphere_radius_effective, sigma_sphere_radius_effective;  ///< mm
  std::optional<Eigen::Vector2d> scanner_scale, sigma_scanner_scale;  ///< (s_x, s_z)
  std::vector<HandEyeModelScore> scores;  ///< every model, when leave-one-out ran
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Solve one model on all observations (HandEyeOptions::method is ignored: Best for the
/// rigid family, Paper for affine; no leave-one-out). \throws DegenerateData, InvalidInput.
HandEyeModelSolution solveHandEyeModel(const AlignedVector<HandEyeObservation>& observations,
                                       const HandEyeOptions& options, HandEyeModel model,
                                       const HandEyeModelOptions& model_options = {});

/// Solve, score every model by honest leave-one-out (options.leave_one_out) and keep the
/// one chosen (model_options.model, else the guarded lowest LOO mean).
HandEyeModelSolution solveHandEyeModels(const AlignedVector<HandEyeObservation>& observations,
                                        const HandEyeOptions& options,
                                        const HandEyeModelOptions& model_options = {});

/// `obs` with d (and the covariance's d row and column) recomputed for sphere radius R_eff
/// from obs.r (eq. 3); obs unchanged when obs.r is not known.
HandEyeObservation withSphereRadius(const HandEyeObservation& obs, double sphere_radius);

}  // namespace spherecal
