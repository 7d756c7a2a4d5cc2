// SPDX-License-Identifier: BSD-3-Clause
// SampleConsensusModelTukeyCircle on its own and inside PCL's estimators.
#include <cmath>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/lmeds.h>
#include <pcl/sample_consensus/msac.h>
#include <pcl/sample_consensus/prosac.h>
#include <pcl/sample_consensus/ransac.h>

#include "spherecal/sample_consensus/sac_model_tukey_circle.h"
#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"
#include "support/arc_synth.h"
#include "support/error_of.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

template <typename PointT>
class TukeyCircleModel : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(TukeyCircleModel, PointTypes);

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr cloudOf(std::initializer_list<Eigen::Vector3f> pts) {
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  for (const Eigen::Vector3f& p : pts) {
    PointT q;
    q.x = p.x(), q.y = p.y(), q.z = p.z();
    c->push_back(q);
  }
  return c;
}

/// Exposes the protected sample check for the test.
template <typename PointT>
struct Probe : SampleConsensusModelTukeyCircle<PointT> {
  using SampleConsensusModelTukeyCircle<PointT>::SampleConsensusModelTukeyCircle;
  using SampleConsensusModelTukeyCircle<PointT>::isSampleGood;
};

TYPED_TEST(TukeyCircleModel, ThreePointsGiveTheirCircumcircle) {
  const float n = std::nanf("");
  auto cloud = cloudOf<TypeParam>({{1, 0, 10}, {-1, 0, 10}, {0, 0, 11},   // equal z pair
                                   {0, 0, 0}, {1, 0, 0}, {2, 0, 0},       // collinear
                                   {5, 0, 5}, {5, 0, 5}, {6, 0, 6},       // coincident
                                   {n, 0, 1}, {3, 0, 3}});
  Probe<TypeParam> model(cloud);
  Eigen::VectorXf c;
  ASSERT_TRUE(model.isSampleGood({0, 1, 2}));
  ASSERT_TRUE(model.computeModelCoefficients({0, 1, 2}, c));
  ASSERT_EQ(c.size(), 3);
  EXPECT_NEAR(c[0], 0.0f, 1e-6f);
  EXPECT_NEAR(c[1], 10.0f, 1e-6f);
  EXPECT_NEAR(c[2], 1.0f, 1e-6f);
  // Equal-x pair too (PCL's Circle2D divides by such differences).
  ASSERT_TRUE(model.computeModelCoefficients({0, 2, 1}, c));
  EXPECT_TRUE(c.allFinite());
  for (const pcl::Indices& bad : {pcl::Indices{3, 4, 5}, pcl::Indices{6, 7, 8},
                                  pcl::Indices{9, 10, 0}, pcl::Indices{0, 0, 1}}) {
    EXPECT_FALSE(model.isSampleGood(bad));
    EXPECT_FALSE(model.computeModelCoefficients(bad, c));
  }
  EXPECT_EQ(model.getModelType(), pcl::SACMODEL_CIRCLE2D);
  EXPECT_EQ(model.getClassName(), "SampleConsensusModelTukeyCircle");
  EXPECT_EQ(test::optionFieldOf([&] { model.setAxes(0, 0); }), "setAxes");
  EXPECT_EQ(test::optionFieldOf([&] { model.setAxes(0, 3); }), "setAxes");
  const auto fitField = [&](auto change) {
    CircleFitOptions o;
    change(o);
    return test::optionFieldOf([&] { model.setFitOptions(o); });
  };
  EXPECT_EQ(fitField([](CircleFitOptions&) {}), "(accepted)");
  EXPECT_EQ(fitField([](CircleFitOptions& o) { o.tuning = 0; }), "tuning");
  EXPECT_EQ(fitField([](CircleFitOptions& o) { o.tuning = std::numeric_limits<double>::infinity(); }), "tuning");
  EXPECT_EQ(fitField([](CircleFitOptions& o) { o.max_iterations = -1; }), "max_iterations");
  EXPECT_EQ(fitField([](CircleFitOptions& o) { o.tolerance = 0; }), "tolerance");
}

