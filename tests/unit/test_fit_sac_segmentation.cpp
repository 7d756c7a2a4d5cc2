// SPDX-License-Identifier: BSD-3-Clause
// SACSegmentationTukeyCircle: PCL's SACSegmentation::segment() running the Tukey circle model.
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/lmeds.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/mlesac.h>
#include <pcl/sample_consensus/msac.h>
#include <pcl/sample_consensus/prosac.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/rmsac.h>
#include <pcl/sample_consensus/rransac.h>

#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"
#include "support/error_of.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

template <typename PointT>
class TukeyCircleSegmentation : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(TukeyCircleSegmentation, PointTypes);

// Asymptotic efficiency of the biweight at c = 2 under Gaussian noise,
// (E psi')^2 / E psi^2 = 0.467: the refinement's variance is the prediction / 0.467.
constexpr double kBiweightEfficiency = 0.467;

/// Predicted std of (x_c, z_c, r) of a least-squares fit to the arc's clean points.
Eigen::Vector3d predictedStd(const Arc& arc, double noise) {
  return test::predictedCovariance(test::cleanPoints(arc), arc.truth, noise).diagonal().cwiseSqrt();
}

/// 5 x the predicted std of a Tukey fit to the arc's clean points, plus the float rounding
/// of points and answer (a few ulp of the coordinates).
Eigen::Vector3d refinedTolerance(const Arc& arc, double noise) {
  const double ulps = 4 * std::numeric_limits<float>::epsilon() *
                      (std::abs(arc.truth.x) + std::abs(arc.truth.z) + arc.truth.r);
  return (5 / std::sqrt(kBiweightEfficiency) * predictedStd(arc, noise)).array() + ulps;
}

double centreError(const pcl::ModelCoefficients& c, const Circle& truth) {
  return std::hypot(c.values[0] - truth.x, c.values[1] - truth.z);
}

double distanceToTruth(const Arc& arc, std::size_t i) {
  return std::abs((arc.points[i] - Eigen::Vector2d(arc.truth.x, arc.truth.z)).norm() - arc.truth.r);
}

/// The profile of ArcSpec's defaults with half of the cloud background and 5 % spikes.
ArcSpec halfBackground() {
  ArcSpec s;
  s.background_fraction = 0.5;
  s.spike_fraction = 0.05;
  s.shuffle = true;
  return s;
}

template <typename PointT>
void configure(SACSegmentationTukeyCircle<PointT>& seg, int method, double threshold) {
  seg.setMethodType(method);
  seg.setDistanceThreshold(threshold);
  seg.setRadiusLimits(1.0, 100.0);
  seg.setMaxIterations(2000);
}

/// Indices of the points within 1.3 r of the true centre, as a coarse range gate would give.
template <typename PointT>
pcl::IndicesPtr nearTheSphere(const pcl::PointCloud<PointT>& cloud, const ArcSpec& s) {
  pcl::IndicesPtr near(new pcl::Indices);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (std::hypot(cloud[i].x - s.cx, cloud[i].z - s.cz) < 1.3 * s.r)
      near->push_back(static_cast<pcl::index_t>(i));
  return near;
}

struct MethodCase {
  int method;
  const char* name;
  bool gated;  ///< LMedS breaks down at 50 % contamination: it gets the range-gated indices
};
const MethodCase kMethods[] = {
    {pcl::SAC_RANSAC, "RANSAC", false}, {pcl::SAC_MSAC, "MSAC", false},
    {pcl::SAC_LMEDS, "LMedS", true},    {pcl::SAC_PROSAC, "PROSAC", false},
    {pcl::SAC_MLESAC, "MLESAC", false},
};

template <typename SacT, typename PointT>
bool runs(const SACSegmentationTukeyCircle<PointT>& seg) {
  return dynamic_cast<const SacT*>(seg.getMethod().get()) != nullptr;
}

