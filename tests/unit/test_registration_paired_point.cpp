// SPDX-License-Identifier: BSD-3-Clause
// Paired-point estimators: Eigen core (paired_point.h) and the PCL-shaped classes.
#include <gtest/gtest.h>
#include <pcl/point_types.h>

#include <cmath>
#include <limits>
#include <random>

#include "spherecal/error.h"
#include "spherecal/registration/paired_point.h"
#include "spherecal/registration/pose_spread.h"
#include "spherecal/registration/transformation_estimation_paired.h"
#include "support/error_of.h"

namespace {

using spherecal::PairedModel;

// Exact data in a ~500 mm volume: double rounding leaves ~1e-16 relative per operation;
// the solves amplify it by the condition of the point spread (< 1e3 here).
constexpr double kPairedExactRel = 1e-10;

Eigen::Matrix4d randomRigid(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = q.toRotationMatrix();
  m.topRightCorner<3, 1>() << 500 * n(rng), 500 * n(rng), 500 * n(rng);
  return m;
}

Eigen::Matrix3Xd randomPoints(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(-100, 100);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) << u(rng), u(rng), 200 + u(rng);
  return p;
}

Eigen::Matrix3Xd apply(const Eigen::Matrix4d& m, const Eigen::Matrix3Xd& p) {
  return (m.topLeftCorner<3, 3>() * p).colwise() + Eigen::Vector3d(m.topRightCorner<3, 1>());
}

double relErr(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a - b).norm() / b.norm();
}

TEST(PairedPoint, AffineRecoversExactAffine) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    Eigen::Matrix4d m = randomRigid(rng);
    std::normal_distribution<double> n(0, 0.05);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) += n(rng);  // a general affine map
    const Eigen::Matrix3Xd s = randomPoints(rng, 10);
    const Eigen::Matrix4d est =
        spherecal::estimateAffineWeighted(s, apply(m, s), Eigen::VectorXd::Ones(10));
    EXPECT_LT(relErr(est, m), kPairedExactRel);
  }
}

TEST(PairedPoint, RigidRecoversExactRigidWithProperRotation) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Eigen::Matrix4d m = randomRigid(rng);
    const Eigen::Matrix3Xd s = randomPoints(rng, 6);
    const Eigen::Matrix4d est =
        spherecal::estimateRigidWeighted(s, apply(m, s), Eigen::VectorXd::Ones(6));
    EXPECT_LT(relErr(est, m), kPairedExactRel);
    EXPECT_NEAR((est.topLeftCorner<3, 3>().determinant()), 1.0, kPairedExactRel);
  }
}

TEST(PairedPoint, RigidNeverReturnsReflection) {
  // Target = mirror image of the source: the unconstrained SVD optimum is a reflection.
  std::mt19937 rng(7);
  const Eigen::Matrix3Xd s = randomPoints(rng, 8);
  Eigen::Matrix3Xd t = s;
  t.row(1) *= -1;
  const Eigen::Matrix4d est = spherecal::estimateRigidWeighted(s, t, Eigen::VectorXd::Ones(8));
  const Eigen::Matrix3d R = est.topLeftCorner<3, 3>();
  EXPECT_NEAR(R.determinant(), 1.0, kPairedExactRel);
  EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), kPairedExactRel);
}

TEST(PairedPoint, ZeroWeightIgnoresOutlierAndWeightScaleDoesNotMatter) {
  for (const PairedModel model : {PairedModel::Affine, PairedModel::Rigid}) {
    SCOPED_TRACE(spherecal::toString(model));
    std::mt19937 rng(3);
    const Eigen::Matrix4d m = randomRigid(rng);
    const Eigen::Matrix3Xd s = randomPoints(rng, 9);
    Eigen::Matrix3Xd t = apply(m, s);
    t.col(4) += Eigen::Vector3d(50, -20, 30);
    Eigen::VectorXd w = Eigen::VectorXd::Ones(9);
    w(4) = 0;
    const Eigen::Matrix4d a = spherecal::estimatePaired(model, s, t, w);
    EXPECT_LT(relErr(a, m), kPairedExactRel);
    std::uniform_real_distribution<double> u(0.5, 2);
    for (int i = 0; i < 9; ++i) w(i) *= u(rng);
    const Eigen::Matrix4d b = spherecal::estimatePaired(model, s, t, w);
    const Eigen::Matrix4d c = spherecal::estimatePaired(model, s, t, 1e3 * w);
    EXPECT_LT(relErr(b, m), kPairedExactRel);
    EXPECT_LT(relErr(c, b), kPairedExactRel);
  }
}

