// SPDX-License-Identifier: BSD-3-Clause
// Robot pose conventions of formats.md: hand-derived matrices, independent compositions,
// round trips, gimbal lock, aliases and bad values.
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"  // kPi
#include "spherecal/io/poses.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

// Each conversion is a handful of trig calls and 3x3 products: errors of a few hundred ulp
// at most on unit-magnitude entries.
constexpr double kPoseTol = 500 * std::numeric_limits<double>::epsilon();
// Range checks on angles in degrees: pi/2 converted to degrees may round past 90.
constexpr double kDegTol = 180 * kPoseTol;

double maxAbsDiff(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

Eigen::Matrix3d aa(double deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(deg * kPi / 180.0, axis).toRotationMatrix();
}
const Eigen::Vector3d kX = Eigen::Vector3d::UnitX();
const Eigen::Vector3d kY = Eigen::Vector3d::UnitY();
const Eigen::Vector3d kZ = Eigen::Vector3d::UnitZ();

// Written out by hand: a +90 degree turn about each axis (right-handed, column vectors).
Eigen::Matrix3d handRx90() {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return m;
}
Eigen::Matrix3d handRy90() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, 0, 1, 0, -1, 0, 0;
  return m;
}
Eigen::Matrix3d handRz90() {
  Eigen::Matrix3d m;
  m << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  return m;
}

Eigen::Matrix3d randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

TEST(PoseConventions, NamesAndAliases) {
  EXPECT_EQ(parsePoseConvention("abb", "m"), PoseConvention::Quaternion);
  EXPECT_EQ(parsePoseConvention("quaternion", "m"), PoseConvention::Quaternion);
  EXPECT_EQ(parsePoseConvention("yaskawa", "m"), PoseConvention::Fanuc);
  EXPECT_EQ(parsePoseConvention("fanuc", "m"), PoseConvention::Fanuc);
  for (PoseConvention c : allPoseConventions()) {
    SCOPED_TRACE(toString(c));
    EXPECT_EQ(parsePoseConvention(toString(c), "m"), c);
  }
  EXPECT_EQ(allPoseConventions().size(), 7u);
  EXPECT_EQ(toString(PoseConvention::QuaternionXyzw), "quaternion-xyzw");
  try {
    parsePoseConvention("Kuka", "dataset.yaml: poses.convention");
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("dataset.yaml: poses.convention"));
    EXPECT_THAT(e.what(), HasSubstr("'Kuka'"));
  }
}

TEST(PoseConventions, Columns) {
  using V = std::vector<std::string>;
  EXPECT_EQ(rotationColumns(PoseConvention::Quaternion), (V{"qw", "qx", "qy", "qz"}));
  EXPECT_EQ(rotationColumns(PoseConvention::QuaternionXyzw), (V{"qx", "qy", "qz", "qw"}));
  EXPECT_EQ(rotationColumns(PoseConvention::Kuka), (V{"a", "b", "c"}));
  EXPECT_EQ(rotationColumns(PoseConvention::Fanuc), (V{"w", "p", "r"}));
  EXPECT_EQ(rotationColumns(PoseConvention::Staubli), (V{"rx", "ry", "rz"}));
  EXPECT_EQ(rotationColumns(PoseConvention::Ur), (V{"rx", "ry", "rz"}));
  EXPECT_EQ(rotationColumns(PoseConvention::Matrix),
            (V{"r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"}));
}

TEST(PoseConventions, SingleAxisHandDerived) {
  const double s = std::sqrt(0.5);
  struct Case {
    PoseConvention c;
    std::vector<double> v;
    Eigen::Matrix3d expected;
    const char* name;
  };
  const std::vector<Case> cases = {
      {PoseConvention::Quaternion, {s, 0, 0, s}, handRz90(), "quat z"},
      {PoseConvention::Quaternion, {s, s, 0, 0}, handRx90(), "quat x"},
      {PoseConvention::QuaternionXyzw, {0, s, 0, s}, handRy90(), "xyzw y"},
      {PoseConvention::QuaternionXyzw, {0, 0, s, s}, handRz90(), "xyzw z"},
      {PoseConvention::Kuka, {90, 0, 0}, handRz90(), "kuka a"},
      {PoseConvention::Kuka, {0, 90, 0}, handRy90(), "kuka b"},
      {PoseConvention::Kuka, {0, 0, 90}, handRx90(), "kuka c"},
      {PoseConvention::Fanuc, {90, 0, 0}, handRx90(), "fanuc w"},
      {PoseConvention::Fanuc, {0, 90, 0}, handRy90(), "fanuc p"},
      {PoseConvention::Fanuc, {0, 0, 90}, handRz90(), "fanuc r"},
      {PoseConvention::Staubli, {90, 0, 0}, handRx90(), "staubli rx"},
      {PoseConvention::Staubli, {0, 90, 0}, handRy90(), "staubli ry"},
      {PoseConvention::Staubli, {0, 0, 90}, handRz90(), "staubli rz"},
      {PoseConvention::Ur, {kPi / 2, 0, 0}, handRx90(), "ur x"},
      {PoseConvention::Ur, {0, kPi / 2, 0}, handRy90(), "ur y"},
      {PoseConvention::Ur, {0, 0, kPi / 2}, handRz90(), "ur z"},
      {PoseConvention::Matrix, {0, -1, 0, 1, 0, 0, 0, 0, 1}, handRz90(), "matrix z"},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    EXPECT_LT(maxAbsDiff(rotationFromValues(k.c, k.v), k.expected), kPoseTol);
  }
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Ur, {0, 0, 0}),
                       Eigen::Matrix3d::Identity()), kPoseTol);
}