template <typename PointT>
bool isMethod(const SACSegmentationTukeyCircle<PointT>& seg, int method) {
  switch (method) {
    case pcl::SAC_RANSAC:
      return runs<pcl::RandomSampleConsensus<PointT>>(seg);
    case pcl::SAC_MSAC:
      return runs<pcl::MEstimatorSampleConsensus<PointT>>(seg);
    case pcl::SAC_LMEDS:
      return runs<pcl::LeastMedianSquares<PointT>>(seg);
    case pcl::SAC_PROSAC:
      return runs<pcl::ProgressiveSampleConsensus<PointT>>(seg);
    case pcl::SAC_RRANSAC:
      return runs<pcl::RandomizedRandomSampleConsensus<PointT>>(seg);
    case pcl::SAC_RMSAC:
      return runs<pcl::RandomizedMEstimatorSampleConsensus<PointT>>(seg);
    case pcl::SAC_MLESAC:
      return runs<pcl::MaximumLikelihoodSampleConsensus<PointT>>(seg);
  }
  return false;
}

TYPED_TEST(TukeyCircleSegmentation, HalfBackgroundProfileWithEverySacMethod) {
  const ArcSpec s = halfBackground();
  const double threshold = 3 * s.noise;
  for (int seed = 0; seed < 5; ++seed) {
    std::mt19937 rng(900 + seed);
    const Arc arc = makeArc(s, rng);
    const auto cloud = test::toCloud<TypeParam>(arc);
    const Eigen::Vector3d tol = refinedTolerance(arc, s.noise);
    const Eigen::Vector3d sd = predictedStd(arc, s.noise);
    std::vector<float> first;  // kMethods[0]'s circle
    for (const MethodCase& m : kMethods) {
      SCOPED_TRACE(testing::Message() << "seed " << seed << " " << m.name);
      SACSegmentationTukeyCircle<TypeParam> seg;
      configure(seg, m.method, threshold);
      seg.setInputCloud(cloud);
      if (m.gated) seg.setIndices(nearTheSphere(*cloud, s));
      pcl::PointIndices inliers;
      pcl::ModelCoefficients c;
      seg.segment(inliers, c);
      EXPECT_TRUE(isMethod(seg, m.method));
      ASSERT_EQ(c.values.size(), 3u);
      EXPECT_TRUE(seg.getDiagnostics().optimized) << seg.getDiagnostics().reason;
      EXPECT_NEAR(c.values[0], s.cx, tol[0]);
      EXPECT_NEAR(c.values[1], s.cz, tol[1]);
      EXPECT_NEAR(c.values[2], s.r, tol[2]);
      // The two refinement passes make the answer the method's no more: the methods differ
      // only by inliers at the threshold's edge (measured <= 0.11 sigma over 30 seeds; with
      // PCL's single pass PROSAC's sample model left 3.5-4.3 sigma rms).
      if (first.empty()) first = c.values;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.values[k], first[k], 0.5 * sd[k]) << "axis " << k;
      // Background lies >= r / 2 from the circle and spikes >= 0.2 mm: only a spike that
      // two hits cancelled could fall within the threshold.
      std::size_t clean_in = 0, clean = 0;
      for (const pcl::index_t i : inliers.indices) clean_in += arc.clean[i];
      for (const char k : arc.clean) clean += k;
      EXPECT_GE(clean_in, 0.99 * inliers.indices.size());
      // 3 sigma keeps 99.7 % of Gaussian points around the true circle.
      EXPECT_GE(clean_in, 0.98 * clean);
    }
  }
}