TEST(PairedPoint, WeightedRigidMatchesDuplicatedPoints) {
  // Weight 3 on a pair is the same as three copies of it (noisy data, so it matters).
  std::mt19937 rng(11);
  const Eigen::Matrix4d m = randomRigid(rng);
  const Eigen::Matrix3Xd s = randomPoints(rng, 6);
  Eigen::Matrix3Xd t = apply(m, s);
  std::normal_distribution<double> n(0, 1.0);
  for (int i = 0; i < 6; ++i) t.col(i) += Eigen::Vector3d(n(rng), n(rng), n(rng));
  Eigen::VectorXd w = Eigen::VectorXd::Ones(6);
  w(2) = 3;
  Eigen::Matrix3Xd s2(3, 8), t2(3, 8);
  s2 << s, s.col(2), s.col(2);
  t2 << t, t.col(2), t.col(2);
  for (const PairedModel model : {PairedModel::Affine, PairedModel::Rigid}) {
    SCOPED_TRACE(spherecal::toString(model));
    EXPECT_LT(relErr(spherecal::estimatePaired(model, s, t, w),
                     spherecal::estimatePaired(model, s2, t2, Eigen::VectorXd::Ones(8))),
              kPairedExactRel);
  }
}

TEST(PairedPoint, BadInputThrowsNamingCulprit) {
  std::mt19937 rng(5);
  const Eigen::Matrix3Xd s = randomPoints(rng, 5);
  const Eigen::Matrix3Xd t = s;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(5);
  try {
    spherecal::estimateRigidWeighted(s, t.leftCols(4), w);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("source has 5 points, target 4"), std::string::npos)
        << e.what();
  }
  try {
    spherecal::estimateAffineWeighted(s, t, w.head(3));
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("3 weights for 5"), std::string::npos) << e.what();
  }
  w(3) = -0.5;
  try {
    spherecal::estimateRigidWeighted(s, t, w);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("weight 3 is -0.5"), std::string::npos) << e.what();
  }
  w(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(spherecal::estimateRigidWeighted(s, t, w), spherecal::InvalidInput);
  EXPECT_THROW(spherecal::estimateAffineWeighted(s, t, Eigen::VectorXd::Zero(5)),
               spherecal::InvalidInput);
  Eigen::Matrix3Xd bad = s;
  bad(1, 2) = std::numeric_limits<double>::infinity();
  try {
    spherecal::estimateAffineWeighted(bad, t, Eigen::VectorXd::Ones(5));
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("source point 2"), std::string::npos) << e.what();
  }
}

TEST(PairedPoint, DegenerateSpreadThrows) {
  std::mt19937 rng(9);
  Eigen::Matrix3Xd plane = randomPoints(rng, 6);
  plane.row(2).setConstant(200);  // coplanar: affine undetermined, rigid fine
  const Eigen::Matrix4d m = randomRigid(rng);
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(6);
  try {
    spherecal::estimateAffineWeighted(plane, apply(m, plane), w);
    FAIL() << "no throw";
  } catch (const spherecal::DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("coplanar"), std::string::npos) << e.what();
  }
  EXPECT_LT(relErr(spherecal::estimateRigidWeighted(plane, apply(m, plane), w), m), kPairedExactRel);
  Eigen::Matrix3Xd line(3, 5);
  for (int i = 0; i < 5; ++i) line.col(i) = Eigen::Vector3d(1, 2, 3) * i;
  try {
    spherecal::estimateRigidWeighted(line, line, Eigen::VectorXd::Ones(5));
    FAIL() << "no throw";
  } catch (const spherecal::DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
  // Only 3 positive weights: too few for the affine fit.
  Eigen::VectorXd w3 = w;
  w3.tail(3).setZero();
  const Eigen::Matrix3Xd s = randomPoints(rng, 6);
  try {
    spherecal::estimateAffineWeighted(s, s, w3);
    FAIL() << "no throw";
  } catch (const spherecal::DegenerateData& e) {
    EXPECT_NE(std::string(e.what()).find("3 point pairs with positive weight, need at least 4"),
              std::string::npos)
        << e.what();
  }
  // No pairs at all are too few pairs too (they threw InvalidInput "all 0 weights are zero",
  // which a caller catching the documented DegenerateData missed: an embedding review).
  const Eigen::Matrix3Xd none(3, 0);
  for (const bool affine : {false, true}) {
    try {
      affine ? spherecal::estimateAffineWeighted(none, none, Eigen::VectorXd()) : spherecal::estimateRigidWeighted(none, none, Eigen::VectorXd());
      FAIL() << "no throw";
    } catch (const spherecal::DegenerateData& e) {
      EXPECT_NE(std::string(e.what()).find("estimation: no point pairs, need at least 3 (rigid) or 4 (affine)"),
                std::string::npos)
          << e.what();
    }
  }
}

