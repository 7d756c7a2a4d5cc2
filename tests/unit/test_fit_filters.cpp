// SPDX-License-Identifier: BSD-3-Clause
// ArcTrim and RadiusBand: PCL FilterIndices semantics and the geometry of the cuts.
#include <cmath>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_types.h>

#include "spherecal/error.h"
#include "spherecal/filters/arc_trim.h"
#include "spherecal/filters/radius_band.h"
#include "support/error_of.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::ArcSpec;

template <typename PointT>
class FitFilters : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(FitFilters, PointTypes);

double angleFromApex(const Eigen::Vector2d& p, const ArcSpec& s) {
  const double apex = std::atan2(-s.cz, -s.cx);
  double t = std::atan2(p.y() - s.cz, p.x() - s.cx) - apex;
  while (t > M_PI) t -= 2 * M_PI;
  while (t <= -M_PI) t += 2 * M_PI;
  return t * 180 / M_PI;
}

TYPED_TEST(FitFilters, ArcTrimByAngleFromApexBothSignsOfZ) {
  for (double cz : {120.0, -90.0}) {
    SCOPED_TRACE(cz);
    ArcSpec s;
    s.cz = cz;
    s.noise = 0.002;
    s.n = 301;
    std::mt19937 rng(1);
    const test::Arc arc = test::makeArc(s, rng);
    auto cloud = test::toCloud<TypeParam>(arc);
    (*cloud)[7].x = std::nanf("");
    ArcTrim<TypeParam> trim(true);
    trim.setInputCloud(cloud);
    trim.setMaxAngleFromApex(60);
    trim.setApexBand(5);
    pcl::Indices kept;
    trim.filter(kept);
    std::size_t expected = 0;
    for (std::size_t i = 0; i < arc.points.size(); ++i) {
      const double t = std::abs(angleFromApex(arc.points[i], s));
      if (i != 7 && t <= 60 && t >= 5) ++expected;
    }
    // Points within rounding of the cut angles may fall either way: one per cut.
    EXPECT_NEAR(double(kept.size()), double(expected), 4.0);
    for (pcl::index_t i : kept) {
      const double t = std::abs(angleFromApex(arc.points[i], s));
      EXPECT_LE(t, 60.5);
      EXPECT_GE(t, 4.5);
    }
    EXPECT_EQ(kept.size() + trim.getRemovedIndices()->size(), cloud->size());
    // Negative mode: the complement, except the NaN, which is removed either way.
    trim.setNegative(true);
    pcl::Indices neg;
    trim.filter(neg);
    EXPECT_EQ(neg.size() + kept.size() + 1, cloud->size());
    EXPECT_EQ(std::count(neg.begin(), neg.end(), 7), 0);
    // Cloud output drops the same points.
    trim.setNegative(false);
    pcl::PointCloud<TypeParam> out;
    trim.filter(out);
    EXPECT_EQ(out.size(), kept.size());
  }
}

/// The noise-free 100 degree arc of 1,001 points the ArcFraction tests cut (seed 2).
ArcSpec fractionArcSpec() {
  ArcSpec s;
  s.noise = 0;
  s.half_angle_deg = 50;
  s.n = 1001;
  return s;
}
template <typename PointT>
auto fractionArc() {
  std::mt19937 rng(2);
  return test::toCloud<PointT>(test::makeArc(fractionArcSpec(), rng));
}

TYPED_TEST(FitFilters, ArcTrimByFractionUsesTheObservedArc) {
  const ArcSpec s = fractionArcSpec();
  auto cloud = fractionArc<TypeParam>();
  ArcTrim<TypeParam> trim;
  trim.setInputCloud(cloud);
  trim.setMode(ArcTrimMode::ArcFraction);
  trim.setEndFraction(0.2);
  pcl::Indices kept;
  trim.filter(kept);
  // Equal angular spacing: 60 % of the points remain.
  EXPECT_NEAR(double(kept.size()), 0.6 * s.n, 3.0);
  EXPECT_NEAR(trim.getCircle().r, s.r, 1e-4 * s.r);  // float storage
  EXPECT_EQ(test::optionFieldOf([&] { trim.setEndFraction(0.5); }), "setEndFraction");
  EXPECT_EQ(test::optionFieldOf([&] { trim.setMaxAngleFromApex(0); }), "setMaxAngleFromApex");
  EXPECT_EQ(test::optionFieldOf([&] { trim.setApexBand(-1); }), "setApexBand");
  EXPECT_EQ(test::optionFieldOf([&] { trim.setAxes(1, 1); }), "setAxes");
  EXPECT_EQ(test::optionFieldOf([&] { trim.setCircle(Circle{0, 0, 0}); }), "setCircle");
}