TYPED_TEST(TukeyCircleSegmentation, RefinementBeatsTheSampleModelOnAverage) {
  const ArcSpec s = halfBackground();
  const int seeds = 10;
  for (const int method : {pcl::SAC_RANSAC, pcl::SAC_MSAC, pcl::SAC_PROSAC}) {
    SCOPED_TRACE(testing::Message() << "method " << method);
    double sum_refined = 0, sum_sample = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      std::mt19937 rng(300 + seed);
      const Arc arc = makeArc(s, rng);
      const auto cloud = test::toCloud<TypeParam>(arc);
      for (const bool refine : {true, false}) {
        SACSegmentationTukeyCircle<TypeParam> seg;
        configure(seg, method, 3 * s.noise);
        seg.setOptimizeCoefficients(refine);
        seg.setInputCloud(cloud);
        pcl::PointIndices inliers;
        pcl::ModelCoefficients c;
        seg.segment(inliers, c);
        ASSERT_EQ(c.values.size(), 3u);
        EXPECT_EQ(seg.getDiagnostics().optimized, refine) << seg.getDiagnostics().reason;
        (refine ? sum_refined : sum_sample) += centreError(c, arc.truth);
      }
    }
    // The sample model is a circumcircle of 3 noisy points; the refinement averages over
    // its ~760 inliers: several times closer (measured: ~1/10 of the error).
    EXPECT_LT(sum_refined, 0.5 * sum_sample);
  }
}

TYPED_TEST(TukeyCircleSegmentation, InliersAreThePointsWithinTheThreshold) {
  const ArcSpec s = halfBackground();
  std::mt19937 rng(11);
  const Arc arc = makeArc(s, rng);
  const auto cloud = test::toCloud<TypeParam>(arc);
  for (const double threshold : {2 * s.noise, 3 * s.noise, 5 * s.noise}) {
    SCOPED_TRACE(testing::Message() << "threshold " << threshold);
    SACSegmentationTukeyCircle<TypeParam> seg;
    configure(seg, pcl::SAC_RANSAC, threshold);
    seg.setInputCloud(cloud);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients c;
    seg.segment(inliers, c);
    ASSERT_EQ(c.values.size(), 3u);
    // Exactly the points within the threshold of the returned (refined) circle.
    pcl::Indices within;
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      const TypeParam& p = (*cloud)[i];
      const double d = std::abs(std::hypot(double(p.x) - c.values[0], double(p.z) - c.values[1]) -
                                double(c.values[2]));
      if (d <= threshold) within.push_back(static_cast<pcl::index_t>(i));
    }
    EXPECT_EQ(inliers.indices, within);
    // No background point (all >= r / 2 from the circle) is an inlier.
    std::size_t background = 0, background_in = 0;
    for (std::size_t i = 0; i < arc.points.size(); ++i)
      background += distanceToTruth(arc, i) > s.r / 4;
    for (const pcl::index_t i : inliers.indices) background_in += distanceToTruth(arc, i) > s.r / 4;
    EXPECT_GT(background, 700u);
    EXPECT_EQ(background_in, 0u);
    // The clean points inside follow the Gaussian's mass within the threshold (2, 3, 5 sigma:
    // 95.4, 99.7, ~100 %), to 5 binomial standard deviations.
    std::size_t clean = 0, clean_in = 0;
    for (const char k : arc.clean) clean += k;
    for (const pcl::index_t i : inliers.indices) clean_in += arc.clean[i];
    const double mass = std::erf(threshold / s.noise / std::sqrt(2.0));
    EXPECT_NEAR(double(clean_in) / clean, mass, 5 * std::sqrt(mass * (1 - mass) / clean));
  }
}

