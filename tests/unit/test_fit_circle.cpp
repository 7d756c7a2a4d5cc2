// SPDX-License-Identifier: BSD-3-Clause
// Circle fits and section -> sphere centre: exactness, weights, bad input.
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/geometry/section.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;
using ::testing::HasSubstr;

constexpr double kExact = 1e-9;  // noise-free arcs: exact to 1e-9 relative

void expectExact(const Circle& got, const Circle& truth) {
  const double scale = std::max({truth.r, std::abs(truth.x), std::abs(truth.z)});
  EXPECT_NEAR(got.x, truth.x, kExact * scale);
  EXPECT_NEAR(got.z, truth.z, kExact * scale);
  EXPECT_NEAR(got.r, truth.r, kExact * truth.r);
}

TEST(TukeyWeight, ValuesAtZeroTauAndBeyond) {
  for (TukeyWeight k : {TukeyWeight::PaperCubic, TukeyWeight::Biweight}) {
    SCOPED_TRACE(static_cast<int>(k));
    const double tau = 0.37;
    EXPECT_DOUBLE_EQ(tukeyWeight(k, 0.0, tau), 1.0);
    EXPECT_DOUBLE_EQ(tukeyWeight(k, tau, tau), 0.0);
    EXPECT_DOUBLE_EQ(tukeyWeight(k, -tau, tau), 0.0);
    EXPECT_DOUBLE_EQ(tukeyWeight(k, 3 * tau, tau), 0.0);
    EXPECT_DOUBLE_EQ(tukeyWeight(k, std::nan(""), tau), 0.0);
    for (double u : {0.1, 0.5, 0.9}) {
      // |d| as printed: a negative residual never weighs more than 1 (eq. 7 with signed d would).
      EXPECT_DOUBLE_EQ(tukeyWeight(k, -u * tau, tau), tukeyWeight(k, u * tau, tau));
      EXPECT_LT(tukeyWeight(k, -u * tau, tau), 1.0);
    }
  }
  // Closed forms at tau/2.
  EXPECT_DOUBLE_EQ(tukeyWeight(TukeyWeight::Biweight, 0.5, 1.0), 0.75 * 0.75);
  EXPECT_DOUBLE_EQ(tukeyWeight(TukeyWeight::PaperCubic, 0.5, 1.0), std::pow(0.875, 3));
}

TEST(TukeyWeight, DerivativeMatchesFiniteDifferences) {
  const double tau = 1.3, h = 1e-6;
  for (TukeyWeight k : {TukeyWeight::PaperCubic, TukeyWeight::Biweight}) {
    for (double d = -1.25; d <= 1.25; d += 0.05) {
      SCOPED_TRACE(d);
      const double fd = (tukeyWeight(k, d + h, tau) - tukeyWeight(k, d - h, tau)) / (2 * h);
      // central difference error ~ h^2 w''' ~ 1e-12, far below this
      EXPECT_NEAR(tukeyWeightDerivative(k, d, tau), fd, 1e-7);
    }
    EXPECT_DOUBLE_EQ(tukeyWeightDerivative(k, 0.0, tau), 0.0);
    EXPECT_DOUBLE_EQ(tukeyWeightDerivative(k, 2 * tau, tau), 0.0);
  }
}

TEST(RobustSigma, IsMedianAbsOver06745) {
  std::vector<double> r{-3, 1, 2, -0.5, 10};
  EXPECT_DOUBLE_EQ(robustSigma(r), 2.0 / 0.6745);
  std::vector<double> even{1, -2, 3, -4};
  EXPECT_DOUBLE_EQ(robustSigma(even), 2.5 / 0.6745);
}

struct ArcCase {
  double cx, cz, r, half_deg;
};
const ArcCase kArcs[] = {{4, 120, 12, 180}, {4, 120, 12, 75}, {-250, -480, 14.5, 40},
                         {1000, 30, 3, 20}, {0, 0.5, 15, 90}};

TEST(FitCircle, NoiseFreeArcsAreExactForEveryPipeline) {
  std::mt19937 rng(1);
  for (const ArcCase& ac : kArcs) {
    ArcSpec s;
    s.cx = ac.cx, s.cz = ac.cz, s.r = ac.r, s.half_angle_deg = ac.half_deg, s.noise = 0, s.n = 200;
    const Arc arc = makeArc(s, rng);
    for (AlgebraicFit start : {AlgebraicFit::Kasa, AlgebraicFit::Taubin, AlgebraicFit::Hyper}) {
      SCOPED_TRACE(testing::Message() << "arc r " << ac.r << " half " << ac.half_deg << " start "
                                      << static_cast<int>(start));
      expectExact(fitCircleAlgebraic(arc.points, start), arc.truth);
      for (int mode = 0; mode < 4; ++mode) {
        CircleFitOptions o;
        o.start = start;
        o.robust = mode & 1;
        o.geometric = mode & 2;
        for (TukeyWeight w : {TukeyWeight::PaperCubic, TukeyWeight::Biweight}) {
          o.weight = w;
          const CircleFit f = fitCircle(arc.points, o);
          expectExact(f.circle, arc.truth);
          EXPECT_TRUE(f.converged);
          EXPECT_EQ(f.inliers, arc.points.size());  // the sigma floor keeps every point
          EXPECT_TRUE(f.covariance.allFinite());
        }
      }
    }
  }
}

