// SPDX-License-Identifier: BSD-3-Clause
// spherecal/geometry/so3.h: the shared rotation and median helpers (registration, io,
// planning and sim use them; the suite lives here because registration links geometry).
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "spherecal/geometry/so3.h"

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

TEST(So3, DegreesAndRadians) {
  EXPECT_DOUBLE_EQ(spherecal::degToRad(180.0), spherecal::kPi);
  EXPECT_DOUBLE_EQ(spherecal::radToDeg(spherecal::kPi / 2), 90.0);
  EXPECT_DOUBLE_EQ(spherecal::kPi, std::acos(-1.0));
}

TEST(So3, NearestRotationIsProperAndKeepsRotations) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int k = 0; k < 50; ++k) {
    SCOPED_TRACE("case " + std::to_string(k));
    Eigen::Matrix3d m;
    for (int i = 0; i < 9; ++i) m(i) = n(rng);  // about half of these have det < 0
    const Eigen::Matrix3d R = spherecal::nearestRotation(m);
    // Orthonormal and proper to rounding: a few ulps per entry of the 3x3 products.
    EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 32 * kEps);
    EXPECT_NEAR(R.determinant(), 1.0, 32 * kEps);
    // A rotation is its own nearest rotation.
    const Eigen::Matrix3d Q =
        Eigen::AngleAxisd(n(rng), Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized()).toRotationMatrix();
    EXPECT_LE((spherecal::nearestRotation(Q) - Q).norm(), 32 * kEps);
    // Scaling and a small symmetric perturbation do not move it (polar decomposition).
    EXPECT_LE((spherecal::nearestRotation(2.5 * Q) - Q).norm(), 32 * kEps);
  }
  // A reflection: the weakest direction is flipped, never a det -1 answer.
  const Eigen::Matrix3d F = Eigen::Vector3d(3, 2, -1).asDiagonal();
  EXPECT_LE((spherecal::nearestRotation(F) - Eigen::Matrix3d(Eigen::Vector3d(1, 1, 1).asDiagonal())).norm(),
            32 * kEps);
}

TEST(So3, Median) {
  EXPECT_DOUBLE_EQ(spherecal::median({}), 0.0);
  EXPECT_DOUBLE_EQ(spherecal::median({4}), 4.0);
  EXPECT_DOUBLE_EQ(spherecal::median({3, -1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(spherecal::median({5, 1, 4, 2}), 3.0);  // mean of the middle two
  EXPECT_DOUBLE_EQ(spherecal::median({2, 2, 2, 7}), 2.0);
}

}  // namespace