TYPED_TEST(TukeyCircleSegmentation, RandomizedMethodsOnACleanProfile) {
  // RRANSAC and RMSAC pre-test a model on 10 % of the points (PCL's fixed default; segment()
  // cannot change it) and drop it unless all are inliers: with background that never
  // happens, so they are for profiles already cut to the sphere.
  ArcSpec s;
  s.shuffle = true;
  const double threshold = 5 * s.noise;  // 80 pre-test points all within: 5 sigma
  for (int seed = 0; seed < 3; ++seed) {
    std::mt19937 rng(40 + seed);
    const Arc arc = makeArc(s, rng);
    const auto cloud = test::toCloud<TypeParam>(arc);
    const Eigen::Vector3d tol = refinedTolerance(arc, s.noise);
    for (const int method : {pcl::SAC_RRANSAC, pcl::SAC_RMSAC}) {
      SCOPED_TRACE(testing::Message() << "seed " << seed << " method " << method);
      SACSegmentationTukeyCircle<TypeParam> seg;
      configure(seg, method, threshold);
      seg.setInputCloud(cloud);
      pcl::PointIndices inliers;
      pcl::ModelCoefficients c;
      seg.segment(inliers, c);
      EXPECT_TRUE(isMethod(seg, method));
      ASSERT_EQ(c.values.size(), 3u);
      EXPECT_NEAR(c.values[0], s.cx, tol[0]);
      EXPECT_NEAR(c.values[1], s.cz, tol[1]);
      EXPECT_NEAR(c.values[2], s.r, tol[2]);
      EXPECT_GE(inliers.indices.size(), 0.99 * arc.points.size());
    }
  }
}

/// Two arcs in one profile: A (the default sphere section) and B, smaller, with more points.
struct TwoArcs {
  Arc a, b;
  std::vector<Eigen::Vector2d> points;  ///< A's points, then B's
};

TwoArcs twoArcs(std::mt19937& rng) {
  ArcSpec sa;
  sa.n = 400;
  ArcSpec sb;
  sb.cx = -30, sb.cz = 140, sb.r = 5, sb.n = 800;
  TwoArcs t{makeArc(sa, rng), makeArc(sb, rng), {}};
  t.points = t.a.points;
  t.points.insert(t.points.end(), t.b.points.begin(), t.b.points.end());
  return t;
}

template <typename PointT>
pcl::ModelCoefficients segmentTwoArcs(SACSegmentationTukeyCircle<PointT>& seg, const TwoArcs& t,
                                      double rmin, double rmax, const pcl::IndicesPtr& indices,
                                      pcl::PointIndices& inliers) {
  Arc both;
  both.points = t.points;
  configure(seg, pcl::SAC_RANSAC, 3 * ArcSpec{}.noise);
  seg.setRadiusLimits(rmin, rmax);
  seg.setInputCloud(test::toCloud<PointT>(both));
  if (indices) seg.setIndices(indices);
  pcl::ModelCoefficients c;
  seg.segment(inliers, c);
  return c;
}

TYPED_TEST(TukeyCircleSegmentation, IndicesAndRadiusLimitsChooseTheCircle) {
  std::mt19937 rng(5);
  const TwoArcs t = twoArcs(rng);
  const auto n_a = static_cast<pcl::index_t>(t.a.points.size());
  const auto n = static_cast<pcl::index_t>(t.points.size());
  const auto found = [](const pcl::ModelCoefficients& c, const Arc& arc) {
    // Which circle, not how well: the centres are 36 mm apart, the radii 7 mm.
    const double near = 10 * ArcSpec{}.noise;
    return c.values.size() == 3 && centreError(c, arc.truth) < near &&
           std::abs(c.values[2] - arc.truth.r) < near;
  };
  using Seg = SACSegmentationTukeyCircle<TypeParam>;
  pcl::PointIndices inliers;
  // No constraint: B has more points.
  Seg plain;
  EXPECT_TRUE(found(segmentTwoArcs(plain, t, 1, 100, nullptr, inliers), t.b));
  for (const pcl::index_t i : inliers.indices) EXPECT_GE(i, n_a);
  // Radius limits exclude B.
  Seg limited;
  EXPECT_TRUE(found(segmentTwoArcs(limited, t, 10, 15, nullptr, inliers), t.a));
  for (const pcl::index_t i : inliers.indices) EXPECT_LT(i, n_a);
  // Indices hide B.
  pcl::IndicesPtr only_a(new pcl::Indices);
  for (pcl::index_t i = 0; i < n_a; ++i) only_a->push_back(i);
  Seg indexed;
  EXPECT_TRUE(found(segmentTwoArcs(indexed, t, 1, 100, only_a, inliers), t.a));
  EXPECT_GE(inliers.indices.size(), 0.98 * n_a);
  for (const pcl::index_t i : inliers.indices) EXPECT_LT(i, n_a);
  // Indices of B alone with limits that exclude it: a sample circle of a few close points
  // of B fits the limits; its refinement follows B to r = 5 and is not taken.
  pcl::IndicesPtr only_b(new pcl::Indices);
  for (pcl::index_t i = n_a; i < n; ++i) only_b->push_back(i);
  Seg excluded;
  const pcl::ModelCoefficients c = segmentTwoArcs(excluded, t, 10, 15, only_b, inliers);
  ASSERT_EQ(c.values.size(), 3u);
  EXPECT_GE(c.values[2], 10.0f);
  EXPECT_LE(c.values[2], 15.0f);
  EXPECT_FALSE(excluded.getDiagnostics().optimized);
  EXPECT_THAT(excluded.getDiagnostics().reason,
              ::testing::HasSubstr("outside the radius limits [10, 15]"));
  // Its inliers are the stretch of B that a circle of r >= 10 osculates: within 2 tau of B
  // (r = 5) for 2 sqrt(4 tau / (1/5 - 1/10)) = 2.2 mm of B's 13 mm (measured: 121 of 800).
  EXPECT_LT(inliers.indices.size(), 0.25 * t.b.points.size());
  for (const pcl::index_t i : inliers.indices) EXPECT_GE(i, n_a);
}

