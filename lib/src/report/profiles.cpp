// SPDX-License-Identifier: BSD-3-Clause
// The report's per-profile panels: the profile fit redone on each scan, and each point's
// class reconstructed from what fitProfile exposes (see ProfileView in report.h).
#include <algorithm>
#include <cmath>
#include <numeric>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/report/report.h"

namespace spherecal {
namespace {

/// Classify the points of a fitted profile: an angular window (about the fitted centre,
/// measured from the direction of the points' mean) of `used` consecutive points holding
/// the most points within 3 sigma of the circle is "kept"; inside it the `inliers` points
/// closest to the circle are inliers, the others outliers; outside it, trimmed.
void classify(ProfileView& v, double sigma) {
  const std::size_t n = v.x.size();
  v.cls.assign(n, PointClass::Trimmed);
  if (n == 0) return;
  double mx = 0, mz = 0;
  for (std::size_t i = 0; i < n; ++i) mx += v.x[i], mz += v.z[i];
  mx = mx / double(n) - v.cx;
  mz = mz / double(n) - v.cz;
  std::vector<double> angle(n), dist(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double px = v.x[i] - v.cx, pz = v.z[i] - v.cz;
    angle[i] = std::atan2(mx * pz - mz * px, mx * px + mz * pz);
    dist[i] = std::abs(std::hypot(px, pz) - v.r);
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return angle[a] < angle[b]; });
  const std::size_t w = std::clamp<std::size_t>(v.used_points, 1, n);
  const double near = std::max(3.0 * sigma, 1e-9 * std::max(v.r, 1.0));
  std::size_t count = 0, best = 0, best_start = 0;
  for (std::size_t j = 0; j < n; ++j) {
    count += dist[order[j]] <= near;
    if (j >= w) count -= dist[order[j - w]] <= near;
    if (j + 1 >= w && count > best) best = count, best_start = j + 1 - w;
  }
  std::vector<std::size_t> kept(order.begin() + static_cast<std::ptrdiff_t>(best_start),
                                order.begin() + static_cast<std::ptrdiff_t>(best_start + w));
  std::sort(kept.begin(), kept.end(), [&](std::size_t a, std::size_t b) { return dist[a] < dist[b]; });
  for (std::size_t j = 0; j < kept.size(); ++j)
    v.cls[kept[j]] = j < v.inliers ? PointClass::Inlier : PointClass::Outlier;
}

}  // namespace

std::vector<ProfileView> profileViews(const CalibrationResult& result, const Dataset& dataset) {
  HandEyeMethod method = HandEyeMethod::Best;
  try {
    method = parseHandEyeMethod(result.method);
  } catch (const InvalidInput&) {
    // A result from another tool or an older one: show the default fit.
  }
  ProfileFitOptions options;
  options.method = profileFitMethodFor(method);
  options.sphere_radius = dataset.sphere_radius;
  std::vector<ProfileView> views;
  views.reserve(dataset.samples.size());
  for (const DatasetSample& sample : dataset.samples) {
    const Profile profile = loadProfile(sample.scan_path, dataset.unit_scale);
    ProfileView v;
    v.scan = sample.scan;
    v.points = profile.cloud->size();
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
      classify(v, fit.fit.sigma);
    } catch (const DegenerateData& e) {
      v.reason = e.what();
      v.cls.assign(v.points, PointClass::Trimmed);
    }
    views.push_back(std::move(v));
  }
  return views;
}

}  // namespace spherecal
