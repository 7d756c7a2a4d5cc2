// SPDX-License-Identifier: BSD-3-Clause
// fitProfile's opt-in angular cut (ProfileFitOptions::arc_trim -> ArcTrim): what it keeps,
// the accuracy on what is left, and its option errors.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

/// Angle (degrees) of cloud point i from the apex of the true circle (towards the origin).
double degFromApex(const Arc& arc, std::size_t i) {
  const Eigen::Vector2d& p = arc.points[i];
  const double a = std::atan2(p.y() - arc.truth.z, p.x() - arc.truth.x) - arc.apex_angle;
  return std::abs(std::remainder(a, 2 * M_PI)) * 180 / M_PI;
}

TEST(FitProfileArcTrim, KeepsTheWindowAndDropsTheApexBand) {
  ArcSpec s;  // lit arc: apex +- 75 deg
  s.apex_band_deg = 3;  // specular spikes within 3 deg of the apex
  ProfileFitOptions o;
  o.sphere_radius = 15;
  o.arc_trim = ArcTrimOptions{40.0, 4.0};
  double e2 = 0, lo = 1, hi = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(300 + seed);
    const Arc arc = makeArc(s, rng);
    const ProfileFitResult r = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    ASSERT_GT(r.kept.size(), 0u);
    // The window is placed about the circle found before the cut (not the truth): allow
    // the angle that circle's error subtends (sub-degree here).
    for (const pcl::index_t i : r.kept) {
      const double d = degFromApex(arc, static_cast<std::size_t>(i));
      EXPECT_LE(d, 40.5);
      EXPECT_GE(d, 3.5);
    }
    // Points evenly spaced in angle over +-75 deg: the window (4..40 deg either side) holds
    // 48 %; its edges move with the pre-cut circle's angular error (< 0.5 deg, < 0.7 % of the
    // arc per edge). Measured: 0.480 on every seed.
    const double kept = double(r.kept.size()) / double(arc.points.size());
    lo = std::min(lo, kept), hi = std::max(hi, kept);
    EXPECT_NEAR(kept, 36.0 / 75.0, 0.03);
    e2 += std::pow(r.fit.circle.x - s.cx, 2) + std::pow(r.fit.circle.z - s.cz, 2);
  }
  // Centre error within noise: 0.01 mm noise on ~380 points of two 36-degree windows; the
  // short arc leaves the centre ~15x worse determined than sigma / sqrt(n). Measured rms
  // 0.0075 mm over the 20 seeds; the bound (0.02) fails a cut placed about a wrong circle or
  // a refit that diverges, which move the centre by tenths of a millimetre.
  std::printf("arc trim 4..40 deg: kept fraction %.3f..%.3f, centre rms error %.4f mm\n", lo, hi,
              std::sqrt(e2 / seeds));
  EXPECT_LT(std::sqrt(e2 / seeds), 0.02);
}

TEST(FitProfileArcTrim, UnsetCutsNothing) {
  std::mt19937 rng(5);
  const Arc arc = makeArc(ArcSpec{}, rng);
  ProfileFitOptions o;
  o.sphere_radius = 15;
  const ProfileFitResult plain = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
  o.arc_trim = ArcTrimOptions{180.0, 0.0};  // a window holding every point: no cut
  const ProfileFitResult wide = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
  EXPECT_EQ(plain.kept, wide.kept);
  EXPECT_EQ(plain.fit.circle.x, wide.fit.circle.x);
  EXPECT_EQ(plain.fit.circle.r, wide.fit.circle.r);
}

// A frame whose origin lies behind the arc (z growing towards the sensor, as in the labelled
// real set of bench/README.md, "Real data"): the same arc moved by -2 c, so the lit side faces away from (0, 0).
// By default the cut keeps the unlit side and refuses the profile, saying why; with the
// sensor's position given it keeps what the unmoved arc keeps.
TEST(FitProfileArcTrim, SensorOriginPlacesTheApex) {
  std::mt19937 rng(7);
  ArcSpec s;
  const Arc arc = makeArc(s, rng);
  const Eigen::Vector2d shift(-2 * s.cx, -2 * s.cz);
  Arc moved = arc;
  for (Eigen::Vector2d& p : moved.points) p += shift;
  ProfileFitOptions o;
  o.sphere_radius = 15;
  o.arc_trim = ArcTrimOptions{40.0, 0.0};
  const ProfileFitResult ref = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
  try {
    fitProfile(*test::toCloud<pcl::PointXYZI>(moved), o);
    ADD_FAILURE() << "the unlit side was accepted";
  } catch (const DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("sensor_origin"), std::string::npos) << e.what();
  }
  o.arc_trim->sensor_origin = shift;
  const ProfileFitResult r = fitProfile(*test::toCloud<pcl::PointXYZI>(moved), o);
  // The moved cloud rounds to float differently: a point at either window edge may flip.
  EXPECT_NEAR(static_cast<double>(r.kept.size()), static_cast<double>(ref.kept.size()), 2.0);
  EXPECT_NEAR(r.fit.circle.x - shift.x(), ref.fit.circle.x, 1e-3);
  EXPECT_NEAR(r.fit.circle.z - shift.y(), ref.fit.circle.z, 1e-3);
  EXPECT_NEAR(r.fit.circle.r, ref.fit.circle.r, 1e-3);
}

TEST(FitProfileArcTrim, BadOptionsAndTooNarrowWindowsAreRefused) {
  std::mt19937 rng(6);
  ArcSpec s;
  s.n = 100;
  const auto cloud = test::toCloud<pcl::PointXYZI>(makeArc(s, rng));
  const auto fieldOf = [&](const ProfileFitOptions& o) -> std::string {
    try {
      fitProfile(*cloud, o);
    } catch (const InvalidOption& e) {
      return e.field();
    }
    return "(accepted)";
  };
  ProfileFitOptions o;
  o.sphere_radius = 15;
  o.arc_trim = ArcTrimOptions{0.0, 0.0};
  EXPECT_EQ(fieldOf(o), "arc_trim");
  o.arc_trim = ArcTrimOptions{30.0, 30.0};  // the band would drop the whole window
  EXPECT_EQ(fieldOf(o), "arc_trim");
  o.arc_trim = ArcTrimOptions{30.0, 0.0, Eigen::Vector2d(NAN, 0.0)};
  EXPECT_EQ(fieldOf(o), "arc_trim");
  o.arc_trim = ArcTrimOptions{30.0, -1.0};
  EXPECT_EQ(fieldOf(o), "arc_trim");
  o.arc_trim = ArcTrimOptions{30.0, 0.0};
  o.method = ProfileFitMethod::PaperTukey;  // the paper's fits trim nothing
  EXPECT_EQ(fieldOf(o), "arc_trim");
  o.method = ProfileFitMethod::Best;
  EXPECT_EQ(fieldOf(o), "(accepted)");
  // 100 points over 150 degrees: a 3-degree window keeps ~4, too few to fit.
  o.arc_trim = ArcTrimOptions{3.0, 0.0};
  try {
    fitProfile(*cloud, o);
    ADD_FAILURE() << "a 6-degree window of 100 points was fitted";
  } catch (const DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("arc_trim"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spherecal
