// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The JSON object of `spherecal fit --json` (formats.md, "Command-line contract"), one
/// serialiser for the CLI and the Python module (`spherecal.FitResult.to_dict()`), so the two
/// agree key for key and value for value.
///
/// \code
///   const spherecal::ProfileMeasurement m = spherecal::measureProfile(cloud, options, T, side);
///   std::cout << spherecal::fitJson(m, {"scans/003.pcd", "best", 15.0, side}) << '\n';
/// \endcode
#include <string>

#include "spherecal/calibration/measure.h"
#include "spherecal/types.h"

namespace spherecal {

/// What the JSON says about the call besides the measurement.
struct FitJsonContext {
  std::string scan;    ///< the profile's name (`scan`); empty: null (an in-memory profile)
  std::string method;  ///< `method`: least-squares, paper or best
  double sphere_radius = 0;  ///< `sphere_radius`, R
  Side side = Side::Plus;    ///< `side`; Auto: `center_scanner` is null (the side is not known)
};

/// The object, keys sorted, numbers written so that they read back to the same double
/// (JSON has no NaN: a non-finite `residual_correlation` / `final_tuning` is null).
/// `indent` < 0: one line. Needs `measurement.ok`. \throws std::logic_error when not ok.
std::string fitJson(const ProfileMeasurement& measurement, const FitJsonContext& context, int indent = 2);

/// The object of `spherecal fit` on a 3D cloud (measurement.cloud set, measureCloud):
/// `sensor` "cloud", the centre at the certified radius with its standard deviations, the
/// free-radius fit, and what the segmentation found (formats.md, "Command-line contract").
/// `context.method` and `context.side` are not used. Needs `measurement.ok` and a cloud.
/// \throws std::logic_error otherwise.
std::string cloudFitJson(const ProfileMeasurement& measurement, const FitJsonContext& context, int indent = 2);

}  // namespace spherecal
