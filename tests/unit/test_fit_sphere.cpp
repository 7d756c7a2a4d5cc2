// SPDX-License-Identifier: BSD-3-Clause
// The sphere fit (geometry/sphere_fit.h), the Tukey sphere model in PCL's RANSAC, and
// fitCloud's segmentation of a camera's view with a background plane, clutter and mixed
// pixels, against known truth; tolerances from the injected noise.
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>

#include "spherecal/profile/cloud_fit.h"
#include "spherecal/error.h"
#include "spherecal/geometry/sphere_fit.h"
#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"
#include "support/sphere_synth.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

/// The least-squares prediction of the centre's covariance at the true sphere for noise
/// N(0, sigma) along the view ray from the origin: each residual's sd is sigma |cos i| (i
/// between the ray and the surface normal), so (J^T J)^-1 (sum sigma_i^2 J_i J_i^T) (J^T J)^-1.
Eigen::Matrix3d predictedCentreCovariance(const std::vector<Eigen::Vector3d>& pts, const Sphere& truth,
                                          double sigma) {
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero(), M = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : pts) {
    const Eigen::Vector3d g = sphereResidualGradient(p, truth).head<3>();
    const double s = sigma * std::abs(g.dot(p.normalized()));
    JtJ += g * g.transpose();
    M += s * s * g * g.transpose();
  }
  const Eigen::Matrix3d inv = JtJ.inverse();
  return inv * M * inv;
}

TEST(SphereResidual, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 30);
  Sphere s;
  s.center = Eigen::Vector3d(10, -20, 600);
  s.r = 40;
  const double h = 1e-5;
  for (int k = 0; k < 50; ++k) {
    SCOPED_TRACE(k);
    const Eigen::Vector3d p = s.center + Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector4d g = sphereResidualGradient(p, s);
    for (int j = 0; j < 4; ++j) {
      Sphere a = s, b = s;
      if (j < 3) {
        a.center(j) += h;
        b.center(j) -= h;
      } else {
        a.r += h;
        b.r -= h;
      }
      const double fd = (sphereResiduals({p}, a)[0] - sphereResiduals({p}, b)[0]) / (2 * h);
      // central difference error ~ h^2 / |p - c| ~ 1e-12, rounding ~ 1e-16 * 600 / h ~ 1e-8
      EXPECT_NEAR(g(j), fd, 1e-7);
    }
  }
}

TEST(FitSphere, KnownTruthWithinTheNoisesPrediction) {
  const double R = 25, sigma = 0.3;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    Sphere truth;
    truth.center = Eigen::Vector3d(30, -15, 700);
    truth.r = R;
    const std::vector<Eigen::Vector3d> pts = test::sphereCap(truth.center, R, 2000, 70, sigma, rng);
    const Eigen::Matrix3d C = predictedCentreCovariance(pts, truth, sigma);
    SphereFitOptions o;
    o.fixed_radius = R;
    const SphereFit f = fitSphere(pts, fitSphereAlgebraic(pts), o);
    ASSERT_TRUE(f.converged);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(f.sphere.center(j), truth.center(j), 5 * std::sqrt(C(j, j))) << "axis " << j;
      // The reported covariance is the prediction within the biweight's efficiency (~5 %) and
      // the sampling of sigma (~1/sqrt(n)): a factor 1.5 either way is far outside both.
      EXPECT_GT(f.covariance(j, j), C(j, j) / 1.5);
      EXPECT_LT(f.covariance(j, j), C(j, j) * 1.5);
    }
    EXPECT_EQ(f.covariance(3, 3), 0.0);
    SphereFitOptions free_o;
    const SphereFit g = fitSphere(pts, f.sphere, free_o);
    EXPECT_NEAR(g.sphere.r, R, 5 * std::sqrt(g.covariance(3, 3)));
    EXPECT_GT(g.covariance(3, 3), 0.0);
  }
}

