// SPDX-License-Identifier: BSD-3-Clause
// A calibration's options: the settings checked once, and the fit's and the solver's options
// built once per dataset from the settings and the dataset's facts (docs/architecture.md,
// "Who owns a fact").
#include <algorithm>

#include "calibrate_internal.h"
#include "spherecal/calibration/calibrate.h"

namespace spherecal {

ProfileFitMethod profileFitMethodFor(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::PaperBaseline: return ProfileFitMethod::LeastSquares;  // eq. (4)
    case HandEyeMethod::Paper: return ProfileFitMethod::PaperTukey;            // eq. (6)-(8)
    case HandEyeMethod::Best: break;
  }
  return ProfileFitMethod::Best;
}

void validateCalibrationOptions(const CalibrationOptions& options) {
  ProfileFitOptions fit;
  static_cast<ProfileFitSettings&>(fit) = options.profile_fit;
  fit.method = profileFitMethodFor(options.method);
  validateProfileFitOptions(fit);
  validateHandEyeSettings(options.hand_eye);
  if (options.method != HandEyeMethod::Best && options.fast_leave_one_out && options.leave_one_out)
    throw InvalidOption("fast_leave_one_out", "--fast-loo (the models' folds from the full solutions) needs method "
                                              "best (method " + toString(options.method) +
                                              "'s leave-one-out solves every fold from scratch)");
  // The paper methods have no noise model and no whitened gate (eq. 12's 2 x mean instead):
  // best's settings would be ignored, and a run the user thinks gated at 3 would not be.
  if (options.method == HandEyeMethod::Best) return;
  if (!options.hand_eye.estimate_robot_sigma) requireMethodBest(options.method, "robot_sigma", "a fixed robot sigma");
  if (options.hand_eye.outlier_gate != HandEyeSettings{}.outlier_gate)
    requireMethodBest(options.method, "outlier_gate", "a gate");
  if (options.hand_eye.estimate_robot_rotation)
    requireMethodBest(options.method, "estimate_robot_rotation", "estimating the robot's orientation noise");
}

void requireMethodBest(HandEyeMethod method, const std::string& field, const std::string& what) {
  if (method == HandEyeMethod::Best) return;
  throw InvalidOption(field, what + " needs method best (method " + toString(method) +
                                 " has no noise model and gates at 2 x the mean residual, Liu 2021 eq. 12)");
}

ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options,
                                       HandEyeMethod method) {
  ProfileFitOptions fit;
  static_cast<ProfileFitSettings&>(fit) = options.profile_fit;
  fit.method = profileFitMethodFor(method);
  fit.sphere_radius = dataset.sphere_radius;
  fit.sphere_radius_nominal = dataset.sphere_radius_estimate;
  return fit;
}

ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options) {
  return profileFitOptionsFor(dataset, options, options.method);
}

HandEyeOptions handEyeOptionsFor(const Dataset& dataset, const CalibrationOptions& options) {
  HandEyeOptions solve;
  static_cast<HandEyeSettings&>(solve) = options.hand_eye;
  solve.setup = dataset.setup;
  solve.sphere_center = dataset.sphere_center;
  solve.method = options.method;
  solve.leave_one_out = options.leave_one_out;
  solve.fast_leave_one_out = options.fast_leave_one_out;
  solve.rotation_frame = rotationAxesFrame(dataset);
  if (dataset.scanner) {
    const double half = dataset.scanner->fov_x_mm / 2;
    solve.bow_curvature_sd = std::max(solve.bow_curvature_sd, dataset.scanner->bow_mm / (half * half));
  }
  // Centres without a stated covariance: a centre's noise is one isotropic variance,
  // estimated as the robot's position component (isotropic in the sensor frame is isotropic
  // in the base frame: the two are one component); no fit covariance is there to scale.
  if (dataset.centres_only && !calibrate_internal::statesCovariance(dataset)) solve.estimate_profile_scale = false;
  return solve;
}

}  // namespace spherecal
