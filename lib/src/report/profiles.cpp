// SPDX-License-Identifier: BSD-3-Clause
// The report's per-profile panels: the profile fit redone on each scan, each point classed
// by the indices fitProfile returns (kept, inliers).
#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/report/report.h"

namespace spherecal {
std::vector<ProfileView> profileViews(const CalibrationResult& result, const Dataset& dataset) {
  HandEyeMethod method = HandEyeMethod::Best;
  try {
    method = parseHandEyeMethod(result.method);
  } catch (const InvalidInput&) {
    // A result from another tool or an older one: show the default fit.
  }
  // The fit calibrate() made with the default settings (a result does not keep them).
  const ProfileFitOptions options = profileFitOptionsFor(dataset, CalibrationOptions{}, method);
  std::vector<ProfileView> views;
  if (dataset.centres_only) return views;  // measured centres: no scans to redo
  views.reserve(dataset.samples.size());
  for (const DatasetSample& sample : dataset.samples) {
    const ScanProfile profile = loadScanProfile(sample.scan_path, dataset.unit_scale);
    ProfileView v;
    v.scan = sample.scan;
    v.points = profile.cloud->size();
    if (!profile.unusable.empty()) {  // a rejected sample: a PCD without a finite point
      v.reason = profile.unusable;
      views.push_back(std::move(v));
      continue;
    }
    v.x.reserve(v.points);
    v.z.reserve(v.points);
    for (const pcl::PointXYZI& p : *profile.cloud) {
      v.x.push_back(p.x);
      v.z.push_back(p.z);
    }
    try {
      const ProfileFitResult fit = fitProfile(*profile.cloud, options);
      v.fitted = true;
      v.cx = fit.fit.circle.x;
      v.cz = fit.fit.circle.z;
      v.r = fit.fit.circle.r;
      v.rms = fit.fit.rms;
      v.used_points = fit.used_points;
      v.inliers = fit.fit.inliers;
      // Exact classes from the fit's cloud indices, not guessed from an angular window.
      v.cls.assign(v.points, PointClass::Trimmed);
      for (const pcl::index_t i : fit.kept) v.cls[static_cast<std::size_t>(i)] = PointClass::Outlier;
      for (const pcl::index_t i : fit.inliers) v.cls[static_cast<std::size_t>(i)] = PointClass::Inlier;
    } catch (const DegenerateData& e) {
      v.reason = e.what();
      v.cls.assign(v.points, PointClass::Trimmed);
    }
    views.push_back(std::move(v));
  }
  return views;
}

}  // namespace spherecal
