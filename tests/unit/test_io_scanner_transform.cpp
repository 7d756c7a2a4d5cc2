// SPDX-License-Identifier: BSD-3-Clause
// ScannerTransform (geometry/scanner_transform.h; tested with io, its YAML boundary): the
// kind is kept, the rigid accessor refuses an affine map, the 4x4 goes in and out bit for
// bit, apply is matrix x point, and fromMatrix checks a rigid claim.
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/geometry/scanner_transform.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;
using Kind = ScannerTransform::Kind;

constexpr double kEps = std::numeric_limits<double>::epsilon();
const double kMatrixNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Isometry3d randomRigid(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  T.translation() << 1000 * n(rng), 1000 * n(rng), 1000 * n(rng);
  return T;
}

/// A rigid+scale-like map, R diag(s_x, 1, s_z) + t, s a few 1e-3 off 1.
Eigen::Affine3d randomScaled(std::mt19937& rng, Eigen::Matrix3d* R = nullptr) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Isometry3d T = randomRigid(rng);
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  A.linear() = T.linear() * Eigen::Vector3d(1 + 3e-3 * n(rng), 1.0, 1 + 3e-3 * n(rng)).asDiagonal();
  A.translation() = T.translation();
  if (R) *R = T.linear();
  return A;
}

bool bitwiseEqual(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  for (int i = 0; i < 16; ++i)
    if (std::memcmp(a.data() + i, b.data() + i, sizeof(double)) != 0) return false;
  return true;
}

TEST(ScannerTransform, DefaultIsRigidIdentity) {
  const ScannerTransform T;
  EXPECT_TRUE(T.isRigid());
  EXPECT_EQ(T.kind(), Kind::Rigid);
  EXPECT_EQ(T.matrix(), Eigen::Matrix4d::Identity());
}

TEST(ScannerTransform, KindIsKept) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Eigen::Isometry3d T = randomRigid(rng);
    EXPECT_TRUE(ScannerTransform::rigid(T).isRigid());
    EXPECT_EQ(ScannerTransform::rigid(T).inverse().kind(), Kind::Rigid);
    // A rigid motion given as affine stays affine: the kind is what the caller said.
    EXPECT_EQ(ScannerTransform::affine(Eigen::Affine3d(T.matrix())).kind(), Kind::Affine);
    EXPECT_EQ(ScannerTransform::affine(randomScaled(rng)).inverse().kind(), Kind::Affine);
    EXPECT_EQ(ScannerTransform::fromMatrix(T.matrix(), Kind::Rigid, "t").kind(), Kind::Rigid);
    EXPECT_EQ(ScannerTransform::fromMatrix(T.matrix(), Kind::Affine, "t").kind(), Kind::Affine);
    ScannerTransform copy = ScannerTransform::affine(randomScaled(rng));
    copy = ScannerTransform::rigid(T);
    EXPECT_TRUE(copy.isRigid());
  }
  EXPECT_EQ(toString(Kind::Rigid), "rigid");
  EXPECT_EQ(toString(Kind::Affine), "affine");
}

TEST(ScannerTransform, RigidAccessorRefusesAffine) {
  std::mt19937 rng(7);
  const ScannerTransform A = ScannerTransform::affine(randomScaled(rng));
  try {
    (void)A.isometry();
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("affine"));
    EXPECT_THAT(e.what(), HasSubstr("rigidPart()"));
  }
  EXPECT_NO_THROW((void)A.asAffine());
  EXPECT_NO_THROW((void)A.rigidPart());
}

