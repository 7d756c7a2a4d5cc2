// SPDX-License-Identifier: BSD-3-Clause
// An implausible calibration's likely causes (pairing order, pose direction and convention,
// units, side, sphere radius), each checked by solving again with the cause undone.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <optional>
#include <utility>

#include "calibrate_internal.h"
#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/profile.h"
#include "spherecal/registration/hand_eye_models.h"

namespace spherecal::calibrate_internal {
namespace {

/// The last run of digits in a file name's stem, or -1 when it has none.
long long nameNumber(const std::string& scan) {
  const std::string stem = std::filesystem::path(scan).stem().string();
  std::size_t end = stem.size();
  while (end > 0 && !std::isdigit(static_cast<unsigned char>(stem[end - 1]))) --end;
  std::size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  if (begin == end || end - begin > 15) return -1;
  return std::stoll(stem.substr(begin, end - begin));
}

/// The radius cause: model rigid+radius solved on the solver's input, its plausibility tested
/// on the centres at its own R_eff (centresAtSolvedRadius: its residuals are theirs, not those
/// at the manifest's radius); the wording when that explains the residuals, else none.
std::optional<std::string> radiusCause(const Dataset& dataset, const MeasuredList& measured,
                                       const AlignedVector<HandEyeObservation>& obs,
                                       const std::vector<std::size_t>& obs_sample, const HandEyeOptions& opt) {
  try {
    const HandEyeModelSolution s = solveHandEyeModel(obs, opt, HandEyeModel::RigidRadius);
    if (!s.sphere_radius_effective) return std::nullopt;
    const AlignedVector<HandEyeObservation> at =
        centresAtSolvedRadius(measured, obs_sample, s.sphere_radius_effective).observations;
    const PlausibilityTest t = testPlausibility(at, s.solution, opt.setup, opt.max_robot_sigma,
                                                unknownsOf(false, "rigid+radius", !opt.sphere_center.has_value()));
    if (!t.plausible) return std::nullopt;
    const double sd = s.sigma_sphere_radius_effective.value_or(std::nan(""));
    return "sphere radius (the manifest's sphere.radius, " + formatSignificant(dataset.sphere_radius, 4) +
           " mm, looks wrong: check the sphere's certificate and the manifest's units): the data fit a sphere of radius " +
           formatSignificant(*s.sphere_radius_effective, 4) + " mm" +
           (std::isfinite(sd) ? " (sd " + formatSignificant(sd, 2) + " mm)" : std::string()) +
           ", with which model rigid+radius calibrates at rms " + formatSignificant(usedRms(s.solution), 4) + " mm";
  } catch (const Error&) {
    return std::nullopt;  // rigid+radius does not solve either (or R_eff is ill-determined): not the cause
  }
}

/// The diagonal of the finite points' bounding box, mm; NaN without a finite point.
double extentOf(const pcl::PointCloud<pcl::PointXYZI>& cloud) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL), hi = -lo;
  for (const pcl::PointXYZI& p : cloud.points) {
    const Eigen::Vector3d q(p.x, p.y, p.z);
    if (!q.allFinite()) continue;
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  return (hi.array() >= lo.array()).all() ? (hi - lo).norm() : std::nan("");
}

}  // namespace

