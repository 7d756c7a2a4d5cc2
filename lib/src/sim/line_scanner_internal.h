// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the sim room: the line profiler's profile while it is cast (line_scanner.cpp: the
// rays and the cloud; line_scanner_effects.cpp: end clusters, real-scan effects, losses,
// clutter, the head's linearity field).
#include <random>
#include <vector>

#include "sim_internal.h"

namespace spherecal::detail {

/// The laser plane's section of the sphere.
struct ScanSection {
  Eigen::Vector3d c;  ///< sphere centre, frame S
  double radius;      ///< the sphere's (true) radius
  double r_sec;       ///< the section's radius
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// One profile's pixels while it is cast (frame S): a ray, its range (NaN: nothing measured)
/// and what it hit.
struct ProfileRays {
  std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>> dir;
  std::vector<double> range, intensity;
  std::vector<double> phi_of, cos_of, radial, ou_of;  // per sphere hit
  std::vector<SimLabel> label;
  std::vector<int> on_sphere;  // pixel indices of visible sphere points, in x order
};

/// Outlier clusters at both arc ends (Liu 2021 section 2.1, Fig. 4), drawn from `rng`.
void addEndClusters(const SimScanner& s, const ScanSection& sec, std::mt19937_64& rng, ProfileRays& p);

/// The real-scan effects relative to the measured arc (the sphere points left after dropouts,
/// before clipping and cuts): correlated and smooth noise, undulation, end ramps and bumps.
void addRealScanEffects(const SimScanner& s, const ScanSection& sec, std::mt19937_64& real_rng, ProfileRays& p);

/// Losses: a depth limit crossing the arc, a FOV edge at one side (hiding the background
/// beyond it too); applies the section-radial offsets to the ranges.
void applyLosses(const SimScanner& s, const ScanSection& sec, std::mt19937_64& real_rng, ProfileRays& p);

/// Clutter (SimScanner::clutter_*): points spread uniformly over the field of view (frame S,
/// rejection from the bounding rectangle), merged with the pixels in fan-angle order.
void addClutter(const SimScanner& s, std::uint64_t seed, SimProfile& out);

}  // namespace spherecal::detail