TEST(FitSphere, CentreRadiusDerivativeMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  const double R = 30;
  const std::vector<Eigen::Vector3d> pts = test::sphereCap(Eigen::Vector3d(10, -5, 500), R, 2000, 70, 0.2, rng);
  for (const bool robust : {false, true}) {
    SCOPED_TRACE(robust ? "biweight" : "least squares");
    SphereFitOptions o;
    o.fixed_radius = R;
    o.robust = robust;
    o.tolerance = 1e-13;
    // The derivative holds tau; so does this check: tau = tuning sigma_floor R, the floor above
    // the noise's MAD (0.2), so that tau moves only as R does (a share h / R). With tau from
    // the MAD of each refit the difference quotient reads ~0.3 % longer on this cap.
    o.sigma_floor = 2 * 0.2 / R;
    const SphereFit f = fitSphere(pts, fitSphereAlgebraic(pts), o);
    const double h = 1e-4 * R;
    SphereFitOptions up = o, down = o;
    up.fixed_radius = R + h;
    down.fixed_radius = R - h;
    const Eigen::Vector3d fd =
        (fitSphere(pts, f.sphere, up).sphere.center - fitSphere(pts, f.sphere, down).sphere.center) / (2 * h);
    // The refits' convergence (tolerance R each, over 2h), the central difference's h^2 term,
    // and for the biweight tau's share h / R (ten times it, of the derivative's length).
    const double tol = 2 * o.tolerance * R / (2 * h) + (h / R) * (h / R) +
                       (robust ? 10 * (h / R) * f.center_radius_derivative.norm() : 0.0);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(f.center_radius_derivative(j), fd(j), tol) << "axis " << j;
  }
}

TEST(FitSphere, CentreRadiusDerivativeIsAlongTheViewForACapAndZeroForTheWholeSphere) {
  std::mt19937 rng(12);
  const double R = 30;
  const int n = 4000;
  const Eigen::Vector3d c(0, 0, 600);
  for (const double alpha : {60.0, 75.0, 180.0}) {
    SCOPED_TRACE(alpha);
    const std::vector<Eigen::Vector3d> pts = test::sphereCap(c, R, n, alpha, 0.05, rng);
    SphereFitOptions o;
    o.fixed_radius = R;
    const SphereFit f = fitSphere(pts, fitSphereAlgebraic(pts), o);
    // Least squares on a cap uniform in cos(theta) up to alpha: dc/dR = -(sum u u^T)^-1 sum u,
    // i.e. m1 / m2 away from the viewer, m1 = E cos = (1 + cos a) / 2,
    // m2 = E cos^2 = (1 + cos a + cos^2 a) / 3; 0 for the whole sphere (m1 = 0).
    const double ca = std::cos(alpha * M_PI / 180.0);
    const double m1 = (1 + ca) / 2, m2 = (1 + ca + ca * ca) / 3;
    // Sample means of quantities bounded by 1: 5 sd is at most 5 / sqrt(n) of the ratio's
    // scale (1 / m2 for the sums).
    const double tol = 5 / std::sqrt(static_cast<double>(n)) / m2;
    EXPECT_NEAR(f.center_radius_derivative.z(), m1 / m2, tol);
    EXPECT_NEAR(f.center_radius_derivative.x(), 0.0, tol);
    EXPECT_NEAR(f.center_radius_derivative.y(), 0.0, tol);
  }
  SphereFitOptions free_o;
  const std::vector<Eigen::Vector3d> pts = test::sphereCap(c, R, 500, 70, 0.05, rng);
  EXPECT_EQ(fitSphere(pts, fitSphereAlgebraic(pts), free_o).center_radius_derivative, Eigen::Vector3d::Zero());
}

TEST(FitSphere, OutliersBeyondTauLeaveTheFitAlone) {
  std::mt19937 rng(7);
  Sphere truth;
  truth.center = Eigen::Vector3d(0, 0, 500);
  truth.r = 20;
  std::vector<Eigen::Vector3d> pts = test::sphereCap(truth.center, truth.r, 1000, 60, 0.0, rng);
  SphereFitOptions o;
  o.fixed_radius = truth.r;
  const SphereFit clean = fitSphere(pts, fitSphereAlgebraic(pts), o);
  for (int k = 0; k < 100; ++k) pts.push_back(pts[static_cast<std::size_t>(k)] * 0.98);  // 10 mm in front
  const SphereFit dirty = fitSphere(pts, clean.sphere, o);
  EXPECT_LT((dirty.sphere.center - truth.center).norm(), 1e-6 * truth.r);
  EXPECT_EQ(dirty.inliers, 1000u);
}

TEST(FitSphere, BadInputNamesTheCulprit) {
  std::vector<Eigen::Vector3d> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}};
  EXPECT_THROW(fitSphereAlgebraic(pts), DegenerateData);  // coplanar
  pts.push_back({0, 0, std::nan("")});
  try {
    fitSphereAlgebraic(pts);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("point 5 is not finite"));
  }
  Sphere s;
  s.r = 1;
  EXPECT_THROW(fitSphere({{1, 0, 0}, {0, 1, 0}}, s, {}), DegenerateData);
}

template <typename PointT>
class TukeySphereModel : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(TukeySphereModel, PointTypes);