TYPED_TEST(TukeyCircleModel, EveryRandomSampleOfAnArcIsFiniteOrRejected) {
  // Quantized coordinates make many exact equal-z and collinear triples.
  std::mt19937 rng(7);
  typename pcl::PointCloud<TypeParam>::Ptr cloud(new pcl::PointCloud<TypeParam>);
  for (int i = 0; i < 200; ++i) {
    TypeParam p;
    const double t = -1.2 + 2.4 * i / 199.0;
    p.x = std::round(12 * std::sin(t) * 4) / 4;
    p.y = 0;
    p.z = std::round((120 - 12 * std::cos(t)) * 4) / 4;
    cloud->push_back(p);
  }
  Probe<TypeParam> model(cloud);
  std::uniform_int_distribution<int> pick(0, 199);
  int good = 0;
  for (int k = 0; k < 20000; ++k) {
    const pcl::Indices s{pick(rng), pick(rng), pick(rng)};
    Eigen::VectorXf c;
    if (model.computeModelCoefficients(s, c)) {
      ++good;
      ASSERT_TRUE(c.allFinite());
      ASSERT_GT(c[2], 0.0f);
    }
  }
  EXPECT_GT(good, 10000);
}

TYPED_TEST(TukeyCircleModel, AxesAreConfigurable) {
  // The same circle in the XY plane.
  auto cloud = cloudOf<TypeParam>({{1, 10, 5}, {-1, 10, 5}, {0, 11, 5}});
  SampleConsensusModelTukeyCircle<TypeParam> model(cloud);
  model.setAxes(0, 1);
  Eigen::VectorXf c;
  ASSERT_TRUE(model.computeModelCoefficients({0, 1, 2}, c));
  EXPECT_NEAR(c[1], 10.0f, 1e-6f);
  EXPECT_NEAR(c[2], 1.0f, 1e-6f);
}

template <typename PointT>
void expectRecovered(const Eigen::VectorXf& c, const ArcSpec& s, double tol, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_NEAR(c[0], s.cx, tol);
  EXPECT_NEAR(c[1], s.cz, tol);
  EXPECT_NEAR(c[2], s.r, tol);
}

TYPED_TEST(TukeyCircleModel, HalfBackgroundProfileInsidePclEstimators) {
  ArcSpec s;
  s.background_fraction = 0.5;
  s.spike_fraction = 0.05;
  s.noise = 0.01;
  s.shuffle = true;
  const double threshold = 3 * s.noise;
  for (int seed = 0; seed < 5; ++seed) {
    std::mt19937 rng(900 + seed);
    const Arc arc = makeArc(s, rng);
    const auto cloud = test::toCloud<TypeParam>(arc);
    for (int est = 0; est < 4; ++est) {
      SCOPED_TRACE(testing::Message() << "seed " << seed << " estimator " << est);
      auto model = pcl::make_shared<SampleConsensusModelTukeyCircle<TypeParam>>(cloud);
      model->setRadiusLimits(1.0, 100.0);
      typename pcl::SampleConsensus<TypeParam>::Ptr sac;
      if (est == 0) sac.reset(new pcl::RandomSampleConsensus<TypeParam>(model, threshold));
      if (est == 1) sac.reset(new pcl::MEstimatorSampleConsensus<TypeParam>(model, threshold));
      if (est == 2) sac.reset(new pcl::LeastMedianSquares<TypeParam>(model, threshold));
      if (est == 3) sac.reset(new pcl::ProgressiveSampleConsensus<TypeParam>(model, threshold));
      sac->setMaxIterations(2000);
      if (est == 2) {
        // LMedS breaks down at 50 % contamination: give it the arc's half of the cloud
        // (as a coarse range gate would).
        pcl::Indices near;
        for (std::size_t i = 0; i < cloud->size(); ++i)
          if (std::hypot((*cloud)[i].x - s.cx, (*cloud)[i].z - s.cz) < 1.3 * s.r) near.push_back(i);
        model->setIndices(near);
      }
      ASSERT_TRUE(sac->computeModel());
      Eigen::VectorXf coeffs;
      sac->getModelCoefficients(coeffs);
      ASSERT_TRUE(coeffs.allFinite());
      // A 3-point model is only as good as the threshold lets it be.
      expectRecovered<TypeParam>(coeffs, s, 20 * threshold, "sample model");
      // Refinement and reselection, what segment() adds, run in the real
      // pcl::SACSegmentation: SACSegmentationTukeyCircle, test_fit_sac_segmentation.cpp.
      pcl::Indices inliers;
      sac->getInliers(inliers);
      std::size_t clean_in = 0;
      for (pcl::index_t i : inliers) clean_in += arc.clean[i];
      // Nearly every selected point is a circle point (spikes within 3 sigma are rare).
      EXPECT_GT(clean_in, 0.95 * inliers.size());
    }
  }
}

