// SPDX-License-Identifier: BSD-3-Clause
// The simulator's fitted real-scan noise model: each effect present with its
// configured size, determinism, validation, and the older presets unchanged bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>
#include <cstring>
#include <map>

#include "spherecal/error.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

/// Float storage of coordinates of |c| < ~200 mm (half an ulp at 256), as test_sim_simulator.
const double kFloatTol = 256.0 * std::numeric_limits<float>::epsilon();

/// FNV-1a over the bytes of every reported pose and every point (x, y, z, intensity) of a
/// simulated dataset: any change of any output bit changes it.
std::uint64_t datasetHash(const SimulatedDataset& sim) {
  std::uint64_t h = 1469598103934665603ULL;
  auto eat = [&h](const void* p, std::size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  };
  for (const DatasetSample& s : sim.dataset.samples) eat(s.T_BE.matrix().data(), 16 * sizeof(double));
  for (const auto& cloud : sim.profiles)
    for (const pcl::PointXYZI& p : *cloud) {
      const float v[4] = {p.x, p.y, p.z, p.intensity};
      eat(v, sizeof v);
    }
  return h;
}

// Pinned with the simulator before the real-noise model was added (commit fcde378): the
// older presets must keep their output so that bench/results/accuracy.md stays comparable.
// std::normal_distribution's algorithm is the library's own: the values hold for libstdc++.
#ifdef __GLIBCXX__
/// Each preset's dataset at seed 42 hashes to its pinned value.
void expectPinned(const std::map<std::string, std::uint64_t>& pinned) {
  for (const auto& [name, hash] : pinned) {
    SCOPED_TRACE(name);
    const std::uint64_t got = datasetHash(simulate(simPreset(name), 42));
    EXPECT_EQ(got, hash) << name << " 0x" << std::hex << got;
  }
}

TEST(SimNoisePresets, OlderPresetsKeepTheirOutputBitForBit) {
  expectPinned({{"paper", 0x7b89ce7ceccd56f2ULL},
                {"clean", 0x002c304b5a11b475ULL},
                {"hard", 0x53e0d685b0ab641cULL},
                {"eye-in-hand", 0x4a5b237f77177158ULL}});
}

// Pinned: real-noise's value is its output without the head-error and clutter parameters (its
// files at seeds 7 and 42 compared byte for byte), and the described presets' as they are
// defined: a change of any of them must be deliberate.
TEST(SimNoisePresets, RealNoiseAndTheDescribedPresetsKeepTheirOutputBitForBit) {
  expectPinned({{"real-noise", 0xee7f615d0f36ca91ULL},
                {"small-ball", 0x2b9b715c51a858f9ULL},
                {"clutter", 0x39854666c14eef1eULL},
                {"robot-error", 0x6675cac468e0b3adULL},
                {"paper-cell", 0x0066b6b7b7e64d62ULL}});
}
#endif

/// The paper cell with every noise and outlier source off, sharp ends (no point with
/// cos i < 0.3, so the cos floor 0.1 never scales an offset), no background.
SimConfig quietConfig() {
  SimConfig cfg = simPreset("paper");
  SimScanner& s = cfg.scanner;
  s.noise_sigma = 0;
  s.dropout_prob = 0;
  s.dropout_end_prob = 1.0;
  s.dropout_end_cos = 0.3;
  s.end_cluster_prob = 0;
  s.spike_prob = 0;
  s.ramp_amplitude = 0;
  s.background = false;
  cfg.n_calibrate = 20;
  cfg.n_verify = 0;
  return cfg;
}

/// A finite point of a simulated arc: arc angle (deg, 0 at the apex, as the simulator's phi)
/// and arc length (mm) about the true section centre, and its radial residual (mm).
struct ArcPoint {
  double phi = 0, u = 0, residual = 0;
  SimLabel label = SimLabel::None;
};

