// SPDX-License-Identifier: BSD-3-Clause
// The line profiler's effects on a cast profile (line_scanner.cpp casts it): the head's
// linearity field, end clusters, the real-scan effects, losses and clutter. Assumptions and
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
using detail::HeadShape;
using detail::ProfileRays;
using detail::rad;
using detail::ScanSection;
using detail::tanHalfFan;
using detail::uniform;

// Random streams of the issue-23 effects, each its own (xor'ed into the dataset or profile
// seed) so that switching one on moves no other draw.
constexpr std::uint64_t kHeadStream = 0x632be59bd9b4e019ULL;     // linearity shape, per head
constexpr std::uint64_t kClutterStream = 0x2545f4914f6cdd1dULL;  // scattered points, per profile

/// Coefficients N(0, 1), then scaled so that the largest |value| on a 41 x 41 grid of the
/// field is 1 (the linearity figure is that maximum).
std::array<double, HeadShape::kTerms> drawLinearityShape(std::mt19937_64& rng) {
  std::array<double, HeadShape::kTerms> a{};
  for (double& c : a) c = gauss(rng, 1.0);
  double peak = 0;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) peak = std::max(peak, std::abs(HeadShape::eval(a, -1 + i / 20.0, -1 + j / 20.0)));
  if (peak > 0)
    for (double& c : a) c /= peak;
  return a;
}

/// The pixel-smoothed part of the noise (a Gaussian kernel over white draws), times `scale`.
void addSmoothNoise(const SimScanner& s, double scale, std::mt19937_64& real_rng, ProfileRays& p) {
  const int n = s.points;
  std::vector<double> white(n);
  for (double& w : white) w = gauss(real_rng, 1.0);
  const int half = static_cast<int>(std::ceil(4.0 * s.smooth_noise_pixels));
  std::vector<double> kernel(2 * half + 1);
  double norm = 0;
  for (int j = -half; j <= half; ++j) {
    kernel[j + half] = std::exp(-0.5 * j * j / (s.smooth_noise_pixels * s.smooth_noise_pixels));
    norm += kernel[j + half] * kernel[j + half];
  }
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(p.phi_of[k])) continue;
    double v = 0;
    for (int j = -half; j <= half; ++j)
      if (k + j >= 0 && k + j < n) v += kernel[j + half] * white[k + j];
    p.radial[k] += scale * s.smooth_noise_sigma * v / std::sqrt(norm);
  }
}

/// End ramps, then end bumps, over the measured arc [phi_lo, phi_hi] (degrees).
void addEndRampsAndBumps(const SimScanner& s, double phi_lo, double phi_hi, std::mt19937_64& real_rng,
                         ProfileRays& p) {
  const int n = s.points;
  auto sign = [&real_rng](double p_plus) { return chance(real_rng, p_plus) ? 1.0 : -1.0; };
  for (int end = 0; end < 2 && s.end_ramp_prob > 0; ++end) {
    if (!chance(real_rng, s.end_ramp_prob)) continue;
    const double sigma_ln = std::log(s.end_ramp_height_p90 / s.end_ramp_height) / 1.2815515655446004;
    const double h = sign(s.end_ramp_outward) * s.end_ramp_height * std::exp(gauss(real_rng, sigma_ln));
    const double L = uniform(real_rng, s.end_ramp_deg_min, s.end_ramp_deg_max);
    for (int k = 0; k < n; ++k) {
      if (!std::isfinite(p.phi_of[k])) continue;
      const double from_end = end == 0 ? p.phi_of[k] - phi_lo : phi_hi - p.phi_of[k];
      if (from_end < L) p.radial[k] += h * (1.0 - from_end / L) * (1.0 - from_end / L);
    }
  }
  for (int end = 0; end < 2 && s.end_bump_prob > 0; ++end) {
    if (!chance(real_rng, s.end_bump_prob)) continue;
    const double h = sign(s.end_bump_outward) * s.end_bump_height * uniform(real_rng, 0.5, 1.5);
    const double L = s.end_bump_deg * uniform(real_rng, 0.5, 1.5);
    for (int k = 0; k < n; ++k) {
      if (!std::isfinite(p.phi_of[k])) continue;
      const double from_end = end == 0 ? p.phi_of[k] - phi_lo : phi_hi - p.phi_of[k];
      if (from_end < L) {
        p.radial[k] += h;
        if (p.label[k] == SimLabel::Sphere) p.label[k] = SimLabel::EndBump;
      }
    }
  }
}

}  // namespace