TEST(FitCircle, NoiseFreeWithGrossOutliersIsExact) {
  // sigma -> 0 on the inliers while outliers sit far out: the floor must not divide by 0.
  std::mt19937 rng(2);
  ArcSpec s;
  s.noise = 0;
  s.spike_fraction = 0.05;
  const Arc arc = makeArc(s, rng);
  CircleFitOptions o;
  const CircleFit f = fitCircle(arc.points, o);
  expectExact(f.circle, arc.truth);
  EXPECT_EQ(f.inliers, test::cleanPoints(arc).size());
}

TEST(FitCircle, WeightedAlgebraicHonoursZeroWeights) {
  std::mt19937 rng(3);
  ArcSpec s;
  s.noise = 0;
  s.spike_fraction = 0.1;
  const Arc arc = makeArc(s, rng);
  std::vector<double> w(arc.points.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = arc.clean[i] ? 2.5 : 0.0;
  for (AlgebraicFit m : {AlgebraicFit::Kasa, AlgebraicFit::Taubin, AlgebraicFit::Hyper})
    expectExact(fitCircleAlgebraic(arc.points, m, w), arc.truth);
}

// CircleFitSeries shares fitCircle's warm start between tolerances: each fit is bit for bit
// fitCircle's at that tolerance (warm-started 800-point arcs, cold 150-point ones, a tolerance
// above the warm start's own 1e-4, in any order) and throws as fitCircle does.
TEST(FitCircle, SeriesAtSeveralTolerancesIsFitCircleAtEach) {
  CircleFitOptions o;
  o.start = AlgebraicFit::Hyper;
  o.weight = TukeyWeight::Biweight;
  o.tuning = 4.0;
  o.geometric = true;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    ArcSpec s;
    s.n = seed % 3 == 0 ? 150 : 800;
    s.spike_fraction = 0.05;
    std::mt19937 rng(seed);
    const Arc arc = makeArc(s, rng);
    CircleFitSeries series(arc.points, o);
    for (const double tol : {1e-6, 1e-9, 1e-3, 1e-9}) {
      CircleFitOptions at = o;
      at.tolerance = tol;
      const CircleFit a = series.fit(tol), b = fitCircle(arc.points, at);
      EXPECT_EQ(a.circle.x, b.circle.x);
      EXPECT_EQ(a.circle.z, b.circle.z);
      EXPECT_EQ(a.circle.r, b.circle.r);
      EXPECT_EQ(a.sigma, b.sigma);
      EXPECT_EQ(a.rms, b.rms);
      EXPECT_EQ(a.inliers, b.inliers);
      EXPECT_EQ(a.iterations, b.iterations);
      EXPECT_EQ(a.converged, b.converged);
      EXPECT_EQ(a.weights, b.weights);
      for (int k = 0; k < 9; ++k) EXPECT_EQ(a.covariance(k), b.covariance(k));
    }
  }
  const std::vector<Eigen::Vector2d> two = {{0, 0}, {1, 1}}, three = {{0, 0}, {1, 1}, {2, 0}};
  CircleFitSeries few(two, o), bad_option(three, o);
  EXPECT_THROW(few.fit(1e-6), DegenerateData);
  EXPECT_THROW(bad_option.fit(0), InvalidInput);
}

TEST(FitCircle, BadInputNamesTheCulprit) {
  std::vector<Eigen::Vector2d> two{{0, 0}, {1, 1}};
  try {
    fitCircle(two);
    FAIL();
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 points, need at least 3"));
  }
  std::vector<Eigen::Vector2d> line{{0, 0}, {1, 1}, {2, 2}, {3, 3}};
  for (AlgebraicFit m : {AlgebraicFit::Kasa, AlgebraicFit::Taubin, AlgebraicFit::Hyper}) {
    try {
      fitCircleAlgebraic(line, m);
      FAIL();
    } catch (const DegenerateData& e) {
      EXPECT_THAT(e.what(), HasSubstr("collinear"));
    }
  }
  std::vector<Eigen::Vector2d> same{{1, 1}, {1, 1}, {1, 1}};
  EXPECT_THROW(fitCircle(same), DegenerateData);
  std::vector<Eigen::Vector2d> nan{{0, 1}, {1, 0}, {std::nan(""), 0}, {-1, 0}};
  try {
    fitCircle(nan);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("point 2 is not finite"));
  }
  std::vector<Eigen::Vector2d> ok{{0, 1}, {1, 0}, {-1, 0}};
  CircleFitOptions bad;
  bad.tuning = -1;
  try {
    fitCircle(ok, bad);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("tuning"));
  }
  try {
    fitCircleAlgebraic(ok, AlgebraicFit::Kasa, {1, 1});
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 weights for 3 points"));
  }
  EXPECT_THROW(fitCircleAlgebraic(ok, AlgebraicFit::Kasa, {1, -1, 1}), InvalidInput);
  EXPECT_THROW(fitCircleAlgebraic(ok, AlgebraicFit::Kasa, {1, 0, 1}), DegenerateData);
  EXPECT_THROW(fitCircle(ok, Circle{0, 0, -1}, {}), InvalidInput);
}