std::vector<ArcPoint> arcPoints(const SimulatedDataset& sim, std::size_t i, const SimScanner& sc) {
  const SimTruth::Sample& t = sim.truth.samples[i];
  const double toward_sensor = sc.height_convention ? +1.0 : -1.0;
  std::vector<ArcPoint> out;
  const auto& cloud = *sim.profiles[i];
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    if (!std::isfinite(cloud[k].x)) continue;
    const double dx = cloud[k].x - t.center_scanner.x(), dz = cloud[k].z - t.center_scanner.z();
    ArcPoint a;
    a.phi = std::atan2(dx, toward_sensor * dz) * 180.0 / M_PI;
    a.u = t.section_radius * a.phi * M_PI / 180.0;
    a.residual = std::hypot(dx, dz) - t.section_radius;
    a.label = sim.labels[i][k];
    out.push_back(a);
  }
  return out;
}

/// Float storage of coordinates plus the second-order error of applying a section-radial
/// offset along the ray: the point moves offset / cos i (cos i >= 0.3 in quietConfig), whose
/// tangential part adds (offset / cos i)^2 sin^2 i / (2 r) to the radius (r >= R sqrt(1 -
/// 0.9^2) = 6.5 mm, the smallest section).
double offsetTol(double offset) {
  const double along_ray = offset / 0.3, r_min = 15.0 * std::sqrt(1 - 0.81);
  return kFloatTol + along_ray * along_ray / (2 * r_min);
}

/// Pooled lag-1 correlation and sd of zero-mean residuals (consecutive points of each arc),
/// and the mean of exp(-du / length) over the same pairs.
struct Pooled {
  double corr = 0, sd = 0, expected_corr = 0;
  std::size_t n = 0;
};

Pooled pool(const SimConfig& cfg, int seeds, double length) {
  double sxy = 0, sxx = 0, sexp = 0;
  std::size_t pairs = 0, n = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const std::vector<ArcPoint> a = arcPoints(sim, i, cfg.scanner);
      for (std::size_t k = 0; k < a.size(); ++k) {
        sxx += a[k].residual * a[k].residual;
        ++n;
        if (k + 1 < a.size()) {
          sxy += a[k].residual * a[k + 1].residual;
          sexp += length > 0 ? std::exp(-std::abs(a[k + 1].u - a[k].u) / length) : 0.0;
          ++pairs;
        }
      }
    }
  }
  Pooled p;
  p.corr = sxy / sxx;
  p.sd = std::sqrt(sxx / double(n));
  p.expected_corr = sexp / double(pairs);
  p.n = n;
  return p;
}

/// 5 x the standard error of a lag-1 correlation estimate from n points of an AR(1) series
/// with coefficient rho: sqrt((1 - rho^2) / n) (Bartlett's formula).
double corrTol(double rho, std::size_t n) { return 5.0 * std::sqrt((1 - rho * rho) / double(n)); }
/// 5 x the standard error of an sd estimate from n points with lag-1 correlation rho.
double sdTol(double sigma, double rho, std::size_t n) {
  const double n_eff = double(n) * (1 - rho) / (1 + rho);
  return 5.0 * sigma / std::sqrt(2.0 * n_eff);
}

TEST(SimNoiseCorrelated, OrnsteinUhlenbeckHasItsSdAndCorrelationLength) {
  SimConfig cfg = quietConfig();
  cfg.scanner.correlated_sigma = 0.01;
  cfg.scanner.correlation_length = 0.2;
  const Pooled p = pool(cfg, 3, cfg.scanner.correlation_length);
  SCOPED_TRACE(p.n);
  EXPECT_NEAR(p.corr, p.expected_corr, corrTol(p.expected_corr, p.n));
  EXPECT_NEAR(p.sd, cfg.scanner.correlated_sigma, sdTol(cfg.scanner.correlated_sigma, p.expected_corr, p.n));
  EXPECT_GT(p.expected_corr, 0.5);  // the pitch (0.04 mm) is well below the length: a real test
}

TEST(SimNoiseCorrelated, PixelSmoothedNoiseHasItsSdAndNeighbourCorrelation) {
  SimConfig cfg = quietConfig();
  cfg.scanner.smooth_noise_sigma = 0.02;
  cfg.scanner.smooth_noise_pixels = 0.8;
  const Pooled p = pool(cfg, 3, 0);
  const double expected = std::exp(-1.0 / (4 * 0.8 * 0.8));
  SCOPED_TRACE(p.n);
  EXPECT_NEAR(p.corr, expected, corrTol(expected, p.n));
  EXPECT_NEAR(p.sd, 0.02, sdTol(0.02, expected, p.n));
}

