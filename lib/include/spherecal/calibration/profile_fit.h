// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One laser profile -> circle of the sphere section: filters, optional SAC for
/// profiles with background, robust circle fit. Used by the calibration pipeline and `fit`.
#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

/// How a profile is fitted; the presets match the calibration methods.
enum class ProfileFitMethod {
  LeastSquares,  ///< paper-baseline: algebraic least squares (eq. 4), no weighting
  PaperTukey,    ///< paper: LS start + Tukey IRLS with the printed weight (eq. 6-8)
  Best,          ///< robust: trimming, SAC when needed, biweight IRLS, geometric refinement
};

struct ProfileFitOptions {
  ProfileFitMethod method = ProfileFitMethod::Best;
  double sphere_radius = 0;  ///< mm; > 0 enables radius sanity checks (r <= R within noise)
  /// Best: tuning constant (tau = tuning x sigma) of the last biweight fit, on the points the
  /// trimming and segmentation kept; the decisions themselves use 4. 5 is measured on real
  /// arcs (profile_fit.cpp, bench/results/realdata.md); 0 keeps the decisions' fit as final.
  /// Must be 0 or in [2, 20].
  double final_tuning = 5.0;
};

struct ProfileFitResult {
  CircleFit fit;                  ///< weights refer to `used_points` order of the filtered cloud
  std::size_t points = 0;         ///< finite points given
  std::size_t used_points = 0;    ///< after trimming/segmentation, entering the final fit
  std::size_t outliers = 0;       ///< points - inliers
};

/// \throws DegenerateData with the reason (too few points, no circle found, ...).
ProfileFitResult fitProfile(const pcl::PointCloud<pcl::PointXYZI>& cloud,
                            const ProfileFitOptions& options);

}  // namespace spherecal