// A thousandfold unit mix-up (m read as mm, or mm as m) moves both ratios by 1000. Right:
// sections of r >= 0.3 R (below, an arc too short to place a centre), profiles spanning at
// least 0.3 diameters and at most ~30 (a 240 mm laser line over a 10 mm sphere, background
// included). Wrong: r <= 1e-3 R, extents <= 0.03 or >= 300 diameters. The bounds sit near the
// geometric means of the two (sqrt(0.3 x 1e-3) = 0.017, sqrt(30 x 300) = 95). Measured
// (bench/README.md, "The scale of real scans"): HandEyeSync's three sets r/R 0.26-1, extents
// 0.26-1.03 diameters; the labelled set, background included, 0.67-5.97; every simulator
// preset 0.34-2.84: at least 13x inside both bounds.
std::vector<std::string> scanCauses(const Dataset& dataset, const MeasuredList& measured, const ScanSource* source,
                                    std::vector<std::string>* checked) {
  constexpr double kSmall = 1.0 / 50, kLarge = 100;
  std::vector<std::string> causes;
  if (measuresCentres(dataset) || !(dataset.sphere_radius > 0)) return causes;
  if (checked) {
    checked->push_back("scan units");
    if (source && dataset.sensor == SensorKind::Profile) checked->push_back("sensor");
  }
  const double R = dataset.sphere_radius;
  // Scans a thousand times too small are in the next larger unit, too large in the next smaller.
  const std::string units = dataset.units;
  const auto tail = [&units](bool too_small) {
    const std::string in = too_small ? (units == "m" ? "km" : "m") : (units == "m" ? "mm" : "um");
    return ": are the scans in " + in + "? The manifest's units (" + units + ") apply to the poses and the scans alike";
  };
  std::vector<double> radii, extents;
  std::size_t scans = 0, clouds = 0;
  for (std::size_t i = 0; i < dataset.samples.size() && i < measured.size(); ++i) {
    if (dataset.samples[i].role != Role::Calibrate) continue;
    if (std::isfinite(measured[i].section_radius)) radii.push_back(measured[i].section_radius / R);
    if (!source) continue;
    try {
      const ScanProfile scan = (*source)(i);
      const double e = extentOf(*scan.cloud) / (2 * R);
      if (std::isfinite(e) && e > 0) extents.push_back(e);
      if (dataset.sensor != SensorKind::Profile) continue;
      // A profile file's y is not read (loadScanProfile): the file read again with it; a
      // caller's cloud in memory has its y.
      Profile with_y;
      if (scan.y_read) {
        with_y.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>(*scan.cloud);
      } else {
        if (dataset.samples[i].scan_path.empty()) continue;
        with_y = loadCloud(dataset.samples[i].scan_path, dataset.unit_scale);
      }
      ++scans;
      clouds += looksLikeCloud(with_y) ? 1 : 0;
    } catch (const std::exception&) {
      // a scan that cannot be read says nothing about the units or the sensor
    }
  }
  const double radius = radii.size() >= 3 ? median(std::move(radii)) : std::nan("");
  const double extent = extents.size() >= 3 ? median(std::move(extents)) : std::nan("");
  if (radius < kSmall)
    causes.push_back("scan units (the sections' radii are a median " + formatSignificant(radius, 2) +
                     " of sphere.radius " + formatSignificant(R, 4) + " mm" + tail(true) + ")");
  else if (extent < kSmall || extent > kLarge)
    causes.push_back("scan units (the scans' points span a median " + formatSignificant(extent, 3) +
                     " sphere diameters, of " + formatSignificant(2 * R, 4) + " mm" + tail(extent < kSmall) + ")");
  if (scans >= 3 && 2 * clouds > scans)
    causes.push_back("sensor (" + std::to_string(clouds) + " of " + std::to_string(scans) +
                     " calibrate scans spread in y like 3D clouds, which a profile's do not: a depth camera's "
                     "clouds need the manifest's sensor: cloud)");
  return causes;
}