TEST(SimNoiseCorrelated, ThePresetsNoiseIsTheFittedNotWhite) {
  // real-noise's correlated parts, about the true circle: lag-1 correlation and sd within the
  // real arcs' p10-p90 (0.68-0.79 and 0.018-0.033 mm, bench/results/simulator_noise.md).
  SimConfig cfg = simPreset("real-noise");
  cfg.scanner.end_ramp_prob = cfg.scanner.end_bump_prob = 0;
  cfg.scanner.background = false;
  cfg.scanner.noise_profile_spread = 0;
  const Pooled p = pool(cfg, 2, 0);
  EXPECT_GT(p.corr, 0.68);
  EXPECT_LT(p.corr, 0.79);
  EXPECT_GT(p.sd, 0.018);
  EXPECT_LT(p.sd, 0.033);
}

TEST(SimNoiseUndulation, SinusoidStaysWithinItsAmplitudeRange) {
  SimConfig cfg = quietConfig();
  cfg.scanner.undulation_amplitude = 0.02;
  cfg.scanner.undulation_wavelength = 3.0;
  for (int seed = 1; seed <= 3; ++seed) {
    const SimulatedDataset sim = simulate(cfg, static_cast<std::uint64_t>(seed));
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      const std::vector<ArcPoint> a = arcPoints(sim, i, cfg.scanner);
      double max_abs = 0;
      for (const ArcPoint& q : a) max_abs = std::max(max_abs, std::abs(q.residual));
      SCOPED_TRACE(std::to_string(seed) + ":" + std::to_string(i));
      EXPECT_LE(max_abs, 1.5 * 0.02 + offsetTol(0.03));
      // An arc of more than 1.3 x 3 mm sees a full period: its peak is the amplitude (>= 0.5 x).
      if (a.back().u - a.front().u > 4.0) {
        EXPECT_GE(max_abs, 0.5 * 0.02 - offsetTol(0.03));
      }
    }
  }
}

TEST(SimNoiseEnds, RampHasItsHeightLengthAndSign) {
  // Compared pixel by pixel with the ramp-free twin (same seed: the ramp moves no other draw),
  // whose exact points give each pixel's true arc angle.
  const SimConfig quiet = quietConfig();
  const SimulatedDataset twin = simulate(quiet, 5);
  for (double outward : {1.0, 0.0}) {
    SimConfig cfg = quiet;
    SimScanner& s = cfg.scanner;
    s.end_ramp_prob = 1;
    s.end_ramp_height = s.end_ramp_height_p90 = 0.05;  // log-normal of zero spread: exact
    s.end_ramp_outward = outward;
    s.end_ramp_deg_min = s.end_ramp_deg_max = 10;
    const double h = outward > 0 ? 0.05 : -0.05;
    const SimulatedDataset sim = simulate(cfg, 5);
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      SCOPED_TRACE(std::to_string(outward) + " " + std::to_string(i));
      const std::vector<ArcPoint> a = arcPoints(sim, i, s), t = arcPoints(twin, i, s);
      ASSERT_EQ(a.size(), t.size());
      ASSERT_GT(a.size(), 10u);
      const double lo = t.front().phi, hi = t.back().phi;
      for (std::size_t k = 0; k < a.size(); ++k) {
        const double from_end = std::min(t[k].phi - lo, hi - t[k].phi);
        const double w = from_end < 10 ? (1 - from_end / 10) * (1 - from_end / 10) : 0.0;
        EXPECT_NEAR(a[k].residual, h * w, offsetTol(0.05)) << t[k].phi;
      }
    }
  }
}

