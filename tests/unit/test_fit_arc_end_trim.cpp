// SPDX-License-Identifier: BSD-3-Clause
// ArcEndTrim (best's arc-end tests as a pcl::FilterIndices), the indices fitProfile returns,
// and fitProfile composed by hand from the public pieces as an embedder would.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/filters/arc_end_trim.h"
#include "spherecal/geometry/arc_ends.h"
#include "support/error_of.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

Arc rampArc(unsigned seed) {
  ArcSpec s;
  s.ramp_deg = 25;
  s.ramp_amplitude = 0.08;
  std::mt19937 rng(seed);
  return makeArc(s, rng);
}

/// Best's decision fit, spelled out as an embedder would (docs/methods-fit.md).
CircleFitOptions decisionOptions() {
  CircleFitOptions o;
  o.start = AlgebraicFit::Hyper;
  o.robust = true;
  o.weight = TukeyWeight::Biweight;
  o.tuning = 4.0;
  o.geometric = true;
  o.tolerance = 1e-9;
  return o;
}

std::vector<Eigen::Vector2d> planeOf(const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& idx) {
  std::vector<Eigen::Vector2d> p;
  for (pcl::index_t i : idx) p.emplace_back(cloud[i].x, cloud[i].z);
  return p;
}

pcl::Indices allOf(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  pcl::Indices idx(cloud.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<pcl::index_t>(i);
  return idx;
}

TEST(ArcEndTrim, RampIsCutAtOneEndAndNegativeModeGivesTheRest) {
  const Arc arc = rampArc(3);
  const auto cloud = test::toCloud<pcl::PointXYZ>(arc);
  const pcl::Indices all = allOf(*cloud);
  const CircleFit fit = fitCircle(planeOf(*cloud, all), decisionOptions());
  ArcEndTrim<pcl::PointXYZ> trim(true);
  trim.setInputCloud(cloud);
  trim.setTest(ArcEndTest::Ramp);
  trim.setFit(fit);
  pcl::Indices kept;
  trim.filter(kept);
  ASSERT_TRUE(trim.getFired());
  ASSERT_LT(kept.size(), all.size());
  EXPECT_GT(kept.size(), all.size() / 2);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  // The ramp is at the larger-angle end, the last points of the arc: they are the ones cut.
  EXPECT_EQ(kept.front(), 0);
  EXPECT_LT(kept.back(), static_cast<pcl::index_t>(all.size()) - 1);
  const pcl::Indices removed = *trim.getRemovedIndices();
  EXPECT_EQ(kept.size() + removed.size(), all.size());
  trim.setNegative(true);
  pcl::Indices rest;
  trim.filter(rest);
  EXPECT_EQ(rest, removed);
}

TEST(ArcEndTrim, CleanArcKeepsEveryPointAndDoesNotFire) {
  ArcSpec s;
  std::mt19937 rng(5);
  const auto cloud = test::toCloud<pcl::PointXYZ>(makeArc(s, rng));
  const pcl::Indices all = allOf(*cloud);
  const CircleFit fit = fitCircle(planeOf(*cloud, all), decisionOptions());
  for (const ArcEndTest t : {ArcEndTest::Ramp, ArcEndTest::Drift}) {
    ArcEndTrim<pcl::PointXYZ> trim;
    trim.setInputCloud(cloud);
    trim.setTest(t);
    trim.setFit(fit);
    pcl::Indices kept;
    trim.filter(kept);
    EXPECT_FALSE(trim.getFired());
    EXPECT_EQ(kept, all);
  }
}

// driftsAtEnds is trimDriftingEnds' decision without the positions: the same answer on clean,
// ramped, clipped, shuffled and short arcs (short ones: the "too few inliers" branch at
// margin < 1), at both margins fitProfile uses and without the correlation widening.
TEST(ArcEndTrim, DriftsAtEndsIsTrimDriftingEndsNotEmpty) {
  int fired = 0, calm = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE(seed);
    ArcSpec s;
    s.n = seed % 4 == 0 ? 70 : 400;
    s.ramp_deg = seed % 3 == 0 ? 0 : 25;
    s.ramp_amplitude = seed % 2 == 0 ? 0.08 : 0.03;
    s.clip_deg = seed % 5 == 0 ? 10 : 0;
    s.shuffle = seed % 6 == 0;
    std::mt19937 rng(seed);
    const Arc arc = makeArc(s, rng);
    const CircleFit fit = fitCircle(arc.points, decisionOptions());
    for (const double margin : {0.5, 0.8, 1.0})
      for (const bool correlated : {true, false}) {
        const bool drifts = driftsAtEnds(arc.points, fit, margin, correlated);
        EXPECT_EQ(drifts, !trimDriftingEnds(arc.points, fit, margin, correlated).empty());
        (drifts ? fired : calm) += 1;
      }
  }
  EXPECT_GT(fired, 0);  // both answers occur
  EXPECT_GT(calm, 0);
}