TYPED_TEST(TukeyCircleSegmentation, DegenerateInputGivesAnEmptyResult) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Arc line, same, nans;
  for (int i = 0; i < 50; ++i) {
    line.points.emplace_back(double(i), 100.0 + 2.0 * i);
    same.points.emplace_back(3.0, 110.0);
    nans.points.emplace_back(nan, double(i));
  }
  Arc none, one, two;
  one.points = {{1.0, 100.0}};
  two.points = {{1.0, 100.0}, {2.0, 101.0}};
  const std::vector<std::pair<const char*, Arc>> inputs{{"empty", none},      {"one point", one},
                                                        {"two points", two},  {"collinear", line},
                                                        {"coincident", same}, {"non-finite", nans}};
  const int methods[] = {pcl::SAC_RANSAC, pcl::SAC_LMEDS,  pcl::SAC_MSAC,  pcl::SAC_RRANSAC,
                         pcl::SAC_RMSAC,  pcl::SAC_MLESAC, pcl::SAC_PROSAC};
  for (const auto& [name, arc] : inputs) {
    for (const int method : methods) {
      SCOPED_TRACE(testing::Message() << name << ", method " << method);
      SACSegmentationTukeyCircle<TypeParam> seg;
      configure(seg, method, 3 * ArcSpec{}.noise);
      const auto cloud = test::toCloud<TypeParam>(arc);
      cloud->header.frame_id = "scanner";
      seg.setInputCloud(cloud);
      pcl::PointIndices inliers;
      inliers.indices.push_back(7);  // stale content must go
      pcl::ModelCoefficients c;
      c.values.push_back(1.0f);
      ASSERT_NO_THROW(seg.segment(inliers, c));
      EXPECT_TRUE(inliers.indices.empty());
      EXPECT_TRUE(c.values.empty());
      EXPECT_EQ(c.header.frame_id, "scanner");
      EXPECT_FALSE(seg.getDiagnostics().optimized);
    }
  }
}