TEST(SimNoiseEnds, BumpsAreLabelledAndOffsetAtBothEnds) {
  SimConfig cfg = quietConfig();
  cfg.scanner.end_bump_prob = 1;
  cfg.scanner.end_bump_deg = 4;
  cfg.scanner.end_bump_height = 0.04;
  cfg.scanner.end_bump_outward = 1;
  const SimulatedDataset sim = simulate(cfg, 6), twin = simulate(quietConfig(), 6);
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    SCOPED_TRACE(i);
    const std::vector<ArcPoint> a = arcPoints(sim, i, cfg.scanner), t = arcPoints(twin, i, cfg.scanner);
    ASSERT_EQ(a.size(), t.size());
    const double lo = t.front().phi, hi = t.back().phi;  // the exact twin's angles
    std::size_t bumps = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
      const ArcPoint& q = a[k];
      const double from_end = std::min(t[k].phi - lo, hi - t[k].phi);
      if (q.label == SimLabel::EndBump) {
        ++bumps;
        EXPECT_LT(from_end, 1.5 * 4 + 1e-6);
        EXPECT_GE(q.residual, 0.5 * 0.04 - offsetTol(0.06));
        EXPECT_LE(q.residual, 1.5 * 0.04 + offsetTol(0.06));
      } else {
        EXPECT_EQ(q.label, SimLabel::Sphere);
        EXPECT_GT(from_end, 0.5 * 4 - 1e-6);
        EXPECT_NEAR(q.residual, 0.0, kFloatTol);
      }
    }
    EXPECT_TRUE(a.front().label == SimLabel::EndBump && a.back().label == SimLabel::EndBump);
    EXPECT_GT(bumps, 2u);
  }
}

TEST(SimNoiseLosses, DepthClipRemovesThePointsBeyondTheClipDepth) {
  SimConfig cfg = quietConfig();
  cfg.scanner.dropout_end_cos = 0.05;  // lit arcs reach ~85 deg: the clip is what ends them
  cfg.scanner.depth_clip_prob = 1;
  cfg.scanner.depth_clip_deg_min = cfg.scanner.depth_clip_deg_max = 50;
  const SimulatedDataset sim = simulate(cfg, 8);
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    SCOPED_TRACE(i);
    const std::vector<ArcPoint> a = arcPoints(sim, i, cfg.scanner);
    const SimTruth::Sample& t = sim.truth.samples[i];
    const double toward_sensor = cfg.scanner.height_convention ? +1.0 : -1.0;
    // The clip is a depth: no point farther from the sensor than the arc at 50 deg.
    const double limit = t.section_radius * std::cos(50 * M_PI / 180);
    double deepest = 1e9;
    for (const auto& p : *sim.profiles[i]) {
      if (!std::isfinite(p.x)) continue;
      const double height = toward_sensor * (p.z - t.center_scanner.z());  // toward the sensor
      EXPECT_GE(height, limit - kFloatTol);
      deepest = std::min(deepest, height);
    }
    EXPECT_LT(deepest, limit + 0.05 * t.section_radius);  // and the arc reaches the clip
    EXPECT_FALSE(a.empty());
  }
}

TEST(SimNoiseLosses, FovCutLimitsOneSideOfTheArc) {
  SimConfig cfg = quietConfig();
  cfg.scanner.fov_cut_prob = 1;
  cfg.scanner.fov_cut_deg_min = cfg.scanner.fov_cut_deg_max = 30;
  const SimulatedDataset sim = simulate(cfg, 9);
  int low_side = 0, high_side = 0;
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    SCOPED_TRACE(i);
    const std::vector<ArcPoint> a = arcPoints(sim, i, cfg.scanner);
    ASSERT_FALSE(a.empty());
    const double lo = a.front().phi, hi = a.back().phi;
    // One end at most at the cut, the other beyond it (the lit arc reaches 40-70 deg).
    EXPECT_TRUE((hi <= 30 + 1e-6 && lo < -35) || (lo >= -30 - 1e-6 && hi > 35)) << lo << " " << hi;
    high_side += hi <= 30 + 1e-6;
    low_side += lo >= -30 - 1e-6;
  }
  EXPECT_GT(low_side, 0);
  EXPECT_GT(high_side, 0);
}

TEST(SimNoiseLabels, LabelsMatchThePointsInEveryPreset) {
  for (const std::string& name : simPresetNames()) {
    SCOPED_TRACE(name);
    const SimulatedDataset sim = simulate(simPreset(name), 4);
    ASSERT_EQ(sim.labels.size(), sim.profiles.size());
    std::size_t bumps = 0;
    for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
      ASSERT_EQ(sim.labels[i].size(), sim.profiles[i]->size());
      for (std::size_t k = 0; k < sim.labels[i].size(); ++k) {
        EXPECT_EQ(sim.labels[i][k] == SimLabel::None, !std::isfinite((*sim.profiles[i])[k].x)) << i << ":" << k;
        bumps += sim.labels[i][k] == SimLabel::EndBump;
      }
    }
    // Only real-noise has end bumps (the other presets do not use the real-scan effects).
    EXPECT_EQ(bumps > 0, name == "real-noise");
  }
}