TEST(ArcEndTrim, BadConfigurationAndInputAreRefused) {
  ArcEndTrim<pcl::PointXYZ> trim;
  for (const double margin : {0.0, 1.5, std::numeric_limits<double>::quiet_NaN()})
    EXPECT_EQ(test::optionFieldOf([&] { trim.setMargin(margin); }), "setMargin") << margin;
  EXPECT_EQ(test::optionFieldOf([&] { trim.setAxes(0, 0); }), "setAxes");
  EXPECT_EQ(test::optionFieldOf([&] { trim.setMargin(0.5); }), "(accepted)");
  const Arc arc = rampArc(4);
  auto cloud = test::toCloud<pcl::PointXYZ>(arc);
  const CircleFit fit = fitCircle(planeOf(*cloud, allOf(*cloud)), decisionOptions());
  trim.setInputCloud(cloud);
  trim.setFit(fit);
  auto fewer = pcl::make_shared<pcl::Indices>(allOf(*cloud));
  fewer->pop_back();
  trim.setIndices(fewer);  // the fit's weights no longer match the points
  pcl::Indices kept;
  EXPECT_THROW(trim.filter(kept), InvalidInput);
  (*cloud)[7].x = std::numeric_limits<float>::quiet_NaN();
  trim.setIndices(pcl::make_shared<pcl::Indices>(allOf(*cloud)));
  EXPECT_THROW(trim.filter(kept), InvalidInput);
}

TEST(FitProfileIndices, KeptAndInliersIndexTheInputCloudAndSkipNaN) {
  ArcSpec s;
  s.ramp_deg = 25;
  s.ramp_amplitude = 0.08;
  s.background_fraction = 0.3;
  std::mt19937 rng(11);
  Arc arc = makeArc(s, rng);
  auto cloud = test::toCloud<pcl::PointXYZI>(arc);
  for (std::size_t i = 0; i < cloud->size(); i += 37) (*cloud)[i].z = std::numeric_limits<float>::quiet_NaN();
  ProfileFitOptions o;
  o.sphere_radius = 15;
  const ProfileFitResult r = fitProfile(*cloud, o);
  ASSERT_EQ(r.kept.size(), r.used_points);
  ASSERT_EQ(r.fit.weights.size(), r.kept.size());
  EXPECT_EQ(r.inliers.size(), r.fit.inliers);
  EXPECT_TRUE(std::is_sorted(r.kept.begin(), r.kept.end()));
  EXPECT_TRUE(std::includes(r.kept.begin(), r.kept.end(), r.inliers.begin(), r.inliers.end()));
  for (pcl::index_t i : r.kept) {
    ASSERT_GE(i, 0);
    ASSERT_LT(static_cast<std::size_t>(i), cloud->size());
    EXPECT_TRUE(std::isfinite((*cloud)[i].z));
  }
  // The background plate (the points after the arc's n) lies beyond the sphere: none is kept.
  EXPECT_EQ(std::count_if(r.kept.begin(), r.kept.end(), [&](pcl::index_t i) { return i >= s.n; }), 0);
  // The same points as pcl::PointXYZ give the same fit (the template reads x and z only).
  auto xyz = test::toCloud<pcl::PointXYZ>(arc);
  for (std::size_t i = 0; i < xyz->size(); i += 37) (*xyz)[i].z = std::numeric_limits<float>::quiet_NaN();
  const ProfileFitResult rx = fitProfile(*xyz, o);
  EXPECT_EQ(rx.kept, r.kept);
  EXPECT_EQ(rx.fit.circle.x, r.fit.circle.x);
  EXPECT_EQ(rx.fit.circle.r, r.fit.circle.r);
}

TEST(FitProfileIndices, PaperMethodsKeepEveryFinitePoint) {
  ArcSpec s;
  std::mt19937 rng(2);
  auto cloud = test::toCloud<pcl::PointXYZI>(makeArc(s, rng));
  (*cloud)[10].x = std::numeric_limits<float>::quiet_NaN();
  for (const ProfileFitMethod m : {ProfileFitMethod::LeastSquares, ProfileFitMethod::PaperTukey}) {
    ProfileFitOptions o;
    o.method = m;
    o.sphere_radius = 15;
    const ProfileFitResult r = fitProfile(*cloud, o);
    ASSERT_EQ(r.kept.size(), cloud->size() - 1);
    EXPECT_EQ(std::count(r.kept.begin(), r.kept.end(), 10), 0);
    EXPECT_EQ(r.inliers.size(), r.fit.inliers);
  }
}

