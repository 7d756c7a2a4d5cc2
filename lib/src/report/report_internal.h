// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the report room: the plots of the calibration report page, built as Vega specs
// from the result (report_plots.cpp, profile_plot.cpp) and placed by report.cpp.
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/report/report.h"
#include "specs.h"

namespace spherecal::detail {

// Points per profile in the enlarged view (evenly subsampled beyond; the file stays small).
constexpr std::size_t kEnlargedPoints = 800;
inline constexpr double kRadToDeg = 57.295779513082320876798;

/// Whether `r` is `verify -o`'s evaluation of a calibration on another dataset (formats.md:
/// no sample calibrated on, `calibrate` of count 0, every sample evaluated in `verify`).
inline bool isEvaluation(const CalibrationResult& r) { return r.calibrate.count == 0 && r.verify.has_value(); }

/// A sample's status as the plots and the table name it: calibrate, rejected, verify, no centre
/// (in an evaluation every sample with a centre is a verify sample, whatever its role).
inline std::string sampleStatus(const SampleResult& s, bool evaluation = false) {
  if (!std::isfinite(s.residual)) return "no centre";
  if (s.role == Role::Verify || evaluation) return "verify";
  return s.used ? "calibrate" : "rejected";
}

/// Residual per sample (`R`: the sphere radius for r/R in the tooltips, when known).
json residualSpec(const CalibrationResult& r, std::optional<double> R);
/// The residual split in scanner x, y, z.
json componentSpec(const CalibrationResult& r);
/// Residual against r/R with the accuracy curve and the best bands.
json radiusSpec(const CalibrationResult& r, double R);
/// Every profile with its fitted circle: thumbnails and one enlarged view.
json profileSpec(const std::vector<ProfileView>& views, std::size_t thumb_points);
/// Leave-one-out error of each hand-eye model.
json modelSpec(const CalibrationResult& r);

/// The positions and orientation glyphs of the pose coverage, in the robot base frame.
struct CoveragePoint {
  Eigen::Vector3d p, tip;  ///< position, end of the orientation glyph
  std::string status, scan;
  std::size_t i = 0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The coverage points; `glyph`: the length of the orientation glyphs (mm).
AlignedVector<CoveragePoint> coverage(const CalibrationResult& r, const Dataset* ds, double* glyph);
/// One projection (base axes `a`, `b`) of the coverage points.
/// `frame` names the axes' frame: "base", or the user frame the poses are in ("UFRAME 1").
json projectionSpec(const AlignedVector<CoveragePoint>& pts, int a, int b, bool glyphs,
                    const std::string& frame = "base");

}  // namespace spherecal::detail
