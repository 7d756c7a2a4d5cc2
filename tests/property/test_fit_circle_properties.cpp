// SPDX-License-Identifier: BSD-3-Clause
// Statistical properties of the circle fits on synthetic arcs with known truth.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "spherecal/geometry/circle_fit.h"
#include "support/arc_synth.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::makeArc;

constexpr int kSeeds = 20;

TEST(FitCircleNoise, FullCircleWithinFivePredictedSigma) {
  ArcSpec s;
  s.half_angle_deg = 180;
  s.n = 800;
  s.noise = 0.02;
  // Full circle, n points, radial noise sigma: std(r) = sigma/sqrt(n), std(x) = std(z) =
  // sigma*sqrt(2/n) (STYLE.md section 7).
  const double sd_r = s.noise / std::sqrt(s.n), sd_c = s.noise * std::sqrt(2.0 / s.n);
  for (int seed = 0; seed < kSeeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Arc arc = makeArc(s, rng);
    for (int mode = 0; mode < 3; ++mode) {
      CircleFitOptions o;
      if (mode == 1) o.robust = false;
      if (mode == 2) o.geometric = false, o.start = AlgebraicFit::Kasa, o.weight = TukeyWeight::PaperCubic;
      // The biweight at c = 2 has Gaussian efficiency ~0.6: its predicted std is larger by
      // 1/sqrt(eff); 5 sigma of the LS prediction times 1/sqrt(0.5) covers it.
      const double k = o.robust ? 5.0 / std::sqrt(0.5) : 5.0;
      const CircleFit f = fitCircle(arc.points, o);
      EXPECT_NEAR(f.circle.r, s.r, k * sd_r) << "mode " << mode;
      EXPECT_NEAR(f.circle.x, s.cx, k * sd_c) << "mode " << mode;
      EXPECT_NEAR(f.circle.z, s.cz, k * sd_c) << "mode " << mode;
    }
  }
}

TEST(FitCircleNoise, ArcsWithinFivePredictedSigmaFromJtJ) {
  for (double half : {90.0, 60.0, 35.0}) {
    ArcSpec s;
    s.half_angle_deg = half;
    s.noise = 0.01;
    for (int seed = 0; seed < kSeeds; ++seed) {
      SCOPED_TRACE(testing::Message() << "half " << half << " seed " << seed);
      std::mt19937 rng(100 + seed);
      const Arc arc = makeArc(s, rng);
      const Eigen::Matrix3d P = test::predictedCovariance(arc.points, arc.truth, s.noise);
      CircleFitOptions o;
      o.robust = false;
      const CircleFit ls = fitCircle(arc.points, o);
      EXPECT_NEAR(ls.circle.x, s.cx, 5 * std::sqrt(P(0, 0)));
      EXPECT_NEAR(ls.circle.z, s.cz, 5 * std::sqrt(P(1, 1)));
      EXPECT_NEAR(ls.circle.r, s.r, 5 * std::sqrt(P(2, 2)));
      // Reported covariance agrees with the prediction within the sigma-estimate's spread
      // (relative sd of a variance from n = 800 residuals: sqrt(2/n) = 5 %; 5x that).
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(ls.covariance(i, i) / P(i, i), 1.0, 5 * std::sqrt(2.0 / s.n));
    }
  }
}

/// Reported covariance vs the spread of the estimates over many seeds.
void checkCovarianceMatchesSpread(const CircleFitOptions& o, const ArcSpec& s, int seeds) {
  Eigen::Matrix<double, Eigen::Dynamic, 3> est(seeds, 3);
  Eigen::Matrix3d mean_cov = Eigen::Matrix3d::Zero();
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(1000 + seed);
    const Arc arc = makeArc(s, rng);
    const CircleFit f = fitCircle(arc.points, o);
    est.row(seed) << f.circle.x - s.cx, f.circle.z - s.cz, f.circle.r - s.r;
    mean_cov += f.covariance / seeds;
  }
  const Eigen::RowVector3d mean = est.colwise().mean();
  const Eigen::MatrixXd centred = est.rowwise() - mean;
  const Eigen::Matrix3d spread = centred.transpose() * centred / (seeds - 1);
  // A std estimated from N samples has relative sd 1/sqrt(2(N-1)); allow 4 of those plus
  // 5 % for the noise-scale estimate.
  const double tol = 4.0 / std::sqrt(2.0 * (seeds - 1)) + 0.05;
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(std::sqrt(spread(i, i) / mean_cov(i, i)), 1.0, tol);
    // Unbiased within 5 standard errors of the mean.
    EXPECT_NEAR(mean(i), 0.0, 5 * std::sqrt(spread(i, i) / seeds));
  }
}