// ---------------------------------------------------------------- section -> sphere centre

CircleFit fitWith(const Circle& c, double var_r, double var_x = 1e-6) {
  CircleFit f;
  f.circle = c;
  f.covariance = Eigen::Matrix3d::Identity() * var_x;
  f.covariance(2, 2) = var_r;
  f.covariance(0, 2) = f.covariance(2, 0) = 0.3 * std::sqrt(var_x * var_r);
  return f;
}

TEST(SectionToSphereCenter, Equation3AndItsSigns) {
  const double R = 15;
  const CircleFit f = fitWith({2, 100, 9}, 1e-6);
  const SectionCenter plus = sectionToSphereCenter(f, R, Side::Plus);
  const SectionCenter minus = sectionToSphereCenter(f, R, Side::Minus);
  EXPECT_DOUBLE_EQ(plus.d, 12.0);
  EXPECT_EQ(plus.center, Eigen::Vector3d(2, 12, 100));
  EXPECT_EQ(minus.center, Eigen::Vector3d(2, -12, 100));
  EXPECT_FALSE(plus.clipped);
}

TEST(SectionToSphereCenter, CovarianceIsTheLinearPropagation) {
  const double R = 15, sr = 1e-3;
  for (double r : {3.0, 9.0, 13.5, 14.5}) {
    SCOPED_TRACE(r);
    const CircleFit f = fitWith({2, 100, r}, sr * sr);
    const SectionCenter c = sectionToSphereCenter(f, R, Side::Plus);
    // Numerical Jacobian of y(r).
    const double h = 1e-6;
    const double dy = (std::sqrt(R * R - (r + h) * (r + h)) - std::sqrt(R * R - (r - h) * (r - h))) / (2 * h);
    EXPECT_NEAR(dy, -r / c.d, 1e-6 * r / c.d);
    EXPECT_NEAR(c.sigma_d, r / c.d * sr, 1e-12);
    EXPECT_NEAR(c.covariance(1, 1), dy * dy * sr * sr, 1e-6 * dy * dy * sr * sr);
    EXPECT_NEAR(c.covariance(0, 1), dy * f.covariance(0, 2), 1e-6 * std::abs(dy * f.covariance(0, 2)));
    EXPECT_DOUBLE_EQ(c.covariance(0, 0), f.covariance(0, 0));
    EXPECT_DOUBLE_EQ(c.covariance(2, 2), f.covariance(1, 1));
  }
}

TEST(SectionToSphereCenter, RadiusAboveRWithinNoiseIsClipped) {
  const double R = 15, sr = 0.1;
  for (double r : {15.0, 15.05, 15.0 + 2.99 * sr}) {
    SCOPED_TRACE(r);
    const SectionCenter c = sectionToSphereCenter(fitWith({1, 2, r}, sr * sr), R, Side::Minus);
    EXPECT_EQ(c.d, 0.0);
    EXPECT_EQ(c.clipped, r > R);
    EXPECT_NEAR(c.sigma_d, std::sqrt(2 * R * sr), 1e-12);  // second-order spread, finite
    EXPECT_TRUE(c.covariance.allFinite());
    EXPECT_GT(c.covariance(1, 1), 0);
  }
  // Just below R the linearization diverges; the floor keeps it finite and continuous.
  const SectionCenter near = sectionToSphereCenter(fitWith({1, 2, R - 1e-9}, sr * sr), R, Side::Plus);
  EXPECT_LE(near.sigma_d, std::sqrt(2 * R * sr) + 1e-12);
}

TEST(SectionToSphereCenter, RadiusClearlyAboveRIsRejectedWithTheReason) {
  try {
    sectionToSphereCenter(fitWith({1, 2, 15.8}, 0.15 * 0.15), 15, Side::Plus);
    FAIL();
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), HasSubstr("section radius 15.8 mm exceeds sphere radius 15 mm by 5.3 sigma"));
  }
  EXPECT_THROW(sectionToSphereCenter(fitWith({1, 2, 15.0 + 1e-6}, 0.0), 15, Side::Plus), DegenerateData);
  EXPECT_THROW(sectionToSphereCenter(fitWith({1, 2, 5}, 0.01), 0, Side::Plus), DegenerateData);
  EXPECT_THROW(sectionToSphereCenter(fitWith({1, 2, 5}, 0.01), 15, Side::Auto), InvalidInput);
}

}  // namespace
}  // namespace spherecal