// A scanner's cloud with its missing points NaN (is_dense false): MSAC found no circle at all
// (PCL scores a NaN distance as NaN), the other methods found it (an embedding review,
// 2026-12-25). Every method now finds the arc, its inliers are finite points of the input,
// and the caller's indices are as they were.
TYPED_TEST(TukeyCircleSegmentation, NaNPointsAreLeftOutForEveryMethod) {
  const ArcSpec s;
  std::mt19937 rng(31);
  const Arc arc = makeArc(s, rng);
  const auto cloud = test::toCloud<TypeParam>(arc);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < cloud->size(); i += 3) (*cloud)[i].x = (*cloud)[i].z = nan;
  cloud->is_dense = false;
  const Eigen::Vector3d tol = refinedTolerance(arc, s.noise);
  for (const int method : {pcl::SAC_RANSAC, pcl::SAC_MSAC, pcl::SAC_LMEDS, pcl::SAC_PROSAC, pcl::SAC_MLESAC}) {
    for (const bool with_indices : {false, true}) {
      SCOPED_TRACE(testing::Message() << "method " << method << (with_indices ? ", every point as indices" : ""));
      SACSegmentationTukeyCircle<TypeParam> seg;
      configure(seg, method, 3 * s.noise);
      seg.setInputCloud(cloud);
      pcl::IndicesPtr given;
      if (with_indices) {
        given.reset(new pcl::Indices(cloud->size()));
        for (std::size_t i = 0; i < cloud->size(); ++i) (*given)[i] = static_cast<pcl::index_t>(i);
        seg.setIndices(given);
      }
      pcl::PointIndices inliers;
      pcl::ModelCoefficients c;
      seg.segment(inliers, c);
      ASSERT_EQ(c.values.size(), 3u);
      EXPECT_NEAR(c.values[0], arc.truth.x, tol[0]);
      EXPECT_NEAR(c.values[1], arc.truth.z, tol[1]);
      EXPECT_NEAR(c.values[2], arc.truth.r, tol[2]);
      EXPECT_GT(inliers.indices.size(), cloud->size() / 2);
      for (const pcl::index_t i : inliers.indices) ASSERT_TRUE(std::isfinite((*cloud)[static_cast<std::size_t>(i)].x));
      if (with_indices) {
        EXPECT_EQ(seg.getIndices(), given);
      }
    }
  }
}

TYPED_TEST(TukeyCircleSegmentation, BadConfigurationThrowsNamingIt) {
  std::mt19937 rng(1);
  const auto cloud = test::toCloud<TypeParam>(makeArc(ArcSpec{}, rng));
  const auto expectThrow = [&](const char* what, const char* setter, auto&& change) {
    SCOPED_TRACE(what);
    SACSegmentationTukeyCircle<TypeParam> seg;
    configure(seg, pcl::SAC_RANSAC, 3 * ArcSpec{}.noise);
    seg.setInputCloud(cloud);
    change(seg);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients c;
    try {
      seg.segment(inliers, c);
      ADD_FAILURE() << "no exception";
    } catch (const InvalidOption& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(what));
      EXPECT_EQ(e.field(), setter);
      EXPECT_THAT(e.what(), ::testing::HasSubstr(setter));
    }
  };
  using Seg = SACSegmentationTukeyCircle<TypeParam>;
  expectThrow("no input cloud", "setInputCloud", [](Seg& s) { s.setInputCloud(nullptr); });
  expectThrow("model type 0", "setModelType", [](Seg& s) { s.setModelType(pcl::SACMODEL_PLANE); });
  expectThrow("method type 9", "setMethodType", [](Seg& s) { s.setMethodType(9); });
  expectThrow("distance threshold 0", "setDistanceThreshold", [](Seg& s) { s.setDistanceThreshold(0); });
  expectThrow("distance threshold nan", "setDistanceThreshold", [](Seg& s) { s.setDistanceThreshold(std::nan("")); });
  expectThrow("radius limits [5, 1]", "setRadiusLimits", [](Seg& s) { s.setRadiusLimits(5, 1); });
  expectThrow("probability 0,", "setProbability", [](Seg& s) { s.setProbability(0); });
  expectThrow("max iterations 0", "setMaxIterations", [](Seg& s) { s.setMaxIterations(0); });
  expectThrow("index 800 at position 1", "setIndices", [](Seg& s) {
    s.setIndices(pcl::IndicesPtr(new pcl::Indices{0, 800}));
  });
  // The model's own setters validate the model options.
  Seg seg;
  EXPECT_EQ(test::optionFieldOf([&] { seg.setAxes(1, 1); }), "setAxes");
  EXPECT_EQ(test::optionFieldOf([&] { seg.setAxes(0, 3); }), "setAxes");
  CircleFitOptions bad;
  bad.tuning = -1;
  EXPECT_EQ(test::optionFieldOf([&] { seg.setFitOptions(bad); }), "tuning");
  EXPECT_EQ(test::optionFieldOf([&] { seg.setRefinementPasses(3); }), "setRefinementPasses");
  EXPECT_EQ(seg.getFitOptions().tuning, CircleFitOptions{}.tuning);  // unchanged
  EXPECT_EQ(seg.getFirstAxis(), 0);
  EXPECT_EQ(seg.getSecondAxis(), 2);
  // SACMODEL_CIRCLE2D is what the model reports, and accepted.
  EXPECT_EQ(seg.getModelType(), pcl::SACMODEL_CIRCLE2D);
}