namespace detail {

HeadShape drawHead(const SimScanner& s, std::uint64_t seed) {
  HeadShape head;
  if (s.linearity_z == 0 && s.linearity_x == 0) return head;
  std::mt19937_64 rng(seed ^ kHeadStream);
  head.z = drawLinearityShape(rng);
  head.x = drawLinearityShape(rng);
  return head;
}

void addEndClusters(const SimScanner& s, const ScanSection& sec, std::mt19937_64& rng, ProfileRays& p) {
  const double radius = sec.radius, r_sec = sec.r_sec;
  const double end_scale = r_sec > 0 ? std::min(3.0, radius / r_sec) : 3.0;
  const std::vector<int>& on_sphere = p.on_sphere;
  if (on_sphere.empty() || !(s.end_cluster_points > 0)) return;
  const int count = std::min<int>(static_cast<int>(on_sphere.size()) / 4,
                                  static_cast<int>(std::lround(s.end_cluster_points * end_scale)));
  for (int end = 0; end < 2; ++end) {
    if (!chance(rng, s.end_cluster_prob)) continue;
    const double amp = (chance(rng, 0.5) ? 1.0 : -1.0) * s.end_cluster_amplitude * end_scale *
                       uniform(rng, 0.3, 1.0);
    for (int j = 0; j < count; ++j) {
      const int k = end == 0 ? on_sphere[j] : on_sphere[on_sphere.size() - 1 - j];
      // Grows toward the very end of the arc.
      const double w = static_cast<double>(count - j) / count;
      p.range[k] += amp * w + gauss(rng, 0.2 * std::abs(amp));
      p.label[k] = SimLabel::EndCluster;
    }
  }
}

void addRealScanEffects(const SimScanner& s, const ScanSection& sec, std::mt19937_64& real_rng, ProfileRays& p) {
  const int n = s.points;
  const double r_sec = sec.r_sec;
  // Per-profile draws in a fixed order from real_rng.
  double phi_lo = 1e9, phi_hi = -1e9;
  for (int k : p.on_sphere) {
    phi_lo = std::min(phi_lo, p.phi_of[k]);
    phi_hi = std::max(phi_hi, p.phi_of[k]);
  }
  // Per-profile scale of the correlated parts (surface finish, exposure vary between captures).
  const double scale = s.noise_profile_spread > 0 ? std::exp(gauss(real_rng, s.noise_profile_spread)) : 1.0;
  if (s.correlated_sigma > 0)
    for (int k = 0; k < n; ++k) p.radial[k] += scale * p.ou_of[k];
  if (s.smooth_noise_sigma > 0) addSmoothNoise(s, scale, real_rng, p);
  if (s.undulation_amplitude > 0) {
    const double amp = s.undulation_amplitude * uniform(real_rng, 0.5, 1.5);
    const double wavelength = s.undulation_wavelength * uniform(real_rng, 0.7, 1.3);
    const double phase = uniform(real_rng, 0.0, 2.0 * kPi);
    for (int k = 0; k < n; ++k)
      if (std::isfinite(p.phi_of[k]))
        p.radial[k] += amp * std::sin(2.0 * kPi * r_sec * rad(p.phi_of[k]) / wavelength + phase);
  }
  addEndRampsAndBumps(s, phi_lo, phi_hi, real_rng, p);
}

void applyLosses(const SimScanner& s, const ScanSection& sec, std::mt19937_64& real_rng, ProfileRays& p) {
  const int n = s.points;
  const Eigen::Vector3d& c = sec.c;
  const double r_sec = sec.r_sec;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // A depth limit crossing the arc at +-phi_clip, a FOV edge at one side's phi_cut.
  double clip_z = std::numeric_limits<double>::infinity();
  if (chance(real_rng, s.depth_clip_prob))
    clip_z = c.z() - r_sec * std::cos(rad(uniform(real_rng, s.depth_clip_deg_min, s.depth_clip_deg_max)));
  double cut_phi_lo = -1e9, cut_phi_hi = 1e9;
  if (chance(real_rng, s.fov_cut_prob)) {
    const double cut = uniform(real_rng, s.fov_cut_deg_min, s.fov_cut_deg_max);
    if (chance(real_rng, 0.5)) cut_phi_hi = cut;
    else cut_phi_lo = -cut;
  }
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(p.phi_of[k]) || !std::isfinite(p.range[k])) continue;
    if (p.radial[k] != 0) p.range[k] -= p.radial[k] / std::max(p.cos_of[k], s.noise_cos_floor);
    const double z = p.range[k] * p.dir[k].z();
    if (z > clip_z || p.phi_of[k] < cut_phi_lo || p.phi_of[k] > cut_phi_hi) p.range[k] = nan;
  }
  // The FOV edge also hides the background beyond it.
  if (cut_phi_lo > -1e9 || cut_phi_hi < 1e9)
    for (int k = 0; k < n; ++k) {
      if (p.label[k] != SimLabel::Background) continue;
      const double x = p.range[k] * p.dir[k].x();
      if ((cut_phi_hi < 1e9 && x > c.x() + r_sec * std::sin(rad(cut_phi_hi))) ||
          (cut_phi_lo > -1e9 && x < c.x() + r_sec * std::sin(rad(cut_phi_lo))))
        p.range[k] = nan;
    }
}

