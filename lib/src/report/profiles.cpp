// SPDX-License-Identifier: BSD-3-Clause
// The report's per-scan panels: the profile fit redone on each scan, each point classed by
// the indices fitProfile returns (kept, inliers); for a 3D cloud, fitCloud redone and the
// cloud seen along the sensor's y with the sphere's outline.
#include <cmath>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/parallel.h"
#include "spherecal/report/report.h"

namespace spherecal {
namespace {

/// How far about a fitted sphere a cloud's panel reaches, in sphere radii.
constexpr double kCloudViewRadii = 2.5;

/// A `sensor: cloud` scan redone as calibrate() measures it (measureCloudScan at the
/// certified radius): its finite points in the sensor's (x, z), the sphere's outline in that
/// view (centre x, z; radius R), the fit's inliers, and every other point (planes, clutter,
/// mixed pixels, candidates given weight 0) as "trimmed": fitCloud keeps no index of its
/// candidates, so no point is shown as an outlier.
ProfileView cloudView(const DatasetSample& sample, const Dataset& dataset) {
  const ScanProfile scan = loadScan(sample.scan_path, dataset.unit_scale, SensorKind::Cloud);
  ProfileView v;
  v.scan = sample.scan;
  const ProfileMeasurement m = measureCloudScan(scan, dataset.sphere_radius, sample.T_BE);
  std::vector<char> inlier(scan.cloud->size(), 0);
  if (m.cloud) {
    const SphereFit& f = m.cloud->fit;
    v.fitted = true;
    v.cx = f.sphere.center.x();
    v.cz = f.sphere.center.z();
    v.r = f.sphere.r;
    v.rms = f.rms;
    v.used_points = m.cloud->candidates;
    v.inliers = m.cloud->inliers.size();
    for (const pcl::index_t i : m.cloud->inliers) inlier[static_cast<std::size_t>(i)] = 1;
  }
  v.reason = m.ok ? std::string() : m.reason;
  // A fitted cloud is shown about its sphere (points within kCloudViewRadii R of the
  // outline's centre in this view): the background would otherwise fill the panel and the
  // thumbnails' subsampling would keep few points of the ball.
  const double reach = kCloudViewRadii * v.r;
  for (std::size_t i = 0; i < scan.cloud->size(); ++i) {
    const pcl::PointXYZI& p = (*scan.cloud)[i];
    if (v.fitted && std::hypot(p.x - v.cx, p.z - v.cz) > reach) continue;
    v.x.push_back(p.x);
    v.z.push_back(p.z);
    v.cls.push_back(inlier[i] ? PointClass::Inlier : PointClass::Trimmed);
  }
  v.points = v.x.size();
  return v;
}

ProfileView profileView(const DatasetSample& sample, const Dataset& dataset, const ProfileFitOptions& options) {
  const ScanProfile profile = loadScanProfile(sample.scan_path, dataset.unit_scale);
  ProfileView v;
  v.scan = sample.scan;
  v.points = profile.cloud->size();
  if (!profile.unusable.empty()) {  // a rejected sample: a PCD without a finite point
    v.reason = profile.unusable;
    return v;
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
  return v;
}

}  // namespace

std::vector<ProfileView> profileViews(const CalibrationResult& result, const Dataset& dataset, unsigned jobs) {
  HandEyeMethod method = HandEyeMethod::Best;
  try {
    method = parseHandEyeMethod(result.method);
  } catch (const InvalidInput&) {
    // A result from another tool or an older one: show the default fit.
  }
  // The fit calibrate() made with the default settings (a result does not keep them), at
  // the radius it last ran at (a radius estimate's rounds: sphere_radius_solved_at).
  ProfileFitOptions options = profileFitOptionsFor(dataset, CalibrationOptions{}, method);
  if (result.sphere_radius_solved_at) options.sphere_radius = *result.sphere_radius_solved_at;
  std::vector<ProfileView> views;
  if (dataset.centres_only) return views;  // measured centres: no scans to redo
  // Each scan's view is its own slot: refitted on `jobs` threads (a depth camera's cloud fit
  // is seconds), the same views as one after another; a scan that cannot be read throws for
  // the first such, as the serial loop did.
  views.resize(dataset.samples.size());
  parallelFor(dataset.samples.size(), parallelThreads(jobs, dataset.samples.size()), [&](std::size_t i) {
    const DatasetSample& sample = dataset.samples[i];
    views[i] = dataset.sensor == SensorKind::Cloud ? cloudView(sample, dataset) : profileView(sample, dataset, options);
  });
  return views;
}

}  // namespace spherecal