TYPED_TEST(TukeySphereModel, FourPointsFarFromTheOriginGiveTheirSphere) {
  const Eigen::Vector3d c(120, -80, 1500);
  const double R = 37.5;
  const auto cloud = test::toCloud<TypeParam>({c + R * Eigen::Vector3d(1, 0, 0), c + R * Eigen::Vector3d(0, 1, 0),
                                               c + R * Eigen::Vector3d(0, 0, -1),
                                               c + R * Eigen::Vector3d(-0.6, 0, -0.8)});
  SampleConsensusModelTukeySphere<TypeParam> model(cloud);
  Eigen::VectorXf m;
  ASSERT_TRUE(model.computeModelCoefficients({0, 1, 2, 3}, m));
  // float coordinates at 1.5 m: rounding 6e-5 mm, amplified by the sample's conditioning.
  const double eps = 1e-7 * 1500 * 100;
  EXPECT_NEAR(m[0], c.x(), eps);
  EXPECT_NEAR(m[1], c.y(), eps);
  EXPECT_NEAR(m[2], c.z(), eps);
  EXPECT_NEAR(m[3], R, eps);
  model.setRadiusLimits(0.5 * R, 0.9 * R);
  EXPECT_FALSE(model.computeModelCoefficients({0, 1, 2, 3}, m));  // outside the limits
}

TYPED_TEST(TukeySphereModel, CoplanarAndCoincidentSamplesAreRejectedSilently) {
  const auto cloud = test::toCloud<TypeParam>({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 0, 0}});
  SampleConsensusModelTukeySphere<TypeParam> model(cloud);
  Eigen::VectorXf m;
  EXPECT_FALSE(model.computeModelCoefficients({0, 1, 2, 3}, m));
  EXPECT_FALSE(model.computeModelCoefficients({0, 1, 2, 4}, m));
}

TYPED_TEST(TukeySphereModel, RansacThenTukeyOptimizeFindsTheSphereAmongClutter) {
  std::mt19937 rng(11);
  const Eigen::Vector3d c(0, 10, 600);
  const double R = 20, sigma = 0.2;
  std::vector<Eigen::Vector3d> pts = test::sphereCap(c, R, 800, 70, sigma, rng);
  const std::vector<Eigen::Vector3d> sphere_pts = pts;
  std::uniform_real_distribution<double> u(-60, 60);
  for (int k = 0; k < 400; ++k) pts.push_back(c + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  const auto cloud = test::toCloud<TypeParam>(pts);
  auto model = pcl::make_shared<SampleConsensusModelTukeySphere<TypeParam>>(cloud);
  model->setRadiusLimits(0.85 * R, 1.15 * R);
  SphereFitOptions o;
  o.fixed_radius = R;
  model->setFitOptions(o);
  pcl::RandomSampleConsensus<TypeParam> ransac(model, 0.1 * R);
  ASSERT_TRUE(ransac.computeModel());
  pcl::Indices inliers;
  ransac.getInliers(inliers);
  Eigen::VectorXf coeffs, refined;
  ransac.getModelCoefficients(coeffs);
  TukeySphereDiagnostics d;
  model->setDiagnosticsSink(&d);
  model->optimizeModelCoefficients(inliers, coeffs, refined);
  ASSERT_TRUE(d.optimized) << d.reason;
  Sphere truth;
  truth.center = c;
  truth.r = R;
  const Eigen::Matrix3d C = predictedCentreCovariance(sphere_pts, truth, sigma);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(refined[j], c(j), 5 * std::sqrt(C(j, j)) + 1e-4 * 600);
  EXPECT_FLOAT_EQ(refined[3], static_cast<float>(R));
}

/// fitCloud of `pts` at R, its centre checked against the truth c within 5 sd of the
/// prediction from the sphere's own points `sphere` (noise sigma along the rays).
CloudFitResult fitSphereCloudNearTruth(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3d>& sphere,
                                       const Eigen::Vector3d& c, double R, double sigma) {
  CloudFitOptions o;
  o.sphere_radius = R;
  const CloudFitResult r = fitCloud(*test::toCloud<pcl::PointXYZ>(pts), o);
  Sphere truth;
  truth.center = c;
  truth.r = R;
  const Eigen::Matrix3d C = predictedCentreCovariance(sphere, truth, sigma);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.fit.sphere.center(j), c(j), 5 * std::sqrt(C(j, j))) << "axis " << j;
  return r;
}