/// Clutter (SimScanner::clutter_*): points spread uniformly over the field of view (frame S,
/// rejection from the bounding rectangle), merged with the pixels in fan-angle order.
void addClutter(const SimScanner& s, std::uint64_t seed, SimProfile& out) {
  std::mt19937_64 rng(seed ^ kClutterStream);
  if (!chance(rng, s.clutter_prob)) return;
  std::size_t arc = 0;
  for (SimLabel l : out.labels)
    arc += l == SimLabel::Sphere || l == SimLabel::Spike || l == SimLabel::EndCluster || l == SimLabel::EndBump;
  const double ratio = uniform(rng, s.clutter_ratio_min, s.clutter_ratio_max);
  const std::size_t extra = static_cast<std::size_t>(std::lround(ratio * static_cast<double>(arc)));
  if (extra == 0) return;
  const double th = tanHalfFan(s);
  const double z_min = s.reference_distance - s.z_half_range, z_max = s.reference_distance + s.z_half_range;
  const Eigen::Isometry3d T_CS = scannerFrameToPhysical(s).inverse();
  struct Scattered {
    double angle;
    pcl::PointXYZI point;
  };
  std::vector<Scattered> scattered;
  scattered.reserve(extra);
  while (scattered.size() < extra) {
    const double z = uniform(rng, z_min, z_max), x = uniform(rng, -z_max * th, z_max * th);
    if (std::abs(x) > z * th) continue;
    const Eigen::Vector3d p_c = T_CS * Eigen::Vector3d(x, 0.0, z);
    Scattered q;
    q.angle = std::atan2(x, z);
    q.point.x = static_cast<float>(p_c.x());
    q.point.y = 0.0f;
    q.point.z = static_cast<float>(p_c.z());
    q.point.intensity = static_cast<float>(uniform(rng, 200.0, 2000.0));
    scattered.push_back(q);
  }
  std::sort(scattered.begin(), scattered.end(),
            [](const Scattered& a, const Scattered& b) { return a.angle < b.angle; });
  const pcl::PointCloud<pcl::PointXYZI>& pixels = *out.cloud;
  const int n = s.points;
  const double half_fan = std::atan(th);
  auto merged = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  std::vector<SimLabel> labels;
  merged->points.reserve(pixels.size() + extra);
  labels.reserve(pixels.size() + extra);
  std::size_t next = 0;
  for (int k = 0; k < n; ++k) {
    const double a = -half_fan + 2.0 * half_fan * k / (n - 1);
    for (; next < scattered.size() && scattered[next].angle < a; ++next) {
      merged->points.push_back(scattered[next].point);
      labels.push_back(SimLabel::Clutter);
    }
    merged->points.push_back(pixels.points[static_cast<std::size_t>(k)]);
    labels.push_back(out.labels[static_cast<std::size_t>(k)]);
  }
  for (; next < scattered.size(); ++next) {
    merged->points.push_back(scattered[next].point);
    labels.push_back(SimLabel::Clutter);
  }
  merged->width = static_cast<std::uint32_t>(merged->points.size());
  merged->height = 1;
  merged->is_dense = false;
  out.cloud = merged;
  out.labels = std::move(labels);
}

}  // namespace detail
}  // namespace spherecal