// Compositions computed independently with Eigen::AngleAxis products; the order matters,
// so a swapped convention fails these.
TEST(PoseConventions, ComposedAgainstAngleAxis) {
  const double a = 30, b = -20, c = 110;
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Kuka, {a, b, c}),
                       aa(a, kZ) * aa(b, kY) * aa(c, kX)), kPoseTol);
  // fanuc columns w, p, r: R = Rz(r) Ry(p) Rx(w)
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Fanuc, {a, b, c}),
                       aa(c, kZ) * aa(b, kY) * aa(a, kX)), kPoseTol);
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Staubli, {a, b, c}),
                       aa(a, kX) * aa(b, kY) * aa(c, kZ)), kPoseTol);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  const double angle = 2.1;
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const Eigen::Vector3d rv = angle * axis;
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Ur, {rv.x(), rv.y(), rv.z()}), expected), kPoseTol);
  const Eigen::Quaterniond q(expected);
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Quaternion, {q.w(), q.x(), q.y(), q.z()}), expected), kPoseTol);
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::QuaternionXyzw, {q.x(), q.y(), q.z(), q.w()}), expected), kPoseTol);
  // -q is the same rotation
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Quaternion, {-q.w(), -q.x(), -q.y(), -q.z()}), expected), kPoseTol);
  // The kuka and staubli orders differ for the same numbers.
  EXPECT_GT(maxAbsDiff(rotationFromValues(PoseConvention::Kuka, {a, b, c}),
                       rotationFromValues(PoseConvention::Staubli, {a, b, c})), 0.1);
}

TEST(PoseConventions, RoundTripRandom) {
  for (unsigned seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Matrix3d r = randomRotation(rng);
      for (PoseConvention c : allPoseConventions()) {
        SCOPED_TRACE("seed " + std::to_string(seed) + " i " + std::to_string(i) + " " + toString(c));
        const std::vector<double> v = rotationToValues(c, r);
        ASSERT_EQ(v.size(), rotationColumns(c).size());
        EXPECT_LT(maxAbsDiff(rotationFromValues(c, v), r), kPoseTol);
      }
      // Euler ranges: middle angle within [-90, 90], others within [-180, 180].
      for (PoseConvention c : {PoseConvention::Kuka, PoseConvention::Fanuc, PoseConvention::Staubli}) {
        const std::vector<double> v = rotationToValues(c, r);
        EXPECT_LE(std::abs(v[1]), 90.0 + kDegTol);
        EXPECT_LE(std::abs(v[0]), 180.0 + kDegTol);
        EXPECT_LE(std::abs(v[2]), 180.0 + kDegTol);
      }
      const std::vector<double> q = rotationToValues(PoseConvention::Quaternion, r);
      EXPECT_GE(q[0], 0.0);
      const std::vector<double> rv = rotationToValues(PoseConvention::Ur, r);
      EXPECT_LE(Eigen::Vector3d(rv[0], rv[1], rv[2]).norm(), kPi + kPoseTol);
    }
  }
}

TEST(PoseConventions, RoundTripSmallAndHalfTurn) {
  for (PoseConvention c : allPoseConventions()) {
    SCOPED_TRACE(toString(c));
    for (const Eigen::Matrix3d& r :
         {Eigen::Matrix3d(Eigen::Matrix3d::Identity()), aa(1e-9, Eigen::Vector3d(1, 2, 3).normalized()),
          aa(180, kX), aa(180, kY), aa(180, kZ), aa(180, Eigen::Vector3d(1, 1, 0).normalized()),
          aa(-179.9999, Eigen::Vector3d(0, 1, 1).normalized())}) {
      EXPECT_LT(maxAbsDiff(rotationFromValues(c, rotationToValues(c, r)), r), kPoseTol);
    }
  }
}