TYPED_TEST(TukeyCircleSegmentation, SettingsReachTheModelAndTheMethod) {
  // The arc in the XY plane at z = 5: only axes (0, 1) see a circle.
  ArcSpec s;
  std::mt19937 rng(8);
  const Arc arc = makeArc(s, rng);
  typename pcl::PointCloud<TypeParam>::Ptr cloud(new pcl::PointCloud<TypeParam>);
  for (const Eigen::Vector2d& p : arc.points) {
    TypeParam q;
    q.x = float(p.x()), q.y = float(p.y()), q.z = 5.0f;
    cloud->push_back(q);
  }
  SACSegmentationTukeyCircle<TypeParam> seg;
  configure(seg, pcl::SAC_MSAC, 3 * s.noise);
  seg.setRadiusLimits(2.0, 50.0);
  seg.setMaxIterations(321);
  seg.setProbability(0.95);
  CircleFitOptions options;
  options.weight = TukeyWeight::PaperCubic;
  options.tuning = 3.0;
  seg.setFitOptions(options);
  seg.setAxes(0, 1);
  seg.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients c;
  seg.segment(inliers, c);
  ASSERT_EQ(c.values.size(), 3u);
  const Eigen::Vector3d tol = refinedTolerance(arc, s.noise);
  EXPECT_NEAR(c.values[0], s.cx, tol[0]);
  EXPECT_NEAR(c.values[1], s.cz, tol[1]);
  EXPECT_NEAR(c.values[2], s.r, tol[2]);
  EXPECT_TRUE(seg.getDiagnostics().optimized);
  EXPECT_GT(seg.getDiagnostics().fit.iterations, 0);
  const auto model =
      std::dynamic_pointer_cast<SampleConsensusModelTukeyCircle<TypeParam>>(seg.getModel());
  ASSERT_TRUE(model);
  EXPECT_EQ(model->getFirstAxis(), 0);
  EXPECT_EQ(model->getSecondAxis(), 1);
  EXPECT_EQ(model->getFitOptions().weight, TukeyWeight::PaperCubic);
  EXPECT_EQ(model->getFitOptions().tuning, 3.0);
  double rmin = 0, rmax = 0;
  model->getRadiusLimits(rmin, rmax);
  EXPECT_EQ(rmin, 2.0);
  EXPECT_EQ(rmax, 50.0);
  EXPECT_EQ(seg.getMethod()->getMaxIterations(), 321);
  EXPECT_EQ(seg.getMethod()->getProbability(), 0.95);
  EXPECT_EQ(seg.getMethod()->getDistanceThreshold(), 3 * s.noise);
  EXPECT_TRUE(isMethod(seg, pcl::SAC_MSAC));
  // The default axes (0, 2) see a flat line at z = 5: no circle.
  SACSegmentationTukeyCircle<TypeParam> xz;
  configure(xz, pcl::SAC_MSAC, 3 * s.noise);
  xz.setInputCloud(cloud);
  xz.segment(inliers, c);
  EXPECT_TRUE(c.values.empty());
}

}  // namespace
}  // namespace spherecal
