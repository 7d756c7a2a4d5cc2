// SPDX-License-Identifier: BSD-3-Clause
// fitProfile's one representation (ProfilePoints): the extraction, the arc cut on it, and
// ArcCut, the window ArcTrim and the cut stage share.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/arc_ends.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

void expectSameFit(const ProfileFitResult& a, const ProfileFitResult& b) {
  EXPECT_EQ(a.fit.circle.x, b.fit.circle.x);
  EXPECT_EQ(a.fit.circle.z, b.fit.circle.z);
  EXPECT_EQ(a.fit.circle.r, b.fit.circle.r);
  EXPECT_EQ(a.fit.weights, b.fit.weights);
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.used_points, b.used_points);
}

TEST(ProfilePoints, ExtractionKeepsPointsFiniteInXAndZWithTheirCloudIndices) {
  pcl::PointCloud<pcl::PointXYZI> cloud;
  const float nan = std::nanf("");
  cloud.push_back(pcl::PointXYZI(1.0f, 0.0f, 2.0f, 0.0f));
  cloud.push_back(pcl::PointXYZI(nan, 0.0f, 2.0f, 0.0f));
  cloud.push_back(pcl::PointXYZI(3.0f, nan, 4.0f, 0.0f));  // y is ignored (formats.md)
  cloud.push_back(pcl::PointXYZI(5.0f, 0.0f, INFINITY, 0.0f));
  cloud.push_back(pcl::PointXYZI(0.1f, 0.0f, -0.3f, 0.0f));
  const ProfilePoints p = extractProfilePoints(cloud);
  ASSERT_EQ(p.xz.size(), 3u);
  EXPECT_EQ(p.index, (pcl::Indices{0, 2, 4}));
  EXPECT_EQ(p.xz[1], Eigen::Vector2d(3.0, 4.0));
  EXPECT_EQ(p.xz[2], Eigen::Vector2d(double(0.1f), double(-0.3f)));  // the floats, widened exactly
}

// A profile whose points all coincide in the plane (the same point, or points that differ in
// y only) holds no arc: every method refuses it in those words, before a stage derives a
// threshold of 0 from its spread and noise.
TEST(ProfilePoints, CoincidentPointsAreRefusedAsNoArcByEveryMethod) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (int k = 0; k < 50; ++k) cloud.push_back(pcl::PointXYZ(1.5f, 0.01f * k, 100.0f));
  for (const ProfileFitMethod m : {ProfileFitMethod::Best, ProfileFitMethod::PaperTukey, ProfileFitMethod::LeastSquares}) {
    SCOPED_TRACE(static_cast<int>(m));
    try {
      fitProfile(cloud, ProfileFitOptions(m, 15));
      ADD_FAILURE() << "50 coincident points fitted";
    } catch (const DegenerateData& e) {
      EXPECT_STREQ(e.what(), "profile fit: all 50 points coincide at (x, z) = (1.5, 100) mm: no arc");
    }
  }
}

/// fitProfile and extractProfilePoints are defined in their header: a point type the library
/// is not compiled for (a colour scanner's PointXYZRGB) fits without PCL_NO_PRECOMPILE, as the
/// same points in PointXYZ do (it failed to link before: only PointXYZ and PointXYZI were
/// instantiated).
TEST(ProfilePoints, AnyPointTypeWithXAndZFitsAsPointXYZ) {
  ArcSpec s;
  std::mt19937 rng(23);
  const Arc arc = makeArc(s, rng);
  const auto xyz = test::toCloud<pcl::PointXYZ>(arc);
  const auto rgb = test::toCloud<pcl::PointXYZRGB>(arc);
  ProfileFitOptions o;
  o.sphere_radius = 15;
  expectSameFit(fitProfile(*xyz, o), fitProfile(*rgb, o));
  EXPECT_EQ(extractProfilePoints(*rgb).xz, extractProfilePoints(*xyz).xz);
}

/// A point whose y is not finite is a point of the profile (y is ignored, formats.md): the arc
/// cut keeps it like any other, as the fits before and after the cut do: ArcTrim must not drop
/// it as not finite while the stages keep it.
TEST(ProfilePoints, ArcCutKeepsPointsWhoseYIsNotFinite) {
  ArcSpec s;
  std::mt19937 rng(17);
  const Arc arc = makeArc(s, rng);
  auto clean = test::toCloud<pcl::PointXYZ>(arc);
  auto holed = test::toCloud<pcl::PointXYZ>(arc);
  for (std::size_t i = 0; i < holed->size(); i += 7) (*holed)[i].y = std::nanf("");
  ProfileFitOptions o;
  o.sphere_radius = 15;
  o.arc_trim = ArcTrimOptions{40.0, 0.0};
  expectSameFit(fitProfile(*clean, o), fitProfile(*holed, o));
}

TEST(ArcCut, AnglesFromTheApexTowardsTheSensor) {
  const Circle c{1.0, 2.0, 5.0};
  const ArcCut cut = arcCutAboutApex(c, Eigen::Vector2d(1.0, -10.0), 30.0, 5.0);  // apex: -z
  EXPECT_DOUBLE_EQ(cut.apex, -M_PI / 2);
  EXPECT_NEAR(cut.angle(1.0, -3.0), 0.0, 1e-15);
  EXPECT_FALSE(cut.keeps(1.0, -3.0));                  // in the apex band
  const double a = 20 * M_PI / 180, b = 40 * M_PI / 180;
  EXPECT_TRUE(cut.keeps(1.0 + 5 * std::sin(a), 2.0 - 5 * std::cos(a)));
  EXPECT_FALSE(cut.keeps(1.0 + 5 * std::sin(b), 2.0 - 5 * std::cos(b)));  // beyond 30 deg
  EXPECT_FALSE(cut.keeps(1.0, 7.0));                   // the far side
  EXPECT_DOUBLE_EQ(wrapAngle(3 * M_PI), M_PI);
  EXPECT_DOUBLE_EQ(wrapAngle(-M_PI), M_PI);
}

}  // namespace
}  // namespace spherecal