TEST(FitCloud, FindsTheSphereBeforeABackgroundPlaneWithClutterAndMixedPixels) {
  const double R = 37.5, sigma = 0.5;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Eigen::Vector3d c(40, -30, 800);
    std::vector<Eigen::Vector3d> sphere = test::sphereCap(c, R, 3000, 75, sigma, rng);
    std::vector<Eigen::Vector3d> pts = sphere;
    const std::vector<Eigen::Vector3d> plane = test::backgroundPlane(1000, 40, -30, 400, 20000, c, R, sigma, rng);
    pts.insert(pts.end(), plane.begin(), plane.end());
    // Clutter: a box of random points away from the sphere, and a smaller ball (radius R/2).
    std::uniform_real_distribution<double> u(0, 60);
    for (int k = 0; k < 1500; ++k) pts.push_back(Eigen::Vector3d(-250 + u(rng), 100 + u(rng), 850 + u(rng)));
    const std::vector<Eigen::Vector3d> small = test::sphereCap({200, 150, 900}, R / 2, 800, 70, sigma, rng);
    pts.insert(pts.end(), small.begin(), small.end());
    // Mixed pixels: on rays grazing the silhouette, between the sphere's rim and the plane.
    std::uniform_real_distribution<double> phi(0, 2 * M_PI), t(0.1, 0.9);
    const Eigen::Vector3d axis = c.normalized();
    const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
    int mixed = 0;
    for (int k = 0; k < 200; ++k, ++mixed) {
      const double a = phi(rng);
      const double along = std::sqrt(c.squaredNorm() - R * R);  // the tangent ray's length to the rim
      const Eigen::Vector3d rim = c + R * (std::cos(a) * e1 + std::sin(a) * e2) * (along / c.norm()) -
                                  axis * (R * R / c.norm());
      const Eigen::Vector3d ray = rim.normalized();
      const double depth_plane = 1000 / ray.z();
      pts.push_back(ray * (rim.norm() + t(rng) * (depth_plane - rim.norm())));
    }
    const CloudFitResult r = fitSphereCloudNearTruth(pts, sphere, c, R, sigma);
    EXPECT_EQ(r.planes, 1);
    EXPECT_GT(r.plane_points, plane.size() * 9 / 10);
    EXPECT_GE(r.mixed_pixels, static_cast<std::size_t>(mixed) * 8 / 10);
    EXPECT_GE(r.clutter, 1500u);
    EXPECT_GT(r.fit.inliers, sphere.size() * 9 / 10);
    EXPECT_NEAR(r.free.sphere.r, R, 5 * std::sqrt(r.free.covariance(3, 3)));
    EXPECT_NEAR(r.cap_half_angle_deg, 75 * 0.95, 5);
    EXPECT_EQ(r.inliers.size(), r.fit.inliers);
  }
}

/// A ball whose front a plate slices: the plate's band holds a ring of the ball connected to
/// the plate, so the plate's removal leaves the ball as two pieces (its tip and its back
/// part), and a card that a sphere at the radius limit fits as a flat cap holds more RANSAC
/// inliers than either piece (the geometry of a real RGB-D scene where the ball sits in front
/// of a marker plate).
std::vector<Eigen::Vector3d> fitSphereSlicedBallScene(const Eigen::Vector3d& c, double R, double sigma,
                                                      std::mt19937& rng, std::vector<Eigen::Vector3d>* ball) {
  *ball = test::sphereCap(c, R, 3000, 75, sigma, rng);
  std::vector<Eigen::Vector3d> pts = *ball;
  std::normal_distribution<double> noise(0, sigma);
  std::uniform_real_distribution<double> u(-5 * R, 5 * R), v(0, 1.5 * R);
  const double plate = c.z() - 0.7 * R;                             // through the ball's front
  const double hole = std::sqrt(R * R - 0.49 * R * R) + 0.15 * R;  // a gap below the clusters' link
  for (int k = 0; k < 13000;) {
    const Eigen::Vector3d p(c.x() + u(rng), c.y() + u(rng), plate + noise(rng));
    if (std::hypot(p.x() - c.x(), p.y() - c.y()) < hole) continue;
    pts.push_back(p), ++k;
  }
  for (int k = 0; k < 3000; ++k)
    pts.push_back(Eigen::Vector3d(c.x() + 2.5 * R + v(rng), c.y() + v(rng), c.z() + 2.5 * R + noise(rng)));
  return pts;
}

