// SPDX-License-Identifier: BSD-3-Clause
// The one check of the solver's settings and options (the solvers call it first; calibrate()
// checks the settings before any profile).
#include <cmath>
#include <string>

#include "hand_eye_math.h"
#include "spherecal/error.h"
#include "spherecal/registration/hand_eye.h"

namespace spherecal {

void validateHandEyeSettings(const HandEyeSettings& opt) {
  if (!std::isfinite(opt.robot_sigma) || opt.robot_sigma < 0)
    throw InvalidOption("robot_sigma",
                        "hand-eye options: robot_sigma " + formatFixed(opt.robot_sigma, 3) + ", expected finite >= 0");
  if (!std::isfinite(opt.bow_curvature_sd) || opt.bow_curvature_sd < 0)
    throw InvalidOption("bow_curvature_sd", "hand-eye options: bow_curvature_sd " + formatFixed(opt.bow_curvature_sd, 3) +
                                                " must be finite and >= 0 (mm^-1)");
  if (!std::isfinite(opt.max_robot_sigma) || opt.max_robot_sigma <= 0)
    throw InvalidOption("max_robot_sigma", "hand-eye options: max_robot_sigma " + formatFixed(opt.max_robot_sigma, 3) +
                                               ", expected finite > 0");
  if (!std::isfinite(opt.outlier_gate) || opt.outlier_gate <= 0)
    throw InvalidOption("outlier_gate",
                        "hand-eye options: outlier_gate " + formatFixed(opt.outlier_gate, 3) + ", expected finite > 0");
  if (!std::isfinite(opt.min_rotation_spread_deg) || opt.min_rotation_spread_deg < 0)
    throw InvalidOption("min_rotation_spread_deg",
                        "hand-eye options: min_rotation_spread_deg " + formatFixed(opt.min_rotation_spread_deg, 3) +
                            ", expected finite >= 0");
  if (!(opt.min_spread_ratio >= 0 && opt.min_spread_ratio < 1))
    throw InvalidOption("min_spread_ratio",
                        "hand-eye options: min_spread_ratio " + formatFixed(opt.min_spread_ratio, 3) +
                            ", expected in [0, 1)");
  if (opt.max_iterations < 1)
    throw InvalidOption("max_iterations",
                        "hand-eye options: max_iterations " + std::to_string(opt.max_iterations) +
                            ", expected >= 1");
}

void validateHandEyeOptions(const HandEyeOptions& opt) {
  validateHandEyeSettings(opt);
  if (opt.sphere_center && !opt.sphere_center->allFinite())
    throw InvalidOption("sphere_center", "hand-eye options: sphere_center is not finite");
}

}  // namespace spherecal