TEST(FitCircleNoise, CovarianceMatchesSpreadLeastSquares) {
  ArcSpec s;
  s.half_angle_deg = 60;
  s.n = 400;
  CircleFitOptions o;
  o.robust = false;
  checkCovarianceMatchesSpread(o, s, 300);
}

TEST(FitCircleNoise, CovarianceMatchesSpreadTukeyBiweight) {
  ArcSpec s;
  s.half_angle_deg = 60;
  s.n = 400;
  checkCovarianceMatchesSpread(CircleFitOptions{}, s, 300);
}

TEST(FitCircleNoise, CovarianceMatchesSpreadTukeyWithSpikes) {
  ArcSpec s;
  s.half_angle_deg = 60;
  s.n = 400;
  s.spike_fraction = 0.05;
  CircleFitOptions o;
  o.tuning = 4.0;
  checkCovarianceMatchesSpread(o, s, 300);
}

/// Two fits of the same points by different paths (rounding, order, warm-start subset)
/// agree to the solver's definition of its optimum: steps below tolerance * r, and sigma
/// consistent to kConsistency (0.1) of the tolerance's scale, which moves the estimate by
/// ~0.1 tolerance * r times its standard error in sigma / sqrt(n) units (<= 3 on these
/// arcs): 2 tolerance * r in all. Inliers: tau may differ by that consistency, eps ~0.3 %
/// (circle_fit.cpp); the points within eps tau of the cut are a few at most.
void expectSameFit(const CircleFit& f, const CircleFit& ref, const CircleFitOptions& o,
                   std::size_t n, double r, const Eigen::Vector2d& ref_centre) {
  const double tol = 2 * o.tolerance * r;
  EXPECT_NEAR(f.circle.x, ref_centre.x(), tol);
  EXPECT_NEAR(f.circle.z, ref_centre.y(), tol);
  EXPECT_NEAR(f.circle.r, ref.circle.r, tol);
  EXPECT_NEAR(double(f.inliers), double(ref.inliers), 3 + 0.005 * double(n));
}

/// Relative agreement of two such fits' covariances: the sandwich depends on tau, which
/// agrees to eps = 0.1 tolerance r sqrt(n) / sigma; the covariance moves by less than eps.
double covarianceAgreement(const CircleFitOptions& o, const CircleFit& f, std::size_t n) {
  return std::max(1e-6, 0.1 * o.tolerance * f.circle.r * std::sqrt(double(n)) / f.sigma);
}

TEST(FitCircleProperties, RigidMotionMovesTheAnswer) {
  ArcSpec s;
  s.spike_fraction = 0.05;
  for (int seed = 0; seed < kSeeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(200 + seed);
    const Arc arc = makeArc(s, rng);
    const double a = 0.3 * seed - 2.0;
    const Eigen::Rotation2Dd R(a);
    const Eigen::Vector2d t(37.0 - seed, -512.0 + 3 * seed);
    std::vector<Eigen::Vector2d> moved;
    for (const Eigen::Vector2d& p : arc.points) moved.push_back(R * p + t);
    for (bool robust : {false, true}) {
      CircleFitOptions o;
      o.robust = robust;
      const CircleFit f0 = fitCircle(arc.points, o);
      const CircleFit f1 = fitCircle(moved, o);
      const Eigen::Vector2d c0 = R * Eigen::Vector2d(f0.circle.x, f0.circle.z) + t;
      // Same data up to rounding: both converge to the same optimum to the solver's
      // definition of it (see expectSameFit).
      expectSameFit(f1, f0, o, arc.points.size(), s.r, c0);
      // Covariance rotates: tr and r-variance invariant.
      const double rel = covarianceAgreement(o, f0, arc.points.size());
      EXPECT_NEAR(f1.covariance(2, 2), f0.covariance(2, 2), rel * f0.covariance(2, 2));
      const double tr0 = f0.covariance(0, 0) + f0.covariance(1, 1);
      const double tr1 = f1.covariance(0, 0) + f1.covariance(1, 1);
      EXPECT_NEAR(tr1, tr0, rel * tr0);
    }
  }
}

