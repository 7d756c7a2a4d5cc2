// SPDX-License-Identifier: BSD-3-Clause
// Simulator core: robot poses, line-profiler ray casting, the dataset (presets and config
// validation: sim_config.cpp). Assumptions and their sources: docs/simulator.md.
#include "spherecal/sim/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "sim_internal.h"
#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {
namespace detail {

double rad(double deg) { return degToRad(deg); }

}  // namespace detail
namespace {

using detail::rad;

using Rng = std::mt19937_64;

using detail::uniform;
double gauss(Rng& rng, double sigma) {
  return sigma > 0 ? std::normal_distribution<double>(0.0, sigma)(rng) : 0.0;
}
bool chance(Rng& rng, double p) { return p > 0 && uniform(rng, 0.0, 1.0) < p; }

Eigen::Matrix3d eulerXyz(double a, double b, double c) {
  return (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(c, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

/// Uniform +-spread (degrees) about each axis.
Eigen::Matrix3d randomTilt(Rng& rng, double spread_deg) {
  const double s = rad(spread_deg);
  const double a = uniform(rng, -s, s), b = uniform(rng, -s, s), c = uniform(rng, -s, s);
  return eulerXyz(a, b, c);
}

Eigen::Vector3d randomUnit(Rng& rng) {
  Eigen::Vector3d v(gauss(rng, 1.0), gauss(rng, 1.0), gauss(rng, 1.0));
  if (v.norm() < 1e-12) return Eigen::Vector3d::UnitX();
  return v.normalized();
}
/// tan of the half fan angle: the X field of view is quoted at the reference distance.
double tanHalfFan(const SimScanner& s) { return 0.5 * s.fov_x / s.reference_distance; }

// Random streams of the issue-23 effects, each its own (xor'ed into the dataset or profile
// seed) so that switching one on moves no other draw.
constexpr std::uint64_t kHeadStream = 0x632be59bd9b4e019ULL;     // linearity shape, per head
constexpr std::uint64_t kClutterStream = 0x2545f4914f6cdd1dULL;  // scattered points, per profile

/// The head's linearity field: a combination of the 2-D Legendre terms of degree 2 and 3 in
/// (u, v) in [-1, 1]^2 (SimScanner::linearity_z), for z and for x, each scaled to a largest
/// |value| of 1 over the field.
struct HeadShape {
  static constexpr int kTerms = 7;
  std::array<double, kTerms> z{}, x{};

  static std::array<double, kTerms> terms(double u, double v) {
    const double p2u = 0.5 * (3 * u * u - 1), p2v = 0.5 * (3 * v * v - 1);
    const double p3u = 0.5 * (5 * u * u * u - 3 * u), p3v = 0.5 * (5 * v * v * v - 3 * v);
    return {p2u, p2v, u * v, p3u, p3v, p2u * v, u * p2v};
  }
  static double eval(const std::array<double, kTerms>& a, double u, double v) {
    const std::array<double, kTerms> t = terms(u, v);
    double sum = 0;
    for (int i = 0; i < kTerms; ++i) sum += a[i] * t[i];
    return sum;
  }
};

/// Coefficients N(0, 1), then scaled so that the largest |value| on a 41 x 41 grid of the
/// field is 1 (the linearity figure is that maximum).
std::array<double, HeadShape::kTerms> drawLinearityShape(Rng& rng) {
  std::array<double, HeadShape::kTerms> a{};
  for (double& c : a) c = gauss(rng, 1.0);
  double peak = 0;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) peak = std::max(peak, std::abs(HeadShape::eval(a, -1 + i / 20.0, -1 + j / 20.0)));
  if (peak > 0)
    for (double& c : a) c /= peak;
  return a;
}

/// The head of a scanner with linearity errors (all zero without: nothing drawn).
HeadShape drawHead(const SimScanner& s, std::uint64_t seed) {
  HeadShape head;
  if (s.linearity_z == 0 && s.linearity_x == 0) return head;
  Rng rng(seed ^ kHeadStream);
  head.z = drawLinearityShape(rng);
  head.x = drawLinearityShape(rng);
  return head;
}

/// A sphere centre (frame S) inside the measuring range, with |y| = offset.
Eigen::Vector3d sampleCenterS(const SimConfig& cfg, double radius, double y_s, Rng& rng) {
  const SimScanner& s = cfg.scanner;
  const double r = std::sqrt(std::max(0.0, radius * radius - y_s * y_s));
  const double margin = 0.5;
  // Visible arc: from the apex (z_c - r) to about z_c. Keep both inside the Z range.
  double z_lo = s.reference_distance - s.z_half_range + r + margin;
  double z_hi = s.reference_distance + s.z_half_range - margin;
  if (z_lo > z_hi) z_lo = z_hi = 0.5 * (z_lo + z_hi);
  const double z_mid = 0.5 * (z_lo + z_hi), z_half = 0.5 * (z_hi - z_lo) * cfg.spread_fraction;
  const double z = uniform(rng, z_mid - z_half, z_mid + z_half + 1e-12);
  const double x_half = std::max(0.0, z * tanHalfFan(s) - r - margin) * cfg.spread_fraction;
  const double x = uniform(rng, -x_half, x_half + 1e-12);
  return {x, y_s, z};
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& pose, double pos_sigma, double rot_sigma_rad,
                          Rng& rng) {
  const Eigen::Vector3d dp(gauss(rng, pos_sigma), gauss(rng, pos_sigma), gauss(rng, pos_sigma));
  const Eigen::Vector3d w(gauss(rng, rot_sigma_rad), gauss(rng, rot_sigma_rad),
                          gauss(rng, rot_sigma_rad));
  Eigen::Isometry3d out = pose;
  if (w.norm() > 0) out.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()) * pose.linear();
  out.translation() += dp;
  return out;
}

/// The physical sphere centre in S for a TRUE flange pose (eye-to-hand) or the scanner pose
/// (eye-in-hand), plus the TRUE pose. Shared by simulate() and simulateFreshPoses().
struct PoseDraw {
  Eigen::Isometry3d T_BE_true;
  Eigen::Vector3d center_s;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// The nominal orientation of the moving frame (flange for eye-to-hand, scanner for
/// eye-in-hand) before roll and tilt.
Eigen::Matrix3d nominalRotation(const SimConfig& cfg) {
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  if (cfg.setup == Setup::EyeToHand) {
    const Eigen::Vector3d view = (cfg.transform * T_SC.inverse()).linear().col(2);
    return Eigen::Quaterniond::FromTwoVectors(cfg.sphere_center.normalized(), -view).toRotationMatrix();
  }
  return Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

/// The TRUE pose that puts the sphere centre at `c_s` (frame S): nominal orientation, then
/// roll about the view axis and tilt (drawn from `rng`).
PoseDraw poseForCentre(const SimConfig& cfg, const Eigen::Vector3d& c_s, Rng& rng) {
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const double roll = rad(uniform(rng, -cfg.robot.roll_spread_deg, cfg.robot.roll_spread_deg));
  const Eigen::Matrix3d tilt = randomTilt(rng, cfg.robot.orientation_spread_deg);
  PoseDraw out;
  out.center_s = c_s;
  if (cfg.setup == Setup::EyeToHand) {
    const Eigen::Isometry3d T_BS = cfg.transform * T_SC.inverse();
    const Eigen::Vector3d view = T_BS.linear().col(2);  // S z axis in B: away from the sensor
    const Eigen::Vector3d p_b = T_BS * c_s;
    // Nominal: the stem (flange -> sphere) points toward the sensor, so the flange is behind
    // the sphere as seen by the scanner; then roll about the view axis and tilt.
    const Eigen::Matrix3d r0 = nominalRotation(cfg);
    const Eigen::Matrix3d r_be = Eigen::AngleAxisd(roll, view).toRotationMatrix() * r0 * tilt;
    out.T_BE_true.setIdentity();
    out.T_BE_true.linear() = r_be;
    out.T_BE_true.translation() = p_b - r_be * cfg.sphere_center;
  } else {
    const Eigen::Isometry3d T_ES = cfg.transform * T_SC.inverse();
    // Nominal: the scanner looks straight down (S z axis = -B z), then roll and tilt.
    const Eigen::Vector3d view(0, 0, -1);
    const Eigen::Matrix3d r0 = nominalRotation(cfg);
    const Eigen::Matrix3d r_bs = Eigen::AngleAxisd(roll, view).toRotationMatrix() * r0 * tilt;
    Eigen::Isometry3d T_BS = Eigen::Isometry3d::Identity();
    T_BS.linear() = r_bs;
    T_BS.translation() = cfg.sphere_center - r_bs * c_s;
    out.T_BE_true = T_BS * T_ES.inverse();
  }
  return out;
}

/// A pose with the sphere centre drawn where the sensor sees it whole: the line profiler's
/// measuring range at offset |y| = y_s, or the depth camera's field of view.
PoseDraw drawPose(const SimConfig& cfg, double radius, double y_s, Rng& rng) {
  if (cfg.sensor == SensorKind::Cloud)
    return poseForCentre(cfg, detail::sampleCameraCentre(cfg.camera, radius, cfg.spread_fraction, rng), rng);
  return poseForCentre(cfg, sampleCenterS(cfg, radius, y_s, rng), rng);
}

/// Offsets |y| / R: stratified over [min, max], the first `near_equator` within
/// [min, min + 0.1] (capped at max), shuffled. With min = 0 (every older preset) the draws
/// are those of the [0, max] version bit for bit.
std::vector<double> drawOffsets(const SimConfig& cfg, int n, Rng& rng) {
  std::vector<double> u(n);
  const int n_eq = std::min(cfg.near_equator, n);
  const double lo_all = cfg.offset_min_fraction, width = cfg.offset_max_fraction - lo_all;
  const double eq_max = std::min(lo_all + 0.1, cfg.offset_max_fraction);
  for (int i = 0; i < n; ++i) {
    if (i < n_eq) {
      u[i] = uniform(rng, lo_all, eq_max);
    } else {
      const int m = n - n_eq, k = i - n_eq;
      const double lo = lo_all + width * k / m, hi = lo_all + width * (k + 1) / m;
      u[i] = uniform(rng, lo, hi);
    }
  }
  std::shuffle(u.begin(), u.end(), rng);
  return u;
}
}  // namespace

Eigen::Isometry3d scannerFrameToPhysical(const SimScanner& scanner) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (scanner.height_convention) {
    T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    T.translation() = Eigen::Vector3d(0, 0, scanner.reference_distance);
  }
  return T;
}

pcl::PointCloud<pcl::PointXYZI>::Ptr simulateProfile(const SimScanner& s,
                                                     const Eigen::Vector3d& center_c,
                                                     double radius, std::uint64_t seed) {
  return simulateLabelledProfile(s, center_c, radius, seed).cloud;
}

namespace {

/// Clutter (SimScanner::clutter_*): points spread uniformly over the field of view (frame S,
/// rejection from the bounding rectangle), merged with the pixels in fan-angle order.
void addClutter(const SimScanner& s, std::uint64_t seed, SimProfile& out) {
  Rng rng(seed ^ kClutterStream);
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

SimProfile simulateProfileOfHead(const SimScanner& s, const HeadShape& head, const Eigen::Vector3d& center_c,
                                 double radius, std::uint64_t seed) {
  Rng rng(seed);
  // The real-scan effects draw from their own stream: the draws above stay where they were.
  Rng real_rng(seed ^ 0xd1b54a32d192ed03ULL);
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(s);
  const Eigen::Vector3d c = T_SC * center_c;  // frame S
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int n = s.points;
  const double half_fan = std::atan(tanHalfFan(s));
  const double z_min = s.reference_distance - s.z_half_range;
  const double z_max = s.reference_distance + s.z_half_range;
  const Eigen::Vector3d receiver(0.0, s.receiver_y, s.receiver_z);
  const double r_sec = std::sqrt(std::max(0.0, radius * radius - c.y() * c.y()));
  const double end_scale = r_sec > 0 ? std::min(3.0, radius / r_sec) : 3.0;

  std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>> dir(n);
  std::vector<double> range(n, nan), intensity(n, 0.0);
  std::vector<double> phi_of(n, nan), cos_of(n, 1.0), radial(n, 0.0), ou_of(n, 0.0);  // per sphere hit
  std::vector<SimLabel> label(n, SimLabel::None);
  std::vector<int> on_sphere;  // pixel indices of visible sphere points, in x order
  // Correlated residual (Ornstein-Uhlenbeck in arc length u), advanced at every sphere hit.
  double ou = 0, ou_u = 0;
  bool ou_started = false;
  for (int k = 0; k < n; ++k) {
    const double a = -half_fan + 2.0 * half_fan * k / (n - 1);
    if (s.bow != 0) {
      // The bowed sheet (SimScanner::bow): y grows with range along each ray.
      const double ta = std::tan(a), q = ta / tanHalfFan(s);
      dir[k] = Eigen::Vector3d(ta, s.bow / s.reference_distance * q * q, 1.0).normalized();
    } else {
      dir[k] = Eigen::Vector3d(std::sin(a), 0.0, std::cos(a));
    }
    // Ray t * dir against the sphere: t^2 - 2 t (dir.c) + |c|^2 - R^2 = 0, nearest root.
    const double b = dir[k].dot(c);
    const double disc = b * b - (c.squaredNorm() - radius * radius);
    if (disc > 0) {
      const double t = b - std::sqrt(disc);
      if (t <= 0) continue;
      const Eigen::Vector3d p = t * dir[k];
      const Eigen::Vector3d normal = (p - c) / radius;
      const double cos_i = -normal.dot(dir[k]);
      // Seen only where the surface faces the receiver too (triangulation baseline).
      if (normal.dot(receiver - p) <= 0 || cos_i <= 0) continue;
      double offset = gauss(rng, s.noise_sigma / std::pow(std::max(cos_i, s.noise_cos_floor),
                                                          s.noise_incidence_power));
      // Arc angle in the section: 0 at the apex (toward the sensor), +-90 deg at the ends.
      const double phi = std::atan2(p.x() - c.x(), c.z() - p.z()) * 180.0 / kPi;
      phi_of[k] = phi;
      // Incidence in the laser plane (the section circle's normal): the real-scan offsets are
      // section-radial, as a circle fit of the profile sees them.
      cos_of[k] = r_sec > 0 ? std::min(1.0, cos_i * radius / r_sec) : cos_i;
      if (s.correlated_sigma > 0) {
        const double u = r_sec * rad(phi);
        const double rho = ou_started ? std::exp(-std::abs(u - ou_u) / s.correlation_length) : 0.0;
        ou = rho * ou + std::sqrt(1.0 - rho * rho) * gauss(real_rng, s.correlated_sigma);
        ou_u = u;
        ou_started = true;
        ou_of[k] = ou;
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
        intensity[k] = 4095.0;  // saturated
        label[k] = SimLabel::Spike;
      } else {
        intensity[k] = 4095.0 * std::sqrt(cos_i);
        label[k] = SimLabel::Sphere;
      }
      const double p_drop = cos_i < s.dropout_end_cos ? std::max(s.dropout_prob, s.dropout_end_prob)
                                                      : s.dropout_prob;
      if (chance(rng, p_drop)) {
        label[k] = SimLabel::None;
        continue;
      }
      range[k] = t + offset;
      on_sphere.push_back(k);
    } else if (s.background) {
      // Fixture plate z = c_z + R + gap (frame S), limited in x around the sphere.
      const double z_plate = c.z() + radius + s.background_gap;
      const double t = z_plate / dir[k].z();
      const Eigen::Vector3d p = t * dir[k];
      if (std::abs(p.x() - c.x()) > s.background_half_width) continue;
      if (chance(rng, s.dropout_prob)) continue;
      range[k] = t + gauss(rng, s.noise_sigma / std::max(dir[k].z(), s.noise_cos_floor));
      intensity[k] = 1500.0;
      label[k] = SimLabel::Background;
    }
  }
  // Outlier clusters at both arc ends (Liu 2021 section 2.1, Fig. 4).
  if (!on_sphere.empty() && s.end_cluster_points > 0) {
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
        range[k] += amp * w + gauss(rng, 0.2 * std::abs(amp));
        label[k] = SimLabel::EndCluster;
      }
    }
  }
  // Real-scan effects relative to the measured arc [phi_lo, phi_hi] (the sphere points left
  // after dropouts, before clipping and cuts). Per-profile draws in a fixed order from real_rng.
  double phi_lo = 1e9, phi_hi = -1e9;
  for (int k : on_sphere) {
    phi_lo = std::min(phi_lo, phi_of[k]);
    phi_hi = std::max(phi_hi, phi_of[k]);
  }
  // Per-profile scale of the correlated parts (surface finish, exposure vary between captures).
  const double scale = s.noise_profile_spread > 0 ? std::exp(gauss(real_rng, s.noise_profile_spread)) : 1.0;
  if (s.correlated_sigma > 0)
    for (int k = 0; k < n; ++k) radial[k] += scale * ou_of[k];
  if (s.smooth_noise_sigma > 0) {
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
      if (!std::isfinite(phi_of[k])) continue;
      double v = 0;
      for (int j = -half; j <= half; ++j)
        if (k + j >= 0 && k + j < n) v += kernel[j + half] * white[k + j];
      radial[k] += scale * s.smooth_noise_sigma * v / std::sqrt(norm);
    }
  }
  auto sign = [&real_rng](double p_plus) { return chance(real_rng, p_plus) ? 1.0 : -1.0; };
  if (s.undulation_amplitude > 0) {
    const double amp = s.undulation_amplitude * uniform(real_rng, 0.5, 1.5);
    const double wavelength = s.undulation_wavelength * uniform(real_rng, 0.7, 1.3);
    const double phase = uniform(real_rng, 0.0, 2.0 * kPi);
    for (int k = 0; k < n; ++k)
      if (std::isfinite(phi_of[k])) radial[k] += amp * std::sin(2.0 * kPi * r_sec * rad(phi_of[k]) / wavelength + phase);
  }
  for (int end = 0; end < 2 && s.end_ramp_prob > 0; ++end) {
    if (!chance(real_rng, s.end_ramp_prob)) continue;
    const double sigma_ln = std::log(s.end_ramp_height_p90 / s.end_ramp_height) / 1.2815515655446004;
    const double h = sign(s.end_ramp_outward) * s.end_ramp_height * std::exp(gauss(real_rng, sigma_ln));
    const double L = uniform(real_rng, s.end_ramp_deg_min, s.end_ramp_deg_max);
    for (int k = 0; k < n; ++k) {
      if (!std::isfinite(phi_of[k])) continue;
      const double from_end = end == 0 ? phi_of[k] - phi_lo : phi_hi - phi_of[k];
      if (from_end < L) radial[k] += h * (1.0 - from_end / L) * (1.0 - from_end / L);
    }
  }
  for (int end = 0; end < 2 && s.end_bump_prob > 0; ++end) {
    if (!chance(real_rng, s.end_bump_prob)) continue;
    const double h = sign(s.end_bump_outward) * s.end_bump_height * uniform(real_rng, 0.5, 1.5);
    const double L = s.end_bump_deg * uniform(real_rng, 0.5, 1.5);
    for (int k = 0; k < n; ++k) {
      if (!std::isfinite(phi_of[k])) continue;
      const double from_end = end == 0 ? phi_of[k] - phi_lo : phi_hi - phi_of[k];
      if (from_end < L) {
        radial[k] += h;
        if (label[k] == SimLabel::Sphere) label[k] = SimLabel::EndBump;
      }
    }
  }
  // Losses: a depth limit crossing the arc at +-phi_clip, a FOV edge at one side's phi_cut.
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
    if (!std::isfinite(phi_of[k]) || !std::isfinite(range[k])) continue;
    if (radial[k] != 0) range[k] -= radial[k] / std::max(cos_of[k], s.noise_cos_floor);
    const double z = range[k] * dir[k].z();
    if (z > clip_z || phi_of[k] < cut_phi_lo || phi_of[k] > cut_phi_hi) range[k] = nan;
  }
  // The FOV edge also hides the background beyond it.
  if (cut_phi_lo > -1e9 || cut_phi_hi < 1e9)
    for (int k = 0; k < n; ++k) {
      if (label[k] != SimLabel::Background) continue;
      const double x = range[k] * dir[k].x();
      if ((cut_phi_hi < 1e9 && x > c.x() + r_sec * std::sin(rad(cut_phi_hi))) ||
          (cut_phi_lo > -1e9 && x < c.x() + r_sec * std::sin(rad(cut_phi_lo))))
        range[k] = nan;
    }
  SimProfile out;
  out.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  pcl::PointCloud<pcl::PointXYZI>& cloud = *out.cloud;
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.height = 1;
  cloud.is_dense = false;
  cloud.points.resize(n);
  const Eigen::Isometry3d T_CS = T_SC.inverse();
  const bool linearity = s.linearity_z != 0 || s.linearity_x != 0;
  const double tan_half = tanHalfFan(s);
  for (int k = 0; k < n; ++k) {
    pcl::PointXYZI& pt = cloud.points[k];
    Eigen::Vector3d p_s = range[k] * dir[k];
    if (linearity && std::isfinite(range[k])) {
      // The head's linearity error of the reported position (fixed field over the FOV).
      const double u = p_s.x() / (p_s.z() * tan_half), v = (p_s.z() - s.reference_distance) / s.z_half_range;
      p_s.x() += s.linearity_x * HeadShape::eval(head.x, u, v);
      p_s.z() += s.linearity_z * HeadShape::eval(head.z, u, v);
    }
    if (!std::isfinite(range[k]) || p_s.z() < z_min || p_s.z() > z_max) {
      pt.x = pt.y = pt.z = std::numeric_limits<float>::quiet_NaN();
      pt.intensity = 0.0f;
      label[k] = SimLabel::None;
      continue;
    }
    const Eigen::Vector3d p_c = T_CS * p_s;
    pt.x = static_cast<float>(p_c.x());
    pt.y = 0.0f;  // in the laser plane by construction
    pt.z = static_cast<float>(p_c.z());
    pt.intensity = static_cast<float>(intensity[k]);
  }
  out.labels = std::move(label);
  addClutter(s, seed, out);
  return out;
}

}  // namespace