/// What an implausible calibration's likely causes are, each checked where the data allow
/// it by solving again (rigid, method best; the radius: rigid+radius) with the cause undone,
/// from the centres at the manifest's radius, and each solve tested on the centres it solved:
/// the wording says which change makes the residuals plausible, or that none of the checked
/// ones does.
std::vector<std::string> likelyCauses(const Dataset& dataset, const MeasuredList& measured,
                                      const AlignedVector<HandEyeObservation>& obs,
                                      const std::vector<std::size_t>& obs_sample, HandEyeOptions opt,
                                      const ScanSource* source) {
  opt.method = HandEyeMethod::Best;
  opt.leave_one_out = false;
  opt.covariance = false;
  const bool estimate_p = !opt.sphere_center.has_value();
  std::vector<std::string> found, checked;
  // `with`: the options solved under (opt, or opt with the cause undone in them: the setup).
  auto attempt = [&](const std::string& cause, const std::string& fix, const AlignedVector<HandEyeObservation>& alt,
                     const HandEyeOptions& with) {
    checked.push_back(cause);
    try {
      const HandEyeSolution s = solveHandEye(alt, with);
      const PlausibilityTest t = testPlausibility(alt, s, with.setup, with.max_robot_sigma, unknownsOf(false, "", estimate_p));
      if (t.plausible)
        found.push_back(cause + ": " + fix + " calibrates at rms " + formatSignificant(usedRms(s), 4) + " mm");
    } catch (const Error&) {
      // that alternative does not solve either: not the cause
    }
  };
  // Pairing: scans listed out of their names' numeric order (a shell glob puts 10_x before
  // 1_x), poses paired by position.
  // Re-paired: pose row j (with its role) goes with the scan whose name is j-th by number.
  const std::size_t n = dataset.samples.size();
  std::vector<long long> numbers;
  for (const DatasetSample& d : dataset.samples) numbers.push_back(nameNumber(d.scan));
  // A centres-only row holds its centre and its pose: they cannot be paired wrongly.
  const bool numbered = !dataset.centres_only && std::find(numbers.begin(), numbers.end(), -1) == numbers.end();
  if (numbered && !std::is_sorted(numbers.begin(), numbers.end())) {
    std::vector<std::size_t> order(n);
    for (std::size_t j = 0; j < n; ++j) order[j] = j;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return numbers[a] < numbers[b]; });
    AlignedVector<HandEyeObservation> alt;
    for (std::size_t j = 0; j < n; ++j) {
      const Measured& m = measured[order[j]];
      if (dataset.samples[j].role != Role::Calibrate || !m.ok) continue;
      alt.push_back(m.observation);
      alt.back().T_BE = dataset.samples[j].T_BE;  // the pose and the side of row j
      alt.back().side = dataset.samples[j].side;
    }
    attempt("pairing order (the scans are listed out of their names' numeric order)",
            "pairing the poses with the scans in name order", alt, opt);
  }
  AlignedVector<HandEyeObservation> alt = obs;
  for (HandEyeObservation& o : alt) o.T_BE = o.T_BE.inverse();
  attempt("pose direction (the poses may be flange-from-base, or the convention's frame order reversed)",
          "inverting every pose", alt, opt);
  alt = obs;
  for (HandEyeObservation& o : alt) o.T_BE.linear().transposeInPlace();
  attempt("pose convention (angle order or rotation sense: check poses.convention)",
          "transposing every pose's rotation", alt, opt);
  for (const double k : {1000.0, 0.001}) {
    alt = obs;
    for (HandEyeObservation& o : alt) o.T_BE.translation() *= k;
    attempt(std::string("units (poses in ") + (k > 1 ? "m read as mm" : "mm read as m") + ": check units)",
            std::string("scaling the pose positions by ") + (k > 1 ? "1000" : "1/1000"), alt, opt);
  }
  // The setup: eye-in-hand data under `setup: eye-to-hand` (or the reverse). Inverting every
  // pose above explains such data too, so both are named: the setup is the likelier fix (a
  // review of hard datasets, where only "inverting every pose" was offered).
  HandEyeOptions other = opt;
  other.setup = opt.setup == Setup::EyeToHand ? Setup::EyeInHand : Setup::EyeToHand;
  attempt("setup (the manifest says " + toString(opt.setup) + ")", "setup: " + toString(other.setup), obs, other);
  bool fixed_side = false;  // a measured centre's side is the sign of its y, not a setting
  for (const HandEyeObservation& o : obs) fixed_side |= o.side != kSideAuto && !measuresCentres(dataset);
  if (fixed_side) {
    alt = obs;
    for (HandEyeObservation& o : alt) o.side = kSideAuto;
    attempt("side (center_side fixes the sign of y)", "center_side: auto", alt, opt);
  }
  // A measured centre has no section radius: the sphere's radius does not enter it.
  if (!measuresCentres(dataset)) {
    checked.push_back("sphere radius");
    if (std::optional<std::string> radius = radiusCause(dataset, measured, obs, obs_sample, opt))
      found.push_back(std::move(*radius));
  }
  for (std::string& c : scanCauses(dataset, measured, source, &checked)) found.push_back(std::move(c));
  if (found.empty()) {
    std::string list;
    for (const std::string& c : checked) {
      const std::string name = c.substr(0, c.find(" ("));
      if (list.find(name) == std::string::npos) list += (list.empty() ? "" : ", ") + name;
    }
    found.push_back("none of the checked causes (" + list +
                    ") alone explains it: check the robot convention and the pairing of scans with poses");
  }
  return found;
}


}  // namespace spherecal::calibrate_internal