// The words the solve and check share (pose_spread.h).
TEST(RotationDegeneracy, TellsTheSpreadFromItsBoundAndNamesTheFrame) {
  // The rotation degeneracy read "RMS spread 1 deg < 1 deg" just under the bound (a review).
  spherecal::RotationSpread rs;
  rs.spread_deg = Eigen::Vector3d(0.9996, 0.9996, 0.9996);
  EXPECT_NE(spherecal::rotationDegeneracy(rs, 1.0, "flange").find("(RMS spread 0.9996 deg < 1 deg)"), std::string::npos)
      << spherecal::rotationDegeneracy(rs, 1.0, "flange");
  rs.spread_deg = Eigen::Vector3d(0.5, 30, 40);
  EXPECT_NE(spherecal::rotationDegeneracy(rs, 1.0, "TCP of UTOOL 4").find("in the TCP of UTOOL 4 frame; spread about other axes 0.5 "
                                                                "deg < 1 deg)"),
            std::string::npos);
  rs.spread_deg = Eigen::Vector3d(2, 30, 40);
  EXPECT_EQ(spherecal::rotationDegeneracy(rs, 1.0, "flange"), "");
}

TEST(PaperReweight, Equation12And13) {
  // e = (1, 2, 3, 10): mean 4, threshold 8; w = (7/8, 6/8, 5/8, 0) normalised to sum 4.
  Eigen::VectorXd e(4);
  e << 1, 2, 3, 10;
  double thr = 0;
  const Eigen::VectorXd w = spherecal::paperReweight(e, Eigen::VectorXd::Ones(4), 0, &thr);
  EXPECT_DOUBLE_EQ(thr, 8.0);
  EXPECT_DOUBLE_EQ(w(3), 0.0);
  EXPECT_NEAR(w.sum(), 4.0, 1e-14);
  EXPECT_NEAR(w(0) / w(1), 7.0 / 6.0, 1e-14);
  EXPECT_NEAR(w(1) / w(2), 6.0 / 5.0, 1e-14);
  // Exactly at the threshold: weight 0 (eq. 12 uses e_i >= 2 e_mean for the zero branch).
  Eigen::VectorXd e2(3);
  e2 << 0, 0, 3;  // mean 1, threshold 2 < 3; and (0, 1, 2): mean 1, e = 2 at threshold
  Eigen::VectorXd e3(3);
  e3 << 0, 1, 2;
  EXPECT_DOUBLE_EQ(spherecal::paperReweight(e3, Eigen::VectorXd::Ones(3))(2), 0.0);
  // A pair excluded by the prior stays excluded and does not enter the mean.
  Eigen::VectorXd prior = Eigen::VectorXd::Ones(3);
  prior(2) = 0;
  const Eigen::VectorXd w2 = spherecal::paperReweight(e2, prior, 0, &thr);
  EXPECT_DOUBLE_EQ(thr, 0.0);  // mean of (0, 0)
  EXPECT_DOUBLE_EQ(w2(2), 0.0);
  EXPECT_NEAR(w2.sum(), 2.0, 1e-14);
}