/// The composition fitProfile documents, run by hand on a profile with an end ramp: the
/// decision fit, ArcEndTrim ramp passes (one end each, a cut keeping >= 2/3), drift passes
/// (floor: half), no final wider fit: the same circle, bit for bit, and the same indices.
TEST(EmbedderPipeline, HandComposedFiltersGiveFitProfilesCircle) {
  for (unsigned seed : {3u, 8u, 21u}) {
    const Arc arc = rampArc(seed);
    const auto cloud = test::toCloud<pcl::PointXYZ>(arc);
    ProfileFitOptions opt;
    opt.sphere_radius = 15;
    opt.final_tuning = 0;
    const ProfileFitResult lib = fitProfile(*cloud, opt);

    pcl::Indices used = allOf(*cloud);
    CircleFit fit = fitCircle(planeOf(*cloud, used), decisionOptions());
    int ramp_cuts = 0;
    const auto run = [&](ArcEndTest test, std::size_t floor, int passes) {
      for (int pass = 0; pass < passes; ++pass) {
        ArcEndTrim<pcl::PointXYZ> trim;
        trim.setInputCloud(cloud);
        trim.setIndices(pcl::make_shared<pcl::Indices>(used));
        trim.setTest(test);
        trim.setFit(fit);
        pcl::Indices kept;
        trim.filter(kept);
        if (!trim.getFired() || kept.size() < std::max<std::size_t>(10, floor)) break;
        used = kept;
        fit = fitCircle(planeOf(*cloud, used), fit.circle, decisionOptions());
        ramp_cuts += test == ArcEndTest::Ramp;
      }
    };
    run(ArcEndTest::Ramp, (2 * used.size() + 2) / 3, 4);
    run(ArcEndTest::Drift, (used.size() + 1) / 2, 6);
    EXPECT_GE(ramp_cuts, 1) << "seed " << seed << ": the ramp step must be exercised";
    EXPECT_EQ(used, lib.kept) << "seed " << seed;
    EXPECT_EQ(fit.circle.x, lib.fit.circle.x) << "seed " << seed;
    EXPECT_EQ(fit.circle.z, lib.fit.circle.z) << "seed " << seed;
    EXPECT_EQ(fit.circle.r, lib.fit.circle.r) << "seed " << seed;
  }
}

/// fitProfile's shortcut for most profiles, composed by hand: the decision fit at the coarse
/// tolerance 1e-6, then ArcEndTrim's drift test at margin 0.75 (methods-fit.md); when it
/// trims nothing that fit is the answer, bit for bit, with every point kept. fitProfile runs
/// the filter's test on the points it holds (no second gather): this pins the two together.
TEST(EmbedderPipeline, HandComposedShortcutGivesFitProfilesCircle) {
  int shortcut = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    const Arc arc = makeArc(ArcSpec{}, rng);
    const auto cloud = test::toCloud<pcl::PointXYZ>(arc);
    ProfileFitOptions opt;
    opt.sphere_radius = 15;
    opt.final_tuning = 0;
    const ProfileFitResult lib = fitProfile(*cloud, opt);

    const pcl::Indices all = allOf(*cloud);
    CircleFitOptions coarse = decisionOptions();
    coarse.tolerance = 1e-6;
    const CircleFit quick = fitCircle(planeOf(*cloud, all), coarse);
    ArcEndTrim<pcl::PointXYZ> trim;
    trim.setInputCloud(cloud);
    trim.setIndices(pcl::make_shared<pcl::Indices>(all));
    trim.setTest(ArcEndTest::Drift);
    trim.setFit(quick);
    trim.setMargin(0.75);
    pcl::Indices kept;
    trim.filter(kept);
    if (trim.getFired()) continue;  // then fitProfile decides at 1e-9 (the test above)
    ++shortcut;
    EXPECT_EQ(kept, all) << "seed " << seed;
    EXPECT_EQ(lib.kept, all) << "seed " << seed;
    EXPECT_EQ(lib.fit.circle.x, quick.circle.x) << "seed " << seed;
    EXPECT_EQ(lib.fit.circle.z, quick.circle.z) << "seed " << seed;
    EXPECT_EQ(lib.fit.circle.r, quick.circle.r) << "seed " << seed;
  }
  EXPECT_GE(shortcut, 6) << "clean arcs must mostly take the shortcut";
}

}  // namespace
}  // namespace spherecal