TEST(FitCloud, ABallSlicedByAPlateIsFoundFromItsPieces) {
  const double R = 40, sigma = 0.5;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Eigen::Vector3d c(20, -10, 600);
    std::vector<Eigen::Vector3d> ball;
    const std::vector<Eigen::Vector3d> pts = fitSphereSlicedBallScene(c, R, sigma, rng, &ball);
    const CloudFitResult r = fitSphereCloudNearTruth(pts, ball, c, R, sigma);
    EXPECT_GE(r.clusters, 3u);  // the ball's two pieces and the card
    EXPECT_GT(r.fit.inliers, ball.size() * 9 / 10);
  }
}

TEST(FitCloud, APartialViewHasALargerCovarianceAlongTheView) {
  std::mt19937 rng(5);
  const double R = 25, sigma = 0.3;
  const Eigen::Vector3d c(0, 0, 600);
  CloudFitOptions o;
  o.sphere_radius = R;
  const CloudFitResult wide = fitCloud(*test::toCloud<pcl::PointXYZ>(test::sphereCap(c, R, 2000, 80, sigma, rng)), o);
  const CloudFitResult narrow = fitCloud(*test::toCloud<pcl::PointXYZ>(test::sphereCap(c, R, 2000, 25, sigma, rng)), o);
  EXPECT_LT(narrow.cap_half_angle_deg, 25.0);
  // At the certified radius the depth of the cap fixes the centre along the view; a narrow
  // cap fixes it poorly across the view, and the free radius poorly at all.
  EXPECT_GT(narrow.fit.covariance(0, 0), 2 * wide.fit.covariance(0, 0));
  EXPECT_GT(narrow.free.covariance(3, 3), 2 * wide.free.covariance(3, 3));
}

// fitCloud is defined in its header: a colour depth camera's PointXYZRGB cloud fits without
// PCL_NO_PRECOMPILE, as the same points in PointXYZ do (it failed to link before).
TEST(FitCloud, AnyPointTypeWithXYZFitsAsPointXYZ) {
  std::mt19937 rng(6);
  const std::vector<Eigen::Vector3d> pts = test::sphereCap(Eigen::Vector3d(0, 0, 600), 25, 2000, 60, 0.3, rng);
  CloudFitOptions o;
  o.sphere_radius = 25;
  const CloudFitResult a = fitCloud(*test::toCloud<pcl::PointXYZ>(pts), o);
  const CloudFitResult b = fitCloud(*test::toCloud<pcl::PointXYZRGB>(pts), o);
  EXPECT_EQ(a.fit.sphere.center, b.fit.sphere.center);
  EXPECT_EQ(a.inliers, b.inliers);
}

TEST(FitCloud, ACloudWithoutTheCertifiedSphereIsRefusedWithItsReason) {
  std::mt19937 rng(9);
  const Eigen::Vector3d c(0, 0, 700);
  CloudFitOptions o;
  o.sphere_radius = 40;
  // A ball of twice the radius: no sphere of the certified one.
  const auto big = test::toCloud<pcl::PointXYZ>(test::sphereCap(c, 80, 3000, 70, 0.3, rng));
  try {
    fitCloud(*big, o);
    FAIL() << "a ball of radius 80 was taken for one of 40";
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), HasSubstr("no sphere of radius 40 +- 15 %"));
  }
  // A wall only: the plane is removed and nothing is left that holds a sphere.
  const auto wall = test::toCloud<pcl::PointXYZ>(test::backgroundPlane(900, 0, 0, 300, 5000, c, 0, 0.3, rng));
  EXPECT_THROW(fitCloud(*wall, o), DegenerateData);
  pcl::PointCloud<pcl::PointXYZ> few;
  few.push_back(pcl::PointXYZ(0, 0, 1));
  try {
    fitCloud(few, o);
    FAIL();
  } catch (const DegenerateData& e) {
    EXPECT_THAT(e.what(), HasSubstr("too few points for a sphere: 1 finite point, need at least 30"));
  }
  o.sphere_radius = -1;
  EXPECT_THROW(fitCloud(few, o), InvalidOption);
}

// Every point the same: refused as that, not by a RANSAC or a threshold made 0 by the data.
TEST(FitCloud, CoincidentPointsAreRefusedAsNoSphere) {
  CloudFitOptions o;
  o.sphere_radius = 40;
  pcl::PointCloud<pcl::PointXYZ> same;
  for (int k = 0; k < 500; ++k) same.push_back(pcl::PointXYZ(1.5f, 2, 700));
  try {
    fitCloud(same, o);
    FAIL() << "500 coincident points fitted";
  } catch (const DegenerateData& e) {
    EXPECT_STREQ(e.what(), "all 500 points coincide at (1.5, 2, 700) mm: no sphere");
  }
}

}  // namespace
}  // namespace spherecal