TEST(Reweighted, RejectsGrossOutliersAndConverges) {
  for (const PairedModel model : {PairedModel::Affine, PairedModel::Rigid}) {
    for (unsigned seed = 1; seed <= 5; ++seed) {
      SCOPED_TRACE(spherecal::toString(model) + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const Eigen::Matrix4d m = randomRigid(rng);
      const int n = 20;
      const Eigen::Matrix3Xd s = randomPoints(rng, n);
      Eigen::Matrix3Xd t = apply(m, s);
      const double sigma = 0.05;
      std::normal_distribution<double> noise(0, sigma);
      for (int i = 0; i < n; ++i) t.col(i) += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      t.col(3) += Eigen::Vector3d(20, 0, 0);
      t.col(11) += Eigen::Vector3d(0, -15, 10);
      const spherecal::ReweightResult r =
          spherecal::estimateReweighted(s, t, Eigen::VectorXd::Ones(n), model);
      EXPECT_TRUE(r.converged);
      EXPECT_EQ(r.weights(3), 0.0);
      EXPECT_EQ(r.weights(11), 0.0);
      EXPECT_NEAR(r.weights.sum(), n, 1e-9);
      // The inlier residuals then fit the noise: 3-D error per pair ~ sigma sqrt(3);
      // a residual of 5 sigma sqrt(3) on an inlier would mean the outliers still pull.
      for (int i = 0; i < n; ++i) {
        if (i == 3 || i == 11) continue;
        EXPECT_LT(r.residuals(i), 5 * sigma * std::sqrt(3.0)) << i;
      }
      // Fixed point: one more reweighting leaves the weights unchanged.
      const Eigen::VectorXd again = spherecal::paperReweight(r.residuals, Eigen::VectorXd::Ones(n),
                                                             1e-12 * (1 + t.cwiseAbs().maxCoeff()));
      EXPECT_LT((again - r.weights).cwiseAbs().maxCoeff(), 1e-9 * 10);
    }
  }
}

TEST(Reweighted, ExactDataKeepsAllWeights) {
  std::mt19937 rng(2);
  const Eigen::Matrix4d m = randomRigid(rng);
  const Eigen::Matrix3Xd s = randomPoints(rng, 12);
  const spherecal::ReweightResult r =
      spherecal::estimateReweighted(s, apply(m, s), Eigen::VectorXd::Ones(12), PairedModel::Affine);
  EXPECT_LT(relErr(r.matrix, m), kPairedExactRel);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ((r.weights.array() > 0).count(), 12);
}

// --- the PCL-shaped classes, over both point types ---------------------------------------

template <typename PointT>
class PclEstimators : public ::testing::Test {};
using PointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(PclEstimators, PointTypes);

template <typename PointT>
pcl::PointCloud<PointT> toCloud(const Eigen::Matrix3Xd& p) {
  pcl::PointCloud<PointT> c;
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    PointT q;
    q.x = static_cast<float>(p(0, i));
    q.y = static_cast<float>(p(1, i));
    q.z = static_cast<float>(p(2, i));
    c.push_back(q);
  }
  return c;
}

TYPED_TEST(PclEstimators, AllOverloadsAgreeAndHonourWeights) {
  using P = TypeParam;
  std::mt19937 rng(4);
  const Eigen::Matrix4d m = randomRigid(rng);
  const int n = 8;
  const Eigen::Matrix3Xd s = randomPoints(rng, n);
  Eigen::Matrix3Xd t = apply(m, s);
  t.col(5) += Eigen::Vector3d(40, 0, 0);  // excluded below by weight / index
  const auto cs = toCloud<P>(s);
  const auto ct = toCloud<P>(t);
  // Points are stored in float: ~6e-8 relative on 500 mm coordinates.
  const double tol = 1e-5;

  spherecal::TransformationEstimationWeightedRigid<P, P, double> rigid;
  spherecal::TransformationEstimationAffine<P, P, double> affine;
  spherecal::TransformationEstimationReweighted<P, P, double> rew(PairedModel::Rigid);
  for (const spherecal::TransformationEstimationPaired<P, P, double>* est :
       std::vector<const spherecal::TransformationEstimationPaired<P, P, double>*>{&rigid, &affine,
                                                                                   &rew}) {
    std::vector<double> w(n, 1.0);
    w[5] = 0;
    Eigen::Matrix4d a, b, c, d;
    est->estimateRigidTransformation(cs, ct, w, a);
    pcl::Indices idx{0, 1, 2, 3, 4, 6, 7};
    est->estimateRigidTransformation(cs, idx, ct, idx, b);
    pcl::Correspondences corr;
    for (int i = 0; i < n; ++i) {
      pcl::Correspondence k(i, i, 0.f);
      k.weight = i == 5 ? 0.f : 2.f;
      corr.push_back(k);
    }
    est->estimateRigidTransformation(cs, ct, corr, c);
    pcl::PointCloud<P> ct_sub;
    for (int i : idx) ct_sub.push_back(ct[i]);
    est->estimateRigidTransformation(cs, idx, ct_sub, d);
    EXPECT_LT(relErr(a, m), tol);
    EXPECT_LT(relErr(b, m), tol);
    EXPECT_LT(relErr(c, m), tol);
    EXPECT_LT(relErr(d, m), tol);
  }
  // Unweighted overload on all points: the reweighted estimator rejects the outlier itself.
  const Eigen::Matrix3Xd s20 = randomPoints(rng, 20);
  Eigen::Matrix3Xd t20 = apply(m, s20);
  t20.col(7) += Eigen::Vector3d(0, 40, 0);
  Eigen::Matrix4f f;
  spherecal::TransformationEstimationReweighted<P, P> rew_f(PairedModel::Affine);
  rew_f.estimateRigidTransformation(toCloud<P>(s20), toCloud<P>(t20), f);
  EXPECT_LT(relErr(f.cast<double>(), m), tol);
}

