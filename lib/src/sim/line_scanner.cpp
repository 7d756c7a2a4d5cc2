// SPDX-License-Identifier: BSD-3-Clause
// The line profiler: rays of the fan cast against the sphere and the fixture plate, and the
// profile's cloud (the effects added on the way: line_scanner_effects.cpp). Assumptions and
// their sources: docs/simulator.md.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "line_scanner_internal.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {
namespace {

using detail::chance;
using detail::gauss;
using detail::ProfileRays;
using detail::rad;
using detail::ScanSection;
using detail::tanHalfFan;
using detail::uniform;

/// The correlated residual (Ornstein-Uhlenbeck in arc length u), advanced at every sphere hit.
struct OuWalk {
  double ou = 0, ou_u = 0;
  bool ou_started = false;
};

/// Pixel k's ray hits the sphere at range t: its offset, label, intensity (or a dropout).
void hitSphere(const SimScanner& s, const ScanSection& sec, int k, double t, std::mt19937_64& rng,
               std::mt19937_64& real_rng, OuWalk& walk, ProfileRays& p) {
  const Eigen::Vector3d& c = sec.c;
  const double radius = sec.radius, r_sec = sec.r_sec;
  const Eigen::Vector3d receiver(0.0, s.receiver_y, s.receiver_z);
  const Eigen::Vector3d pt = t * p.dir[k];
  const Eigen::Vector3d normal = (pt - c) / radius;
  const double cos_i = -normal.dot(p.dir[k]);
  // Seen only where the surface faces the receiver too (triangulation baseline).
  if (normal.dot(receiver - pt) <= 0 || cos_i <= 0) return;
  double offset = gauss(rng, s.noise_sigma / std::pow(std::max(cos_i, s.noise_cos_floor),
                                                      s.noise_incidence_power));
  // Arc angle in the section: 0 at the apex (toward the sensor), +-90 deg at the ends.
  const double phi = std::atan2(pt.x() - c.x(), c.z() - pt.z()) * 180.0 / kPi;
  p.phi_of[k] = phi;
  // Incidence in the laser plane (the section circle's normal): the real-scan offsets are
  // section-radial, as a circle fit of the profile sees them.
  p.cos_of[k] = r_sec > 0 ? std::min(1.0, cos_i * radius / r_sec) : cos_i;
  if (s.correlated_sigma > 0) {
    const double u = r_sec * rad(phi);
    const double rho = walk.ou_started ? std::exp(-std::abs(u - walk.ou_u) / s.correlation_length) : 0.0;
    walk.ou = rho * walk.ou + std::sqrt(1.0 - rho * rho) * gauss(real_rng, s.correlated_sigma);
    walk.ou_u = u;
    walk.ou_started = true;
    p.ou_of[k] = walk.ou;
  }
  const double ramp_start = 90.0 - s.ramp_deg;
  if (s.ramp_amplitude != 0 && s.ramp_end * phi > ramp_start) {
    const double u = std::min(1.0, (s.ramp_end * phi - ramp_start) / s.ramp_deg);
    offset += s.ramp_amplitude * u * u;
  }
  if (std::abs(phi) < s.spike_band_deg && chance(rng, s.spike_prob)) {
    const double sign = chance(rng, 0.5) ? 1.0 : -1.0;
    offset += sign * s.spike_amplitude * (1.0 - std::abs(phi) / s.spike_band_deg) *
              uniform(rng, 0.2, 1.0);
    p.intensity[k] = 4095.0;  // saturated
    p.label[k] = SimLabel::Spike;
  } else {
    p.intensity[k] = 4095.0 * std::sqrt(cos_i);
    p.label[k] = SimLabel::Sphere;
  }
  const double p_drop = cos_i < s.dropout_end_cos ? std::max(s.dropout_prob, s.dropout_end_prob)
                                                  : s.dropout_prob;
  if (chance(rng, p_drop)) {
    p.label[k] = SimLabel::None;
    return;
  }
  p.range[k] = t + offset;
  p.on_sphere.push_back(k);
}

/// Pixel k's ray against the fixture plate z = c_z + R + gap (frame S), limited in x around
/// the sphere.
void hitBackground(const SimScanner& s, const ScanSection& sec, int k, std::mt19937_64& rng, ProfileRays& p) {
  const Eigen::Vector3d& c = sec.c;
  const double z_plate = c.z() + sec.radius + s.background_gap;
  const double t = z_plate / p.dir[k].z();
  const Eigen::Vector3d pt = t * p.dir[k];
  if (std::abs(pt.x() - c.x()) > s.background_half_width) return;
  if (chance(rng, s.dropout_prob)) return;
  p.range[k] = t + gauss(rng, s.noise_sigma / std::max(p.dir[k].z(), s.noise_cos_floor));
  p.intensity[k] = 1500.0;
  p.label[k] = SimLabel::Background;
}

/// Every pixel's ray of the fan cast against the sphere, else the fixture plate.
ProfileRays castRays(const SimScanner& s, const ScanSection& sec, std::mt19937_64& rng,
                     std::mt19937_64& real_rng) {
  const Eigen::Vector3d& c = sec.c;
  const double radius = sec.radius;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int n = s.points;
  const double half_fan = std::atan(tanHalfFan(s));
  ProfileRays p;
  p.dir.resize(n);
  p.range.assign(n, nan);
  p.intensity.assign(n, 0.0);
  p.phi_of.assign(n, nan);
  p.cos_of.assign(n, 1.0);
  p.radial.assign(n, 0.0);
  p.ou_of.assign(n, 0.0);
  p.label.assign(n, SimLabel::None);
  OuWalk walk;
  for (int k = 0; k < n; ++k) {
    const double a = -half_fan + 2.0 * half_fan * k / (n - 1);
    if (s.bow != 0) {
      // The bowed sheet (SimScanner::bow): y grows with range along each ray.
      const double ta = std::tan(a), q = ta / tanHalfFan(s);
      p.dir[k] = Eigen::Vector3d(ta, s.bow / s.reference_distance * q * q, 1.0).normalized();
    } else {
      p.dir[k] = Eigen::Vector3d(std::sin(a), 0.0, std::cos(a));
    }
    // Ray t * dir against the sphere: t^2 - 2 t (dir.c) + |c|^2 - R^2 = 0, nearest root.
    const double b = p.dir[k].dot(c);
    const double disc = b * b - (c.squaredNorm() - radius * radius);
    if (disc > 0) {
      const double t = b - std::sqrt(disc);
      if (t <= 0) continue;
      hitSphere(s, sec, k, t, rng, real_rng, walk, p);
    } else if (s.background) {
      hitBackground(s, sec, k, rng, p);
    }
  }
  return p;
}

/// The pixels as the cloud the scanner reports (frame C): the head's linearity error added,
/// outside the Z range NaN.
SimProfile profileCloud(const SimScanner& s, const detail::HeadShape& head, ProfileRays& p) {
  const int n = s.points;
  const double z_min = s.reference_distance - s.z_half_range;
  const double z_max = s.reference_distance + s.z_half_range;
  SimProfile out;
  out.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  pcl::PointCloud<pcl::PointXYZI>& cloud = *out.cloud;
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.height = 1;
  cloud.is_dense = false;
  cloud.points.resize(n);
  const Eigen::Isometry3d T_CS = scannerFrameToPhysical(s).inverse();
  const bool linearity = s.linearity_z != 0 || s.linearity_x != 0;
  const double tan_half = tanHalfFan(s);
  for (int k = 0; k < n; ++k) {
    pcl::PointXYZI& pt = cloud.points[k];
    Eigen::Vector3d p_s = p.range[k] * p.dir[k];
    if (linearity && std::isfinite(p.range[k])) {
      // The head's linearity error of the reported position (fixed field over the FOV).
      const double u = p_s.x() / (p_s.z() * tan_half), v = (p_s.z() - s.reference_distance) / s.z_half_range;
      p_s.x() += s.linearity_x * detail::HeadShape::eval(head.x, u, v);
      p_s.z() += s.linearity_z * detail::HeadShape::eval(head.z, u, v);
    }
    if (!std::isfinite(p.range[k]) || p_s.z() < z_min || p_s.z() > z_max) {
      pt.x = pt.y = pt.z = std::numeric_limits<float>::quiet_NaN();
      pt.intensity = 0.0f;
      p.label[k] = SimLabel::None;
      continue;
    }
    const Eigen::Vector3d p_c = T_CS * p_s;
    pt.x = static_cast<float>(p_c.x());
    pt.y = 0.0f;  // in the laser plane by construction
    pt.z = static_cast<float>(p_c.z());
    pt.intensity = static_cast<float>(p.intensity[k]);
  }
  out.labels = std::move(p.label);
  return out;
}

}  // namespace