// Found by a review against PCL's filters: an arc across +-180 deg from the apex (the sensor
// beyond the centre) read as the whole circle and kept its ends; a cloud with no finite point
// reported no removed index (PassThrough reports all); an index outside the cloud was read.
TYPED_TEST(FitFilters, ArcTrimByFractionAcrossTheBackAllNaNAndBadIndices) {
  const ArcSpec s = fractionArcSpec();
  auto cloud = fractionArc<TypeParam>();
  ArcTrim<TypeParam> trim(true);
  trim.setInputCloud(cloud);
  trim.setMode(ArcTrimMode::ArcFraction);
  trim.setEndFraction(0.2);
  pcl::Indices front;
  trim.filter(front);
  // The sensor at the far side: the arc's middle is 180 deg from the apex.
  trim.setSensorOrigin(Eigen::Vector2d(2 * s.cx, 2 * s.cz));
  pcl::Indices back;
  trim.filter(back);
  EXPECT_NEAR(double(back.size()), 0.6 * s.n, 3.0);
  EXPECT_EQ(back, front);  // the same middle 60 % of the arc
  // Nothing finite: every point is removed, and removed indices say so.
  auto nan = pcl::make_shared<pcl::PointCloud<TypeParam>>(*cloud);
  for (auto& p : nan->points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  trim.setInputCloud(nan);
  pcl::Indices none;
  trim.filter(none);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(trim.getRemovedIndices()->size(), nan->size());
  // ... with a circle given too (it read the first of no angles), and kept organized: every
  // point set to the user's value, as PassThrough does
  ArcTrim<TypeParam> given(true);
  given.setCircle(trim.getCircle());
  given.setMode(ArcTrimMode::ArcFraction);
  given.setInputCloud(nan);
  given.filter(none);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(given.getRemovedIndices()->size(), nan->size());
  given.setKeepOrganized(true);
  given.setUserFilterValue(0.0f);
  pcl::PointCloud<TypeParam> organized;
  given.filter(organized);
  ASSERT_EQ(organized.size(), nan->size());
  for (const auto& p : organized.points) EXPECT_EQ(p.x, 0.0f);
  // End fraction 0 keeps the whole arc, both end points included, whatever the rounding
  std::mt19937 rng0(5);
  for (int k = 0; k < 200; ++k) {
    ArcSpec a;
    a.noise = 0.01;
    a.half_angle_deg = 20 + k % 60;
    a.n = 101;
    auto arc0 = test::toCloud<TypeParam>(test::makeArc(a, rng0));
    ArcTrim<TypeParam> whole;
    whole.setInputCloud(arc0);
    whole.setMode(ArcTrimMode::ArcFraction);
    whole.setEndFraction(0);
    pcl::Indices all;
    whole.filter(all);
    EXPECT_EQ(all.size(), arc0->size()) << k;
  }
  // An index outside the cloud is named, not read.
  trim.setInputCloud(cloud);
  trim.setIndices(pcl::make_shared<pcl::Indices>(pcl::Indices{0, 1, 2, 5000}));
  EXPECT_EQ(test::optionFieldOf([&] { trim.filter(none); }), "setIndices");
  RadiusBand<TypeParam> band;
  band.setInputCloud(cloud);
  band.setIndices(pcl::make_shared<pcl::Indices>(pcl::Indices{-1}));
  EXPECT_EQ(test::optionFieldOf([&] { band.filter(none); }), "setIndices");
}

TYPED_TEST(FitFilters, ArcTrimOfCollinearPointsNamesTheProblem) {
  typename pcl::PointCloud<TypeParam>::Ptr line(new pcl::PointCloud<TypeParam>);
  for (int i = 0; i < 10; ++i) {
    TypeParam p;
    p.x = i, p.y = 0, p.z = 2 * i;
    line->push_back(p);
  }
  ArcTrim<TypeParam> trim;
  trim.setInputCloud(line);
  pcl::Indices kept;
  try {
    trim.filter(kept);
    FAIL();
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("ArcTrim: cannot find the profile's circle"));
  }
}