TYPED_TEST(TukeyCircleModel, OptimizeKeepsTheInputOnFailure) {
  std::mt19937 rng(3);
  ArcSpec s;
  const Arc arc = makeArc(s, rng);
  const auto cloud = test::toCloud<TypeParam>(arc);
  SampleConsensusModelTukeyCircle<TypeParam> model(cloud);
  TukeyCircleDiagnostics diag;
  model.setDiagnosticsSink(&diag);
  Eigen::VectorXf in(3), out;
  in << 4, 120, 12;
  model.optimizeModelCoefficients({0, 1}, in, out);
  EXPECT_EQ(out, in);
  EXPECT_FALSE(diag.optimized);
  EXPECT_THAT(diag.reason, ::testing::HasSubstr("2 finite inliers, need at least 3"));
  Eigen::VectorXf nan(3);
  nan << 1, std::nanf(""), 3;
  model.optimizeModelCoefficients({0, 1, 2, 3}, nan, out);
  EXPECT_FALSE(diag.optimized);
  EXPECT_THAT(diag.reason, ::testing::HasSubstr("invalid"));
  // Distances, counting and projection agree.
  std::vector<double> d;
  model.getDistancesToModel(in, d);
  ASSERT_EQ(d.size(), cloud->size());
  std::size_t within = 0;
  for (double x : d) within += x <= 3 * s.noise;
  EXPECT_EQ(model.countWithinDistance(in, 3 * s.noise), within);
  pcl::PointCloud<TypeParam> proj;
  pcl::Indices all(cloud->size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  model.projectPoints(all, in, proj, false);
  ASSERT_EQ(proj.size(), cloud->size());
  for (const TypeParam& p : proj) EXPECT_NEAR(std::hypot(p.x - 4.0, p.z - 120.0), 12.0, 1e-4);
  std::set<pcl::index_t> some{0, 5, 9};
  EXPECT_TRUE(model.doSamplesVerifyModel(some, in, 1.0));
}

// The sphere model shares setFitOptions' checks and projectPoints with the circle
// (SampleConsensusModelTukey); its own fixed_radius check too.
template <typename PointT>
class TukeySphereSetters : public ::testing::Test {};
TYPED_TEST_SUITE(TukeySphereSetters, PointTypes);

TYPED_TEST(TukeySphereSetters, BadOptionsAndModelsAreInvalidOptionsNamingTheField) {
  const auto cloud = cloudOf<TypeParam>({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}});
  SampleConsensusModelTukeySphere<TypeParam> model(cloud);
  const auto fitField = [&](auto change) {
    SphereFitOptions o;
    change(o);
    return test::optionFieldOf([&] { model.setFitOptions(o); });
  };
  EXPECT_EQ(fitField([](SphereFitOptions&) {}), "(accepted)");
  EXPECT_EQ(fitField([](SphereFitOptions& o) { o.tuning = -1; }), "tuning");
  EXPECT_EQ(fitField([](SphereFitOptions& o) { o.max_iterations = -1; }), "max_iterations");
  EXPECT_EQ(fitField([](SphereFitOptions& o) { o.tolerance = 0; }), "tolerance");
  EXPECT_EQ(fitField([](SphereFitOptions& o) { o.fixed_radius = -2; }), "fixed_radius");
  EXPECT_EQ(fitField([](SphereFitOptions& o) { o.fixed_radius = std::nan(""); }), "fixed_radius");
  pcl::PointCloud<TypeParam> projected;
  const Eigen::VectorXf no_sphere = Eigen::Vector4f(0, 0, 0, -1);
  EXPECT_EQ(test::optionFieldOf([&] { model.projectPoints({0, 1}, no_sphere, projected); }), "model_coefficients");
}

}  // namespace
}  // namespace spherecal