TEST(FitCircleProperties, PointOrderDoesNotMatter) {
  ArcSpec s;
  s.spike_fraction = 0.05;
  s.apex_band_deg = 5;
  for (int seed = 0; seed < kSeeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(300 + seed);
    const Arc arc = makeArc(s, rng);
    std::vector<Eigen::Vector2d> shuffled = arc.points;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    // Another order picks another warm-start subset: another path to the same optimum.
    const CircleFitOptions o;
    const CircleFit a = fitCircle(arc.points, o), b = fitCircle(shuffled, o);
    expectSameFit(b, a, o, arc.points.size(), s.r, Eigen::Vector2d(a.circle.x, a.circle.z));
  }
}

TEST(FitCircleProperties, WeightScaleDoesNotMatterInAlgebraicFits) {
  std::mt19937 rng(5);
  ArcSpec s;
  const Arc arc = makeArc(s, rng);
  std::vector<double> w(arc.points.size()), w7(arc.points.size());
  std::uniform_real_distribution<double> u(0.1, 1.0);
  for (std::size_t i = 0; i < w.size(); ++i) w7[i] = 7.0 * (w[i] = u(rng));
  for (AlgebraicFit m : {AlgebraicFit::Kasa, AlgebraicFit::Taubin, AlgebraicFit::Hyper}) {
    const Circle a = fitCircleAlgebraic(arc.points, m, w), b = fitCircleAlgebraic(arc.points, m, w7);
    EXPECT_NEAR(a.x, b.x, 1e-10 * s.r);
    EXPECT_NEAR(a.z, b.z, 1e-10 * s.r);
    EXPECT_NEAR(a.r, b.r, 1e-10 * s.r);
  }
}

TEST(FitCircleProperties, OutliersBeyondTauLeaveTukeyFitAlone) {
  // Moving points that already have weight 0 further out changes nothing.
  ArcSpec s;
  s.spike_fraction = 0.05;
  s.spike_amplitude = 1.0;
  for (int seed = 0; seed < kSeeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(400 + seed);
    Arc arc = makeArc(s, rng);
    CircleFitOptions o;
    o.tolerance = 1e-13;  // both runs converge to the same fixed point, tightly
    const CircleFit f0 = fitCircle(arc.points, o);
    const Eigen::Vector2d c(f0.circle.x, f0.circle.z);
    std::size_t moved = 0;
    for (std::size_t i = 0; i < arc.points.size(); ++i) {
      if (f0.weights[i] == 0 && !arc.clean[i]) {
        arc.points[i] = c + (arc.points[i] - c) * 1.5;
        ++moved;
      }
    }
    ASSERT_GT(moved, 0u);
    const CircleFit f1 = fitCircle(arc.points, o);
    EXPECT_TRUE(f0.converged && f1.converged);
    EXPECT_NEAR(f1.circle.r, f0.circle.r, 1e-9 * s.r);
    EXPECT_NEAR(f1.circle.x, f0.circle.x, 1e-9 * s.r);
  }
}

/// RMS of the centre+radius error over seeds, for the Tukey fit on contaminated and on the
/// clean subset of the same arcs.
TEST(FitCircleRobustness, TukeyStaysNearCleanErrorWhileLeastSquaresDoesNot) {
  ArcSpec s;
  s.n = 800;
  s.end_cluster_fraction = 0.04;
  s.apex_band_deg = 4;
  s.spike_fraction = 0.05;
  const int seeds = 60;
  double tukey_c = 0, tukey_x = 0, ls_c = 0, ls_x = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(500 + seed);
    const Arc arc = makeArc(s, rng);
    const std::vector<Eigen::Vector2d> clean = test::cleanPoints(arc);
    auto err2 = [&](const Circle& c) {
      return std::pow(c.x - s.cx, 2) + std::pow(c.z - s.cz, 2) + std::pow(c.r - s.r, 2);
    };
    CircleFitOptions tk;
    tk.tuning = 3.0;
    CircleFitOptions ls;
    ls.robust = false;
    tukey_c += err2(fitCircle(clean, tk).circle);
    tukey_x += err2(fitCircle(arc.points, tk).circle);
    ls_c += err2(fitCircle(clean, ls).circle);
    ls_x += err2(fitCircle(arc.points, ls).circle);
  }
  const double tc = std::sqrt(tukey_c / seeds), tx = std::sqrt(tukey_x / seeds);
  const double lc = std::sqrt(ls_c / seeds), lx = std::sqrt(ls_x / seeds);
  RecordProperty("tukey_ratio", std::to_string(tx / tc));
  RecordProperty("ls_ratio", std::to_string(lx / lc));
  EXPECT_LE(tx, 1.2 * tc) << "tukey clean " << tc << " contaminated " << tx;
  EXPECT_GT(lx, 1.2 * lc) << "ls clean " << lc << " contaminated " << lx;
}

}  // namespace
}  // namespace spherecal