TEST(SimNoiseDeterminism, RealNoiseIsDeterministicPerSeed) {
  const SimConfig cfg = simPreset("real-noise");
  EXPECT_EQ(datasetHash(simulate(cfg, 77)), datasetHash(simulate(cfg, 77)));
  EXPECT_NE(datasetHash(simulate(cfg, 77)), datasetHash(simulate(cfg, 78)));
}

TEST(SimNoiseDeterminism, SwitchingARealEffectOnLeavesTheOtherDrawsAlone) {
  // The real-scan effects have their own stream: a clip only removes points, it moves none.
  SimConfig cfg = simPreset("paper");
  const SimulatedDataset a = simulate(cfg, 3);
  cfg.scanner.depth_clip_prob = 1;
  const SimulatedDataset b = simulate(cfg, 3);
  std::size_t removed = 0;
  for (std::size_t i = 0; i < a.profiles.size(); ++i)
    for (std::size_t k = 0; k < a.profiles[i]->size(); ++k) {
      const auto& p = (*a.profiles[i])[k];
      const auto& q = (*b.profiles[i])[k];
      if (!std::isfinite(q.x)) {
        removed += std::isfinite(p.x);
        continue;
      }
      EXPECT_EQ(p.x, q.x);
      EXPECT_EQ(p.z, q.z);
    }
  EXPECT_GT(removed, 0u);
}

// The head's systematic errors (linearity, bow) and clutter.

/// Per pixel of every profile: the reported (x, z) of `a` minus that of its twin `b` (same
/// seed, the effect off), where both are finite.
struct PixelShift {
  double x = 0, z = 0, dx = 0, dz = 0;
  std::size_t profile = 0;
};

std::vector<PixelShift> pixelShifts(const SimulatedDataset& a, const SimulatedDataset& b) {
  std::vector<PixelShift> out;
  for (std::size_t i = 0; i < a.profiles.size(); ++i)
    for (std::size_t k = 0; k < a.profiles[i]->size(); ++k) {
      const auto& p = (*a.profiles[i])[k];
      const auto& q = (*b.profiles[i])[k];
      if (!std::isfinite(p.x) || !std::isfinite(q.x)) continue;
      out.push_back({q.x, q.z, double(p.x) - q.x, double(p.z) - q.z, i});
    }
  return out;
}

/// The shifts binned on a grid of `cell` mm: per cell, (profile, dz) of each shift in it.
std::map<std::pair<long, long>, std::vector<PixelShift>> binned(const std::vector<PixelShift>& shifts, double cell) {
  std::map<std::pair<long, long>, std::vector<PixelShift>> bins;
  for (const PixelShift& s : shifts) bins[{std::lround(s.x / cell), std::lround(s.z / cell)}].push_back(s);
  return bins;
}

TEST(SimHeadErrors, LinearityMovesReportedZByAtMostItsFigureWithOneFieldPerHead) {
  const SimConfig quiet = quietConfig();
  SimConfig cfg = quiet;
  cfg.scanner.linearity_z = 0.05;
  const std::vector<PixelShift> a = pixelShifts(simulate(cfg, 5), simulate(quiet, 5));
  const std::vector<PixelShift> b = pixelShifts(simulate(cfg, 6), simulate(quiet, 6));
  ASSERT_GT(a.size(), 5000u);
  double largest = 0;
  for (const PixelShift& s : a) {
    EXPECT_EQ(s.dx, 0.0);  // linearity_x is 0
    EXPECT_LE(std::abs(s.dz), 0.05 + kFloatTol);
    largest = std::max(largest, std::abs(s.dz));
  }
  EXPECT_GT(largest, 0.2 * 0.05);  // the arcs see a good part of the field
  // One field per head: points of different profiles of one dataset that share a 0.05 mm
  // cell moved alike (the field's slope over a cell is a few um), while another dataset's
  // head moved them otherwise.
  const double cell = 0.05;
  const auto bins_a = binned(a, cell), bins_b = binned(b, cell);
  std::size_t shared = 0, other_head = 0;
  for (const auto& [key, v] : bins_a) {
    for (std::size_t j = 1; j < v.size(); ++j)
      if (v[j].profile != v[0].profile) {
        EXPECT_NEAR(v[j].dz, v[0].dz, 0.1 * 0.05) << v[0].x << " " << v[0].z;
        ++shared;
      }
    const auto it = bins_b.find(key);
    if (it != bins_b.end()) other_head += std::abs(it->second[0].dz - v[0].dz) > 0.1 * 0.05;
  }
  EXPECT_GT(shared, 10u);
  EXPECT_GT(other_head, 10u);
}