// A NaN sensor origin removed every point with no error, and one at the circle's centre cut
// about +x (atan2(0, 0)), keeping 131 of a 400-point arc (an embedding review): refused.
TYPED_TEST(FitFilters, ArcTrimRefusesASensorOriginWithoutADirection) {
  ArcSpec s;
  s.n = 400;
  s.noise = 0.002;
  std::mt19937 rng(2);
  auto cloud = test::toCloud<TypeParam>(test::makeArc(s, rng));
  ArcTrim<TypeParam> trim;
  trim.setInputCloud(cloud);
  EXPECT_EQ(test::optionFieldOf([&] { trim.setSensorOrigin(Eigen::Vector2d(std::nan(""), 0)); }), "setSensorOrigin");
  EXPECT_EQ(test::invalidInputOf([&] { trim.setSensorOrigin(Eigen::Vector2d(std::nan(""), 0)); }),
            "ArcTrim::setSensorOrigin: (nan, 0) is not finite");
  trim.setCircle(Circle{s.cx, s.cz, s.r});
  trim.setMaxAngleFromApex(90);  // wider than the arc's +-75 degrees
  trim.setSensorOrigin(Eigen::Vector2d(s.cx, s.cz));
  pcl::Indices kept;
  try {
    trim.filter(kept);
    FAIL() << "no throw";
  } catch (const DegenerateData& e) {
    EXPECT_STREQ(e.what(), "ArcTrim: the sensor origin is the circle's centre: the apex direction is undefined");
  }
  trim.setSensorOrigin(Eigen::Vector2d(0, 0));  // the default: the arc's lit side
  trim.filter(kept);
  EXPECT_EQ(kept.size(), cloud->size());
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr stack(const std::vector<double>& radii, int n, double R) {
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>(n, radii.size()));
  std::mt19937 rng(3);
  for (std::size_t row = 0; row < radii.size(); ++row) {
    ArcSpec s;
    s.r = radii[row];
    s.n = n;
    s.noise = 0.005;
    s.half_angle_deg = 70;
    const test::Arc arc = test::makeArc(s, rng);
    for (int i = 0; i < n; ++i) {
      PointT& p = (*c)(i, row);
      p.x = arc.points[i].x(), p.y = 0, p.z = arc.points[i].y();
    }
  }
  (void)R;
  return c;
}

/// Radii fitted elsewhere (setSectionRadii): each row is judged by its given radius, not by
/// a circle of its own; a row without a radius (NaN, or past the list) is removed.
TYPED_TEST(FitFilters, RadiusBandJudgesByGivenSectionRadii) {
  const double R = 15;
  auto cloud = stack<TypeParam>({2.0, 6.0, 9.0, 12.0}, 50, R);
  RadiusBand<TypeParam> band(true);
  band.setInputCloud(cloud);
  band.setSphereRadius(R);
  // The given radii say the opposite of the rows' own circles for rows 0 and 1.
  band.setSectionRadii({9.0, 2.0, std::numeric_limits<double>::quiet_NaN()});
  pcl::Indices kept;
  band.filter(kept);
  ASSERT_EQ(band.getProfiles().size(), 4u);
  EXPECT_TRUE(band.getProfiles()[0].kept);
  EXPECT_FALSE(band.getProfiles()[1].kept);
  EXPECT_FALSE(band.getProfiles()[2].kept);  // NaN
  EXPECT_FALSE(band.getProfiles()[3].kept);  // no entry
  EXPECT_EQ(band.getProfiles()[0].radius, 9.0);
  EXPECT_EQ(kept.size(), 50u);
  EXPECT_EQ(band.getRemovedIndices()->size(), 150u);
}

TYPED_TEST(FitFilters, RadiusBandKeepsTheRowsInTheBand) {
  const double R = 15;
  const std::vector<double> radii{2.0, 6.0, 9.0, 12.0, 14.9};
  auto cloud = stack<TypeParam>(radii, 200, R);
  RadiusBand<TypeParam> band(true);
  band.setInputCloud(cloud);
  band.setSphereRadius(R);
  pcl::Indices kept;
  band.filter(kept);
  ASSERT_EQ(band.getProfiles().size(), radii.size());
  std::size_t expected = 0;
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const bool in = radii[i] >= kRadiusBandLow * R && radii[i] <= kRadiusBandHigh * R;
    EXPECT_EQ(band.getProfiles()[i].kept, in) << radii[i];
    EXPECT_NEAR(band.getProfiles()[i].radius, radii[i], 1e-2 * radii[i]);
    expected += in ? 200 : 0;
  }
  EXPECT_EQ(kept.size(), expected);
  EXPECT_EQ(band.getRemovedIndices()->size(), cloud->size() - expected);
  // Absolute band, and labels instead of rows.
  band.setBand(5.0, 10.0, false);
  std::vector<int> labels(cloud->size());
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = 10 + static_cast<int>(i / 200);
  band.setProfileLabels(labels);
  band.filter(kept);
  EXPECT_EQ(kept.size(), 400u);
  EXPECT_EQ(band.getProfiles()[1].profile, 11);
  band.setNegative(true);
  band.filter(kept);
  EXPECT_EQ(kept.size(), 600u);
  band.setProfileLabels({1, 2, 3});
  try {
    band.filter(kept);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("3 profile labels for 1000 points"));
  }
  EXPECT_EQ(test::optionFieldOf([&] { band.setBand(3, 2, true); }), "setBand");
  EXPECT_EQ(test::optionFieldOf([&] { band.setBand(0, std::numeric_limits<double>::infinity(), true); }), "setBand");
  EXPECT_EQ(test::optionFieldOf([&] { band.setSphereRadius(0); }), "setSphereRadius");
  EXPECT_EQ(test::optionFieldOf([&] { band.setSphereRadius(std::nan("")); }), "setSphereRadius");
}

}  // namespace
}  // namespace spherecal
