// SPDX-License-Identifier: BSD-3-Clause
// `spherecal fit SCAN.pcd --radius R [--side +y|-y] [--method M] [--sensor S] [--json]`: one
// profile -> circle, section radius, sphere centre with standard deviations; one 3D cloud ->
// the segmented sphere, its centre with standard deviations and a free-radius fit.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "command.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/json/fit_json.h"

namespace spherecal::cli {
namespace {

struct FitArgs {
  std::string scan, side = "+y", method = "best", sensor = "auto";
  double radius = 0;
  bool json = false;
};

ProfileFitMethod parseMethod(const std::string& text) {
  if (text == "least-squares") return ProfileFitMethod::LeastSquares;
  if (text == "paper") return ProfileFitMethod::PaperTukey;
  if (text == "best") return ProfileFitMethod::Best;
  throw InvalidInput("--method: unknown method '" + text +
                     "', expected least-squares, paper or best");
}


/// The cloud, when the scan is one: --sensor cloud, or auto and a y spread (looksLikeCloud).
/// Auto falls back to the profile reader (and its messages) for anything else.
std::optional<Profile> cloudOf(const FitArgs& a) {
  if (a.sensor == "profile") return std::nullopt;
  if (a.sensor == "cloud") return loadCloud(a.scan);
  if (a.sensor != "auto")
    throw InvalidInput("--sensor: unknown sensor '" + a.sensor + "', expected profile, cloud or auto");
  try {
    Profile p = loadCloud(a.scan);
    if (looksLikeCloud(p)) return p;
  } catch (const Error&) {
  }
  return std::nullopt;
}

int runCloudFit(const FitArgs& a, const Profile& scan) {
  CloudFitOptions o;
  o.sphere_radius = a.radius;
  const ProfileMeasurement m = measureCloud(*scan.cloud, o);
  if (!m.ok) throw DegenerateData(a.scan + ": " + m.reason);
  if (a.json) {
    std::cout << cloudFitJson(m, {a.scan, a.method, a.radius, Side::Plus}) << '\n';
    return 0;
  }
  const CloudFitResult& r = *m.cloud;
  const Eigen::Vector3d c = r.fit.sphere.center;
  const Eigen::Vector3d sd = r.fit.covariance.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
  std::cout << "scan: " << a.scan << "  (3D cloud)\n"
            << "points: " << r.summary() << "\n"
            << "fit rms " << formatFixed(r.fit.rms, 5) << "  robust sigma " << formatFixed(r.fit.sigma, 5) << "  iterations "
            << r.fit.iterations << (r.fit.converged ? "" : " (NOT converged)") << "\n"
            << "sphere centre (R " << formatFixed(a.radius, 3) << "): [" << formatFixed(c.x(), 4) << ", " << formatFixed(c.y(), 4) << ", "
            << formatFixed(c.z(), 4) << "]  sigma [" << formatFixed(sd.x(), 5) << ", " << formatFixed(sd.y(), 5) << ", " << formatFixed(sd.z(), 5)
            << "]\n"
            << "free radius " << formatFixed(r.free.sphere.r, 4) << " +- "
            << formatFixed(std::sqrt(std::max(r.free.covariance(3, 3), 0.0)), 5) << "  centre [" << formatFixed(r.free.sphere.center.x(), 4)
            << ", " << formatFixed(r.free.sphere.center.y(), 4) << ", " << formatFixed(r.free.sphere.center.z(), 4) << "]\n";
  return 0;
}

int runFit(const FitArgs& a) {
  if (!(a.radius > 0) || !std::isfinite(a.radius))
    throw InvalidInput("--radius: " + formatFixed(a.radius, 4) + ", expected a sphere radius > 0");
  if (const std::optional<Profile> cloud = cloudOf(a)) return runCloudFit(a, *cloud);
  const Side side = parseSide(a.side, "--side", false);
  const ProfileFitMethod method = parseMethod(a.method);
  const Profile profile = loadProfile(a.scan);
  ProfileFitOptions o;
  o.method = method;
  o.sphere_radius = a.radius;
  // The calibration's own per-profile step (measure.h): what `calibrate` does with a scan.
  const ProfileMeasurement m = measureProfile(*profile.cloud, o, Eigen::Isometry3d::Identity(), side);
  if (!m.ok) throw DegenerateData(a.scan + ": " + m.reason);
  const ProfileFitResult& r = m.fit;
  const SectionCenter& sc = m.section;
  const Eigen::Vector3d center = centerWithSide(m.observation, side);
  const Circle& c = r.fit.circle;
  const Eigen::Vector3d sd = sc.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  if (a.json) {  // the library's serialiser, shared with the Python module
    std::cout << fitJson(m, {a.scan, a.method, a.radius, side}) << '\n';
    return 0;
  }
  std::cout << "scan: " << a.scan << "  (method " << a.method << ")\n"
            << "points: " << r.points << " finite, " << r.used_points << " in the final fit, "
            << r.fit.inliers << " inliers, " << r.outliers << " outliers\n"
            << "circle (x, z): (" << formatFixed(c.x, 4) << ", " << formatFixed(c.z, 4) << ")  section radius "
            << formatFixed(c.r, 4) << " +- " << formatFixed(std::sqrt(std::max(r.fit.covariance(2, 2), 0.0)), 5)
            << "\n"
            << "fit rms " << formatFixed(r.fit.rms, 5) << "  robust sigma " << formatFixed(r.fit.sigma, 5)
            << "  iterations " << r.fit.iterations << (r.fit.converged ? "" : " (NOT converged)")
            << "\n";
  if (std::isfinite(r.final_tuning))
    std::cout << "final fit at tuning " << formatFixed(r.final_tuning, 2) << " (residual correlation "
              << (std::isfinite(r.residual_correlation) ? formatFixed(r.residual_correlation, 3) : std::string("not read"))
              << "; 4: the decisions' circle)\n";
  std::cout << "sphere centre (" << a.side << ", R " << formatFixed(a.radius, 3) << "): [" << formatFixed(center.x(), 4)
            << ", " << formatFixed(center.y(), 4) << ", " << formatFixed(center.z(), 4) << "]  sigma ["
            << formatFixed(sd.x(), 5) << ", " << formatFixed(sd.y(), 5) << ", " << formatFixed(sd.z(), 5) << "]"
            << (sc.clipped ? "  (section radius above R within noise: clipped to the equator)" : "")
            << '\n';
  return 0;
}

const CommandRegistrar kFitCommand{
    "fit", "Fit one profile: circle, section radius, sphere centre, outliers.", 20,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<FitArgs>();
      app.footer(
          "Reads one PCD profile (scanner frame, laser plane y = 0; NaN points skipped), fits the\n"
          "sphere's section circle in the XOZ plane and turns it into the sphere centre\n"
          "(x_c, s*sqrt(R^2 - r^2), z_c) with its standard deviations. Lengths in the scan's units.\n"
          "Methods: least-squares (Kasa, the paper's baseline eq. 4), paper (Kasa + Tukey IRLS with\n"
          "the printed weight, eq. 6-8), best (robust: Hyper + biweight geometric IRLS, RANSAC on\n"
          "background-heavy profiles, drifting arc ends trimmed). docs/methods-fit.md has details.\n"
          "A 3D cloud (y spread >= a tenth of the x or z spread, or --sensor cloud) is segmented instead: background\n"
          "planes and clutter set aside, the sphere of radius R +- 15 % found by RANSAC and fitted by\n"
          "Tukey IRLS at R (centre and sigma) and with a free radius; --side and --method do not apply.\n"
          "Exit 0 ok, 2 invalid input or no circle (message on stderr).\n"
          "Example: spherecal fit scans/003.pcd --radius 15 --side -y --json\n"
          "         spherecal fit clouds/000.pcd --radius 75 --sensor cloud");
      app.add_option("scan", args->scan, "profile PCD file")->required();
      app.add_option("-r,--radius", args->radius, "sphere radius R (> 0, scan units)")->required();
      app.add_option("--side", args->side, "side of the laser plane holding the centre: +y or -y")
          ->capture_default_str();
      app.add_option("--method", args->method, "least-squares, paper or best")->capture_default_str();
      app.add_option("--sensor", args->sensor, "profile, cloud, or auto (a cloud spreads in y; a profile's small y is ignored)")
          ->capture_default_str();
      app.add_flag("--json", args->json, "one JSON object on stdout");
      return [args] { return runFit(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