TEST(SimHeadErrors, LinearityOfXMovesOnlyX) {
  const SimConfig quiet = quietConfig();
  SimConfig cfg = quiet;
  cfg.scanner.linearity_x = 0.03;
  double largest = 0;
  for (const PixelShift& s : pixelShifts(simulate(cfg, 7), simulate(quiet, 7))) {
    EXPECT_EQ(s.dz, 0.0);
    EXPECT_LE(std::abs(s.dx), 0.03 + kFloatTol);
    largest = std::max(largest, std::abs(s.dx));
  }
  EXPECT_GT(largest, 0.2 * 0.03);
}

TEST(SimHeadErrors, BowPutsTheLitPointsOnTheSphereOffTheLaserPlane) {
  // Noise-free: each reported (x, z) is the (x, z) of a point of the sphere whose y (frame S)
  // is the bowed sheet's, y = bow z / z_ref (x / (z tan half-fan))^2; as the head assumes
  // y = 0, the points leave the plane section's circle.
  SimConfig cfg = quietConfig();
  cfg.scanner.bow = 0.2;
  const SimScanner& sc = cfg.scanner;
  const double tan_half = 0.5 * sc.fov_x / sc.reference_distance;
  const SimulatedDataset sim = simulate(cfg, 9);
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(sc);
  double off_circle = 0;
  std::size_t points = 0;
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    const SimTruth::Sample& t = sim.truth.samples[i];
    const Eigen::Vector3d c = T_SC * t.center_scanner;
    for (const auto& p : *sim.profiles[i]) {
      if (!std::isfinite(p.x)) continue;
      ++points;
      Eigen::Vector3d q = T_SC * Eigen::Vector3d(p.x, 0.0, p.z);
      const double u = q.x() / (q.z() * tan_half);
      q.y() = sc.bow * q.z() / sc.reference_distance * u * u;
      EXPECT_NEAR((q - c).norm(), sim.truth.sphere_radius_true, kFloatTol) << t.scan;
      const double in_plane = std::hypot(p.x - t.center_scanner.x(), p.z - t.center_scanner.z());
      off_circle = std::max(off_circle, std::abs(in_plane - t.section_radius));
    }
  }
  ASSERT_GT(points, 5000u);
  EXPECT_GT(off_circle, 1e-3);  // the bow matters at this size
}

TEST(SimClutter, ScatteredPointsAreOnlyAddedAndCountedFromTheArc) {
  // With probability 1 every profile has clutter, 1.5 x its arc's points; removing the
  // Clutter-labelled points leaves the clutter-free twin bit for bit (own random stream).
  const SimConfig quiet = quietConfig();
  SimConfig cfg = quiet;
  cfg.scanner.clutter_prob = 1;
  cfg.scanner.clutter_ratio_min = cfg.scanner.clutter_ratio_max = 1.5;
  const SimulatedDataset sim = simulate(cfg, 10), twin = simulate(quiet, 10);
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    SCOPED_TRACE(i);
    const auto& cloud = *sim.profiles[i];
    ASSERT_EQ(sim.labels[i].size(), cloud.size());
    std::size_t k_twin = 0, clutter = 0;
    for (std::size_t k = 0; k < cloud.size(); ++k) {
      if (sim.labels[i][k] == SimLabel::Clutter) {
        ++clutter;
        EXPECT_TRUE(std::isfinite(cloud[k].x));
        continue;
      }
      const auto& q = (*twin.profiles[i])[k_twin];
      EXPECT_EQ(sim.labels[i][k], twin.labels[i][k_twin]);
      ++k_twin;
      EXPECT_TRUE(std::isnan(cloud[k].x) == std::isnan(q.x) && (std::isnan(q.x) || cloud[k].x == q.x));
    }
    EXPECT_EQ(k_twin, twin.profiles[i]->size());
    std::size_t arc = 0;
    for (SimLabel l : twin.labels[i]) arc += l == SimLabel::Sphere;
    EXPECT_EQ(clutter, static_cast<std::size_t>(std::lround(1.5 * double(arc))));
    EXPECT_EQ(cloud.width, cloud.size());
    EXPECT_EQ(cloud.height, 1u);
  }
}

