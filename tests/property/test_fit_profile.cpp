// SPDX-License-Identifier: BSD-3-Clause
// fitProfile on realistic synthetic profiles: the paper's contaminations, one-sided end
// ramps, range clipping, half background.
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/calibration/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/section.h"
#define SPHERECAL_ARC_SYNTH_PCL
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

double err2(const Circle& c, const ArcSpec& s) {
  return std::pow(c.x - s.cx, 2) + std::pow(c.z - s.cz, 2) + std::pow(c.r - s.r, 2);
}

ProfileFitResult fitPoints(const std::vector<Eigen::Vector2d>& pts, ProfileFitMethod m,
                           double R = 15) {
  Arc a;
  a.points = pts;
  ProfileFitOptions o;
  o.method = m;
  o.sphere_radius = R;
  return fitProfile(*test::toCloud<pcl::PointXYZI>(a), o);
}

/// The paper's contamination plus the real-profile end effects: the robust pipeline stays
/// within 1.2x of its error on the clean points; least squares does not.
void checkRobust(const ArcSpec& s, int seeds, int first_seed, double bound = 1.2) {
  double best_c = 0, best_x = 0, ls_c = 0, ls_x = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(first_seed + seed);
    const Arc arc = makeArc(s, rng);
    const std::vector<Eigen::Vector2d> clean = test::cleanPoints(arc);
    best_c += err2(fitPoints(clean, ProfileFitMethod::Best).fit.circle, s);
    best_x += err2(fitPoints(arc.points, ProfileFitMethod::Best).fit.circle, s);
    ls_c += err2(fitPoints(clean, ProfileFitMethod::LeastSquares).fit.circle, s);
    ls_x += err2(fitPoints(arc.points, ProfileFitMethod::LeastSquares).fit.circle, s);
  }
  const double bc = std::sqrt(best_c / seeds), bx = std::sqrt(best_x / seeds);
  const double lc = std::sqrt(ls_c / seeds), lx = std::sqrt(ls_x / seeds);
  EXPECT_LE(bx, bound * bc) << "best clean " << bc << " contaminated " << bx;
  EXPECT_GT(lx, 1.2 * lc) << "ls clean " << lc << " contaminated " << lx;
}

TEST(FitProfileRobust, PaperContamination) {
  ArcSpec s;
  s.end_cluster_fraction = 0.04;
  s.apex_band_deg = 4;
  s.spike_fraction = 0.05;
  checkRobust(s, 40, 10);
}

TEST(FitProfileRobust, OneSidedEndRampEitherEnd) {
  for (int end : {+1, -1}) {
    SCOPED_TRACE(end);
    ArcSpec s;
    s.ramp_deg = 25;
    s.ramp_amplitude = 0.08;
    s.ramp_end = end;
    s.spike_fraction = 0.05;
    checkRobust(s, 40, 50);
  }
}

TEST(FitProfileRobust, RangeClippedEnd) {
  ArcSpec s;
  s.clip_deg = 12;
  s.spike_fraction = 0.05;
  checkRobust(s, 40, 90);
}

TEST(FitProfileRobust, EverythingAtOnce) {
  ArcSpec s;
  s.end_cluster_fraction = 0.03;
  s.apex_band_deg = 3;
  s.spike_fraction = 0.05;
  s.ramp_deg = 25;
  s.ramp_amplitude = 0.06;
  s.clip_deg = 10;
  checkRobust(s, 40, 130);
}

TEST(FitProfileRobust, HalfBackgroundIsRecoveredBySac) {
  ArcSpec s;
  s.background_fraction = 0.5;
  s.spike_fraction = 0.05;
  s.shuffle = true;
  for (int seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(200 + seed);
    const Arc arc = makeArc(s, rng);
    const Eigen::Matrix3d P = test::predictedCovariance(test::cleanPoints(arc), arc.truth, s.noise);
    // 5 sigma of the LS prediction, over the biweight's efficiency at c = 4 (~0.9), plus
    // float storage of the coordinates.
    const double tol = 5 * std::sqrt(P.diagonal().maxCoeff() / 0.85) + 2e-6 * s.cz;
    const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::Best);
    EXPECT_NEAR(r.fit.circle.x, s.cx, tol);
    EXPECT_NEAR(r.fit.circle.z, s.cz, tol);
    EXPECT_NEAR(r.fit.circle.r, s.r, tol);
    EXPECT_EQ(r.points, arc.points.size());
    EXPECT_LT(r.used_points, arc.points.size());
    EXPECT_GE(r.outliers, arc.points.size() / 2);
  }
}

TEST(FitProfileRobust, MostlyBackgroundIsRejectedNotReported) {
  // 40 sphere points among 760 of the background plate (the simulator's `hard` verify
  // profiles): the refits used to slide onto the plate and report r = 10^2..10^4 mm. Each
  // profile must either give the sphere's circle or be rejected with a reason.
  ArcSpec s;
  s.n = 40;
  s.background_fraction = 0.95;
  s.shuffle = true;
  int rejected = 0;
  for (int seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(600 + seed);
    const Arc arc = makeArc(s, rng);
    const Eigen::Matrix3d P = test::predictedCovariance(test::cleanPoints(arc), arc.truth, s.noise);
    const double tol = 5 * std::sqrt(P.diagonal().maxCoeff() / 0.85) + 2e-6 * s.cz;
    try {
      const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::Best);
      EXPECT_NEAR(r.fit.circle.x, s.cx, tol);
      EXPECT_NEAR(r.fit.circle.z, s.cz, tol);
      EXPECT_NEAR(r.fit.circle.r, s.r, tol);
    } catch (const DegenerateData& e) {
      ++rejected;
      EXPECT_THAT(e.what(), ::testing::StartsWith("profile fit: "));
      EXPECT_THAT(e.what(), ::testing::AnyOf(::testing::HasSubstr("implausible"),
                                             ::testing::HasSubstr("straight"),
                                             ::testing::HasSubstr("fit the circle"),
                                             ::testing::HasSubstr("no circle found")));
    }
  }
  RecordProperty("rejected", rejected);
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
    const SectionCenter c = sectionToSphereCenter(r.fit, R, +1);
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
