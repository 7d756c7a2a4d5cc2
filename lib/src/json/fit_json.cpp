// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/json/fit_json.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "spherecal/error.h"

namespace spherecal {

std::string fitJson(const ProfileMeasurement& m, const FitJsonContext& ctx, int indent) {
  SPHERECAL_ASSERT(m.ok);
  const ProfileFitResult& r = m.fit;
  const SectionCenter& sc = m.section;
  const Circle& c = r.fit.circle;
  // The standard deviations of (x, y, z) do not depend on the side (y = +-d flips a sign).
  const Eigen::Vector3d sd = sc.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  nlohmann::json j;
  j["scan"] = ctx.scan.empty() ? nlohmann::json(nullptr) : nlohmann::json(ctx.scan);
  j["method"] = ctx.method;
  j["points"] = r.points;
  j["used_points"] = r.used_points;
  j["inliers"] = r.fit.inliers;
  j["outliers"] = r.outliers;
  j["section_radius"] = c.r;
  j["section_radius_sigma"] = std::sqrt(std::max(r.fit.covariance(2, 2), 0.0));
  j["circle_center"] = {c.x, c.z};
  j["rms"] = r.fit.rms;
  j["sigma"] = r.fit.sigma;
  j["iterations"] = r.fit.iterations;
  j["converged"] = r.fit.converged;
  // Best's final-fit decision (null for the paper's methods, JSON has no NaN).
  const auto orNull = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  j["residual_correlation"] = orNull(r.residual_correlation);
  j["final_tuning"] = orNull(r.final_tuning);
  j["sphere_radius"] = ctx.sphere_radius;
  j["side"] = sideToString(ctx.side);
  j["plane_distance"] = sc.d;
  j["clipped"] = sc.clipped;
  if (ctx.side == Side::Auto) {
    j["center_scanner"] = nullptr;
  } else {
    const Eigen::Vector3d center = centerWithSide(m.observation, ctx.side);
    j["center_scanner"] = {center.x(), center.y(), center.z()};
  }
  j["center_sigma"] = {sd.x(), sd.y(), sd.z()};
  return j.dump(indent);
}

std::string cloudFitJson(const ProfileMeasurement& m, const FitJsonContext& ctx, int indent) {
  SPHERECAL_ASSERT(m.ok && m.cloud);
  const CloudFitResult& r = *m.cloud;
  const auto vec = [](const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  const auto sdOf = [](const Eigen::Matrix4d& c) {
    return Eigen::Vector3d(c.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt());
  };
  nlohmann::json j;
  j["scan"] = ctx.scan.empty() ? nlohmann::json(nullptr) : nlohmann::json(ctx.scan);
  j["sensor"] = "cloud";
  j["sphere_radius"] = ctx.sphere_radius;
  j["points"] = r.points;
  j["planes"] = r.planes;
  j["plane_points"] = r.plane_points;
  j["clusters"] = r.clusters;
  j["candidates"] = r.candidates;
  j["inliers"] = r.fit.inliers;
  j["outliers"] = r.outliers;
  j["mixed_pixels"] = r.mixed_pixels;
  j["clutter"] = r.clutter;
  j["cap_half_angle_deg"] = r.cap_half_angle_deg;
  j["center_scanner"] = vec(r.fit.sphere.center);
  j["center_sigma"] = vec(sdOf(r.fit.covariance));
  j["rms"] = r.fit.rms;
  j["sigma"] = r.fit.sigma;
  j["iterations"] = r.fit.iterations;
  j["converged"] = r.fit.converged;
  j["free_radius"] = r.free.sphere.r;
  j["free_radius_sigma"] = std::sqrt(std::max(r.free.covariance(3, 3), 0.0));
  j["free_center"] = vec(r.free.sphere.center);
  j["free_center_sigma"] = vec(sdOf(r.free.covariance));
  return j.dump(indent);
}

}  // namespace spherecal