TEST(SimNoiseDeterminism, NewPresetsAreDeterministicPerSeed) {
  for (const std::string name : {"small-ball", "clutter", "robot-error", "paper-cell"}) {
    SCOPED_TRACE(name);
    const SimConfig cfg = simPreset(name);
    EXPECT_EQ(datasetHash(simulate(cfg, 31)), datasetHash(simulate(cfg, 31)));
    EXPECT_NE(datasetHash(simulate(cfg, 31)), datasetHash(simulate(cfg, 32)));
  }
}

void expectRejected(void (*set)(SimScanner&), const std::string& field) {
  SimConfig cfg = simPreset("paper");
  set(cfg.scanner);
  try {
    simulate(cfg, 1);
    ADD_FAILURE() << field << ": no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(SimNoiseValidation, BadValuesAreRejectedNamingTheField) {
  expectRejected([](SimScanner& s) { s.correlated_sigma = -0.01; }, "scanner.correlated_sigma");
  expectRejected([](SimScanner& s) { s.correlation_length = 0; }, "scanner.correlation_length");
  expectRejected([](SimScanner& s) { s.smooth_noise_sigma = NAN; }, "scanner.smooth_noise_sigma");
  expectRejected([](SimScanner& s) { s.smooth_noise_pixels = -1; }, "scanner.smooth_noise_pixels");
  expectRejected([](SimScanner& s) { s.noise_profile_spread = -0.1; }, "scanner.noise_profile_spread");
  expectRejected([](SimScanner& s) { s.undulation_wavelength = 0; }, "scanner.undulation_wavelength");
  expectRejected([](SimScanner& s) { s.end_ramp_prob = 1.5; }, "scanner.end_ramp_prob");
  expectRejected([](SimScanner& s) { s.end_ramp_height_p90 = 0.5 * s.end_ramp_height; }, "scanner.end_ramp_height_p90");
  expectRejected([](SimScanner& s) { s.end_ramp_deg_min = 30, s.end_ramp_deg_max = 10; }, "scanner.end_ramp_deg_min/max");
  expectRejected([](SimScanner& s) { s.end_bump_prob = -0.1; }, "scanner.end_bump_prob");
  expectRejected([](SimScanner& s) { s.depth_clip_deg_max = 120; }, "scanner.depth_clip_deg_min/max");
  expectRejected([](SimScanner& s) { s.fov_cut_prob = 2; }, "scanner.fov_cut_prob");
  expectRejected([](SimScanner& s) { s.linearity_z = -0.01; }, "scanner.linearity_z");
  expectRejected([](SimScanner& s) { s.linearity_x = NAN; }, "scanner.linearity_x");
  expectRejected([](SimScanner& s) { s.bow = INFINITY; }, "scanner.bow");
  expectRejected([](SimScanner& s) { s.clutter_prob = -1; }, "scanner.clutter_prob");
  expectRejected([](SimScanner& s) { s.clutter_ratio_min = 3, s.clutter_ratio_max = 2; }, "scanner.clutter_ratio_min/max");
  expectRejected([](SimScanner& s) { s.clutter_ratio_max = 1e6; }, "scanner.clutter_ratio_min/max");
  SimConfig cfg = simPreset("paper");
  cfg.offset_min_fraction = cfg.offset_max_fraction + 0.05;
  try {
    simulate(cfg, 1);
    ADD_FAILURE() << "offset_min_fraction: no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("offset_min_fraction"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spherecal