TYPED_TEST(PclEstimators, BadInputThrowsAndLeavesMatrix) {
  using P = TypeParam;
  std::mt19937 rng(6);
  const auto cs = toCloud<P>(randomPoints(rng, 6));
  const auto ct = toCloud<P>(randomPoints(rng, 5));
  spherecal::TransformationEstimationWeightedRigid<P, P> est;
  Eigen::Matrix4f out = Eigen::Matrix4f::Constant(7.f);
  try {
    est.estimateRigidTransformation(cs, ct, out);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("source has 6 points, target 5"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(out, Eigen::Matrix4f::Constant(7.f));
  pcl::Indices bad{0, 1, 9};
  try {
    est.estimateRigidTransformation(cs, bad, ct, bad, out);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("source index 2 is 9"), std::string::npos) << e.what();
  }
  const auto ct6 = toCloud<P>(randomPoints(rng, 6));
  std::vector<double> w(6, 1.0);
  w[1] = -1;
  try {
    est.estimateRigidTransformation(cs, ct6, w, out);
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("weight 1 is -1"), std::string::npos) << e.what();
  }
  spherecal::TransformationEstimationReweighted<P, P> rew;
  spherecal::ReweightOptions o;
  o.max_iterations = -1;
  EXPECT_EQ(spherecal::test::optionFieldOf([&] { rew.setOptions(o); }), "max_iterations");
  o.max_iterations = 5;
  o.tolerance = std::nan("");
  EXPECT_EQ(spherecal::test::optionFieldOf([&] { rew.setOptions(o); }), "tolerance");
  o.tolerance = 1e-9;
  EXPECT_EQ(spherecal::test::optionFieldOf([&] { rew.setOptions(o); }), "(accepted)");
}

// The hand-eye solves go through the estimators' value API (hand_eye_estimators.h): it must
// be the Eigen core bit for bit, also on robot-frame coordinates (~1500 mm), where the PCL
// overrides' float point storage would not be (the reason the solves do not use them).
TEST(PclEstimators, ValueApiIsTheEigenCoreBitForBitAtRobotScale) {
  std::mt19937 rng(11);
  const Eigen::Matrix4d m = randomRigid(rng);
  const int n = 12;
  const Eigen::Matrix3Xd s = randomPoints(rng, n);
  Eigen::Matrix3Xd t = apply(m, s);
  t.colwise() += Eigen::Vector3d(1500, -700, 900);
  std::normal_distribution<double> noise(0, 0.05);
  for (Eigen::Index i = 0; i < t.size(); ++i) t(i) += noise(rng);
  t(0, 3) += 4;  // one outlier for the reweighting
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  using P = pcl::PointXYZ;
  const Eigen::Matrix4d affine =
      spherecal::TransformationEstimationAffine<P, P, double>().estimate(s, t, w);
  EXPECT_TRUE(affine == spherecal::estimateAffineWeighted(s, t, w));
  const Eigen::Matrix4d rigid =
      spherecal::TransformationEstimationWeightedRigid<P, P, double>().estimate(s, t, w);
  EXPECT_TRUE(rigid == spherecal::estimateRigidWeighted(s, t, w));
  const spherecal::ReweightResult a =
      spherecal::TransformationEstimationReweighted<P, P, double>(PairedModel::Affine)
          .estimateReweighted(s, t, w);
  const spherecal::ReweightResult b = spherecal::estimateReweighted(s, t, w, PairedModel::Affine);
  EXPECT_TRUE(a.matrix == b.matrix);
  EXPECT_TRUE(a.weights == b.weights);
  EXPECT_EQ(a.iterations, b.iterations);
  // Through float points the same fit moves: storage rounding at 1500 mm is ~6e-5 mm.
  Eigen::Matrix4d via_cloud;
  spherecal::TransformationEstimationAffine<P, P, double>().estimateRigidTransformation(
      toCloud<P>(s), toCloud<P>(t), via_cloud);
  EXPECT_FALSE(via_cloud == affine);
}

}  // namespace