TEST(PoseConventions, GimbalLock) {
  for (double middle : {90.0, -90.0, 90.0 - 1e-7, -90.0 + 1e-9, 90.0 + 1e-8}) {
    for (double first : {0.0, 37.0, -150.0, 180.0}) {
      for (double third : {0.0, 12.0, -95.0}) {
        SCOPED_TRACE(std::to_string(first) + " " + std::to_string(middle) + " " + std::to_string(third));
        const Eigen::Matrix3d zyx = aa(first, kZ) * aa(middle, kY) * aa(third, kX);
        const Eigen::Matrix3d xyz = aa(first, kX) * aa(middle, kY) * aa(third, kZ);
        for (PoseConvention c : {PoseConvention::Kuka, PoseConvention::Fanuc}) {
          const std::vector<double> v = rotationToValues(c, zyx);
          for (double x : v) EXPECT_TRUE(std::isfinite(x));
          EXPECT_LE(std::abs(v[1]), 90.0 + kDegTol);
          EXPECT_LT(maxAbsDiff(rotationFromValues(c, v), zyx), kPoseTol);
        }
        const std::vector<double> v = rotationToValues(PoseConvention::Staubli, xyz);
        EXPECT_LE(std::abs(v[1]), 90.0 + kDegTol);
        EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Staubli, v), xyz), kPoseTol);
      }
    }
  }
  // Exactly locked, hand-written: Ry(90); the triple must be finite and map back.
  const std::vector<double> v = rotationToValues(PoseConvention::Kuka, handRy90());
  EXPECT_NEAR(v[1], 90.0, 1e-9);
  EXPECT_LT(maxAbsDiff(rotationFromValues(PoseConvention::Kuka, v), handRy90()), kPoseTol);
}

TEST(PoseConventions, QuaternionNorm) {
  // 0.93 is off by more than 1e-3: error with the spec's message.
  const double k = 0.93 / 2.0;
  try {
    rotationFromValues(PoseConvention::Quaternion, {k, k, k, k});
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "quaternion norm 0.93, expected 1");
  }
  EXPECT_THROW(rotationFromValues(PoseConvention::QuaternionXyzw, {0, 0, 0, 1.0011}), InvalidInput);
  EXPECT_THROW(rotationFromValues(PoseConvention::Quaternion, {0, 0, 0, 0}), InvalidInput);
  // Within 1e-3: renormalised to an exact rotation.
  const Eigen::Matrix3d r = rotationFromValues(PoseConvention::Quaternion, {1.0009, 0, 0, 0});
  EXPECT_LT(maxAbsDiff(r, Eigen::Matrix3d::Identity()), kPoseTol);
  const Eigen::Matrix3d r2 = rotationFromValues(PoseConvention::Quaternion, {0.9991 * std::sqrt(0.5), 0, 0, 0.9991 * std::sqrt(0.5)});
  EXPECT_LT(maxAbsDiff(r2, handRz90()), kPoseTol);
}

TEST(PoseConventions, MatrixChecks) {
  // Off by 1e-5 in one entry: not orthonormal within 1e-6.
  try {
    rotationFromValues(PoseConvention::Matrix, {1 + 1e-5, 0, 0, 0, 1, 0, 0, 0, 1});
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("not orthonormal"));
  }
  try {
    rotationFromValues(PoseConvention::Matrix, {-1, 0, 0, 0, 1, 0, 0, 0, 1});
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("determinant"));
  }
  // Within 1e-6 (1e-7 perturbation): accepted and projected onto a rotation.
  const Eigen::Matrix3d r = rotationFromValues(PoseConvention::Matrix, {0, -1, 0, 1 + 1e-7, 0, 0, 0, 0, 1});
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), kPoseTol);
  EXPECT_NEAR(r.determinant(), 1.0, kPoseTol);
  EXPECT_LT(maxAbsDiff(r, handRz90()), 1e-7);
}

TEST(PoseConventions, BadValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  try {
    rotationFromValues(PoseConvention::Kuka, {0, nan, 0});
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("'b'"));
    EXPECT_THAT(e.what(), HasSubstr("not finite"));
  }
  EXPECT_THROW(rotationFromValues(PoseConvention::Ur, {inf, 0, 0}), InvalidInput);
  EXPECT_THROW(rotationFromValues(PoseConvention::Quaternion, {1, 0, 0}), InvalidInput);
  EXPECT_THROW(rotationFromValues(PoseConvention::Matrix, {1, 0, 0, 0, 1, 0, 0, 0}), InvalidInput);
}

}  // namespace
}  // namespace spherecal