SimProfile simulateLabelledProfile(const SimScanner& s, const Eigen::Vector3d& center_c,
                                   double radius, std::uint64_t seed) {
  return simulateProfileOfHead(s, drawHead(s, seed), center_c, radius, seed);
}

SimulatedDataset simulate(const SimConfig& cfg, std::uint64_t seed) {
  detail::validateSimConfig(cfg);
  Rng rng(seed);
  const int n = cfg.n_calibrate + cfg.n_verify;
  const double radius_true = cfg.sphere_radius + cfg.radius_certificate_error;
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(cfg.scanner);
  const Eigen::Isometry3d T_CS = T_SC.inverse();

  SimulatedDataset out;
  Dataset& ds = out.dataset;
  ds.setup = cfg.setup;
  ds.units = "mm";
  ds.unit_scale = 1.0;
  ds.sphere_radius = cfg.sphere_radius;
  if (cfg.write_sphere_center) ds.sphere_center = cfg.sphere_center;
  ds.center_side = cfg.write_sides ? Side::Plus : kSideAuto;
  ds.poses_path = "poses.csv";
  ds.convention = PoseConvention::Quaternion;
  ds.sensor = cfg.sensor;
  const bool cloud = cfg.sensor == SensorKind::Cloud;
  // A head with a bow says so, as its datasheet would (formats.md, manifest `scanner`).
  if (cfg.scanner.bow != 0) ds.scanner = Dataset::ScannerSpec{std::abs(cfg.scanner.bow), cfg.scanner.fov_x};

  out.truth = simTruthHeader(cfg, seed);
  SimTruth& truth = out.truth;

  const std::vector<double> offsets = drawOffsets(cfg, n, rng);
  std::vector<int> gross_idx(cfg.n_calibrate);
  for (int i = 0; i < cfg.n_calibrate; ++i) gross_idx[i] = i;
  std::shuffle(gross_idx.begin(), gross_idx.end(), rng);
  gross_idx.resize(cfg.robot.gross_errors);

  // The robot's systematic error field, fixed for the cell (its own stream: changing it does
  // not change the poses).
  Rng cell_rng(seed ^ 0x9e3779b97f4a7c15ULL);
  Eigen::Matrix3d sys_m;
  Eigen::Matrix3d sys_q[3];
  const double unit = 1.0 / std::sqrt(3.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) sys_m(r, c) = gauss(cell_rng, unit);
  for (Eigen::Matrix3d& q : sys_q) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q(r, c) = gauss(cell_rng, unit);
    q = (0.5 * (q + q.transpose())).eval();
  }
  const Eigen::Matrix3d r_nominal = nominalRotation(cfg);
  // One head per dataset: its linearity field (own stream) is shared by every profile.
  const HeadShape head = drawHead(cfg.scanner, seed);
  auto systematic = [&](const Eigen::Isometry3d& T_BE_true) -> Eigen::Vector3d {
    if (cfg.robot.systematic_mm == 0) return Eigen::Vector3d::Zero();
    // Orientation of the moving frame (flange, or scanner S for eye-in-hand).
    const Eigen::Matrix3d r = cfg.setup == Setup::EyeToHand
                                  ? T_BE_true.linear()
                                  : Eigen::Matrix3d((T_BE_true * cfg.transform * T_CS).linear());
    const Eigen::AngleAxisd aa(r * r_nominal.transpose());
    const Eigen::Vector3d w = aa.angle() * aa.axis() / 0.5;
    Eigen::Vector3d quad(w.dot(sys_q[0] * w), w.dot(sys_q[1] * w), w.dot(sys_q[2] * w));
    return cfg.robot.systematic_mm * (sys_m * w + 0.5 * quad);
  };

  for (int i = 0; i < n; ++i) {
    // Side in the reported frame C; y_S = +-y_C depending on the z convention.
    const Side side = chance(rng, 0.5) ? Side::Plus : Side::Minus;
    const double y_c = sign(side) * offsets[i] * radius_true;
    const double y_s = (T_SC.linear() * Eigen::Vector3d(0, y_c, 0)).y();
    const PoseDraw draw = drawPose(cfg, radius_true, y_s, rng);
    const bool gross = std::find(gross_idx.begin(), gross_idx.end(), i) != gross_idx.end();
    Eigen::Isometry3d reported = perturb(draw.T_BE_true, cfg.robot.position_sigma,
                                         rad(cfg.robot.rotation_sigma_deg), rng);
    reported.translation() += systematic(draw.T_BE_true);
    if (gross) {
      const Eigen::Vector3d axis = randomUnit(rng), dir = randomUnit(rng);
      reported.linear() = Eigen::AngleAxisd(rad(cfg.robot.gross_rotation_deg), axis) * reported.linear();
      reported.translation() += cfg.robot.gross_position_mm * dir;
    }
    const std::uint64_t profile_seed = rng();

    char name[32];
    std::snprintf(name, sizeof name, "scans/%03d.pcd", i);
    DatasetSample sample;
    sample.scan = name;
    sample.scan_path = name;
    sample.T_BE = reported;
    sample.role = i < cfg.n_calibrate ? Role::Calibrate : Role::Verify;
    sample.side = cfg.write_sides ? side : kSideAuto;
    sample.line = i + 2;
    ds.samples.push_back(sample);

    SimTruth::Sample ts;
    ts.scan = name;
    ts.role = sample.role;
    ts.T_BE_true = draw.T_BE_true;
    ts.center_scanner = T_CS * draw.center_s;
    ts.section_radius = std::sqrt(std::max(0.0, radius_true * radius_true - y_c * y_c));
    ts.side = side;
    ts.gross_pose_error = gross;
    if (cloud) {
      // A cloud has no section; its centre's side is where the centre is (formats.md).
      ts.section_radius = radius_true;
      ts.side = ts.center_scanner.y() < 0 ? Side::Minus : Side::Plus;
    }
    truth.samples.push_back(ts);

    SimProfile profile = cloud ? simulateDepthCloud(cfg.camera, ts.center_scanner, radius_true, profile_seed)
                               : simulateProfileOfHead(cfg.scanner, head, ts.center_scanner, radius_true, profile_seed);
    out.profiles.push_back(profile.cloud);
    out.labels.push_back(std::move(profile.labels));
  }
  return out;
}

AlignedVector<Eigen::Isometry3d> simulateFreshPoses(const SimConfig& cfg, std::size_t count,
                                                    std::uint64_t seed) {
  detail::validateSimConfig(cfg);
  Rng rng(seed);
  const double radius_true = cfg.sphere_radius + cfg.radius_certificate_error;
  AlignedVector<Eigen::Isometry3d> poses;
  poses.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double y_s = uniform(rng, -cfg.offset_max_fraction, cfg.offset_max_fraction) * radius_true;
    poses.push_back(drawPose(cfg, radius_true, y_s, rng).T_BE_true);
  }
  return poses;
}

}  // namespace spherecal