TEST(ScannerTransform, MatrixRoundTripIsExact) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Eigen::Isometry3d T = randomRigid(rng);
    const ScannerTransform R = ScannerTransform::rigid(T);
    EXPECT_TRUE(bitwiseEqual(R.matrix(), T.matrix()));
    EXPECT_TRUE(bitwiseEqual(R.isometry().matrix(), T.matrix()));
    EXPECT_TRUE(bitwiseEqual(R.asAffine().matrix(), T.matrix()));
    EXPECT_TRUE(bitwiseEqual(ScannerTransform::fromMatrix(R.matrix(), Kind::Rigid, "t").matrix(), T.matrix()));
    const Eigen::Affine3d M = randomScaled(rng);
    const ScannerTransform A = ScannerTransform::affine(M);
    EXPECT_TRUE(bitwiseEqual(A.matrix(), M.matrix()));
    EXPECT_TRUE(bitwiseEqual(A.asAffine().matrix(), M.matrix()));
    EXPECT_TRUE(bitwiseEqual(ScannerTransform::fromMatrix(A.matrix(), Kind::Affine, "t").matrix(), M.matrix()));
  }
  // Signed zero and a subnormal survive too.
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = -0.0;
  m(1, 3) = 4.9e-324;
  EXPECT_TRUE(bitwiseEqual(ScannerTransform::fromMatrix(m, Kind::Rigid, "t").matrix(), m));
  EXPECT_TRUE(std::signbit(ScannerTransform::fromMatrix(m, Kind::Affine, "t").matrix()(0, 3)));
}

TEST(ScannerTransform, ApplyIsMatrixTimesPoint) {
  std::normal_distribution<double> n(0, 100);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    for (const ScannerTransform& T :
         {ScannerTransform::rigid(randomRigid(rng)), ScannerTransform::affine(randomScaled(rng))}) {
      for (int k = 0; k < 20; ++k) {
        const Eigen::Vector3d c(n(rng), n(rng), n(rng));
        const Eigen::Vector3d want = (T.matrix() * c.homogeneous()).head<3>();
        // Both sum 4 products per row, maybe in another order: a few ulps of the terms.
        const Eigen::Vector3d terms =
            T.matrix().topLeftCorner<3, 3>().cwiseAbs() * c.cwiseAbs() + T.matrix().topRightCorner<3, 1>().cwiseAbs();
        const Eigen::Vector3d got = T.apply(c);
        for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(got(i) - want(i)), 8 * kEps * terms(i)) << i;
        const Eigen::Vector3d back = T.inverse().apply(got);
        EXPECT_LE((back - c).norm(), 1e3 * kEps * (c.norm() + T.matrix().topRightCorner<3, 1>().norm()));
      }
    }
  }
}

TEST(ScannerTransform, RigidPartOfScaledIsItsRotation) {
  // rigid+scale's R diag(s) + t: the polar factor is R, whatever the scale.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    Eigen::Matrix3d R;
    const Eigen::Affine3d M = randomScaled(rng, &R);
    const Eigen::Isometry3d P = ScannerTransform::affine(M).rigidPart();
    EXPECT_LT((P.linear() - R).cwiseAbs().maxCoeff(), 100 * kEps);
    EXPECT_EQ(P.translation(), M.translation());
  }
}

TEST(ScannerTransform, FromMatrixChecksARigidClaim) {
  std::mt19937 rng(3);
  const auto refused = [](const Eigen::Matrix4d& m, const std::string& what) {
    SCOPED_TRACE(what);
    try {
      (void)ScannerTransform::fromMatrix(m, Kind::Rigid, "cal.yaml: transform.matrix");
      ADD_FAILURE() << "no throw";
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), HasSubstr("cal.yaml: transform.matrix: expected a rigid motion"));
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  };
  refused(randomScaled(rng).matrix(), "max |R^T R - I|");
  Eigen::Matrix4d reflection = Eigen::Matrix4d::Identity();
  reflection(2, 2) = -1;
  refused(reflection, "|det R - 1| 2");
  Eigen::Matrix4d row = Eigen::Matrix4d::Identity();
  row(3, 0) = 1e-3;
  refused(row, "last row off by 0.001");
  // Within the tolerance: a rotation written with ~9 digits.
  Eigen::Matrix4d rounded = randomRigid(rng).matrix();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rounded(i, j) = std::round(rounded(i, j) * 1e9) / 1e9;
  EXPECT_NO_THROW((void)ScannerTransform::fromMatrix(rounded, Kind::Rigid, "t"));
  // Not finite: kept for the consumers' finiteness checks.
  Eigen::Matrix4d nan = Eigen::Matrix4d::Identity();
  nan(0, 3) = kMatrixNaN;
  EXPECT_FALSE(ScannerTransform::fromMatrix(nan, Kind::Rigid, "t").matrix().allFinite());
  // An affine claim takes any numbers.
  EXPECT_NO_THROW((void)ScannerTransform::fromMatrix(reflection, Kind::Affine, "t"));
}

}  // namespace
}  // namespace spherecal
