// SPDX-License-Identifier: BSD-3-Clause
// fitProfile's paper methods and the covariance of Best's circle (split from
// test_fit_profile.cpp).
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/section.h"
#include "support/arc_synth.h"
#include "support/fit_points.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::fitPoints;
using test::makeArc;

TEST(FitProfilePaper, ImpossibleCircleIsRefusedWithReason) {
  // The paper's fit has no segmentation. On a profile that is mostly background
  // its circle is several R wide (or the iteration does not settle); it must be refused
  // with the reason, as Best's are, never returned.
  ArcSpec s;
  s.n = 200;
  s.background_fraction = 0.7;
  int refused = 0;
  for (int seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(900 + seed);
    const Arc arc = makeArc(s, rng);
    try {
      const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::PaperTukey);
      // Accepted: then it is a plausible, converged sphere section.
      EXPECT_TRUE(r.fit.converged);
      EXPECT_LE(r.fit.circle.r, 1.2 * 15);
      EXPECT_GE(2 * r.fit.inliers, r.used_points);
    } catch (const DegenerateData& e) {
      ++refused;
      EXPECT_THAT(e.what(), ::testing::StartsWith("profile fit (paper): "));
      EXPECT_THAT(e.what(), ::testing::AnyOf(::testing::HasSubstr("1.2 R"),
                                             ::testing::HasSubstr("did not converge"),
                                             ::testing::HasSubstr("straight"),
                                             ::testing::HasSubstr("fit the circle")));
    }
  }
  EXPECT_GT(refused, 0);  // a fit without the check would return every one of them
  // A section wider than the sphere allows, with no background: refused by the radius.
  ArcSpec wide;
  wide.r = 25;  // R = 15 below
  std::mt19937 rng(7);
  try {
    fitPoints(makeArc(wide, rng).points, ProfileFitMethod::PaperTukey, 15);
    ADD_FAILURE() << "a 25 mm section of a 15 mm sphere was accepted";
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("implausible for sphere radius 15 mm"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("1.667 R > 1.2 R"));
  }
  // A clean arc still fits, converged.
  ArcSpec clean;
  std::mt19937 rng2(8);
  const Arc arc = makeArc(clean, rng2);
  const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::PaperTukey);
  EXPECT_TRUE(r.fit.converged);
  EXPECT_NEAR(r.fit.circle.r, clean.r, 5 * std::sqrt(r.fit.covariance(2, 2)));
}

TEST(FitProfile, CovarianceMatchesSpreadAndSphereCentre) {
  ArcSpec s;
  s.spike_fraction = 0.05;
  const double R = 15;
  const int seeds = 200;
  Eigen::Matrix<double, Eigen::Dynamic, 3> e(seeds, 3);
  Eigen::Matrix3d mean_cov = Eigen::Matrix3d::Zero();
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(3000 + seed);
    const Arc arc = makeArc(s, rng);
    const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::Best, R);
    const SectionCenter c = sectionToSphereCenter(r.fit, R, Side::Plus);
    const Eigen::Vector3d truth(s.cx, std::sqrt(R * R - s.r * s.r), s.cz);
    e.row(seed) = (c.center - truth).transpose();
    mean_cov += c.covariance / seeds;
  }
  const Eigen::MatrixXd centred = e.rowwise() - e.colwise().mean();
  const Eigen::Matrix3d spread = centred.transpose() * centred / (seeds - 1);
  const double tol = 4.0 / std::sqrt(2.0 * (seeds - 1)) + 0.05;
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(std::sqrt(spread(i, i) / mean_cov(i, i)), 1.0, tol);
  }
}

TEST(FitProfile, PaperMethodsRunAndBadInputIsNamed) {
  std::mt19937 rng(4);
  ArcSpec s;
  const Arc arc = makeArc(s, rng);
  for (ProfileFitMethod m : {ProfileFitMethod::LeastSquares, ProfileFitMethod::PaperTukey}) {
    const ProfileFitResult r = fitPoints(arc.points, m);
    const Eigen::Matrix3d P = test::predictedCovariance(arc.points, arc.truth, s.noise);
    // Algebraic fits on a 150-degree arc are near-efficient; PaperCubic at c = 2 has
    // efficiency ~0.5.
    EXPECT_NEAR(r.fit.circle.r, s.r, 5 * std::sqrt(P(2, 2) / 0.5) + 2e-6 * s.cz);
  }
  std::vector<Eigen::Vector2d> two{{0, 1}, {1, 0}};
  try {
    fitPoints(two, ProfileFitMethod::Best);
    FAIL();
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("2 finite points, need at least 3"));
  }
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 50; ++i) line.emplace_back(i, 100.0 + 0.5 * i);
  EXPECT_THROW(fitPoints(line, ProfileFitMethod::Best), DegenerateData);
}

}  // namespace
}  // namespace spherecal