namespace detail {

SimProfile simulateProfileOfHead(const SimScanner& s, const HeadShape& head, const Eigen::Vector3d& center_c,
                                 double radius, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  // The real-scan effects draw from their own stream: the draws above stay where they were.
  std::mt19937_64 real_rng(seed ^ 0xd1b54a32d192ed03ULL);
  ScanSection sec;
  sec.c = scannerFrameToPhysical(s) * center_c;  // frame S
  sec.radius = radius;
  sec.r_sec = std::sqrt(std::max(0.0, radius * radius - sec.c.y() * sec.c.y()));
  ProfileRays p = castRays(s, sec, rng, real_rng);
  addEndClusters(s, sec, rng, p);
  addRealScanEffects(s, sec, real_rng, p);
  applyLosses(s, sec, real_rng, p);
  SimProfile out = profileCloud(s, head, p);
  addClutter(s, seed, out);
  return out;
}

}  // namespace detail

pcl::PointCloud<pcl::PointXYZI>::Ptr simulateProfile(const SimScanner& s,
                                                     const Eigen::Vector3d& center_c,
                                                     double radius, std::uint64_t seed) {
  return simulateLabelledProfile(s, center_c, radius, seed).cloud;
}

SimProfile simulateLabelledProfile(const SimScanner& s, const Eigen::Vector3d& center_c,
                                   double radius, std::uint64_t seed) {
  return detail::simulateProfileOfHead(s, detail::drawHead(s, seed), center_c, radius, seed);
}

}  // namespace spherecal
