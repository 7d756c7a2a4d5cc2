// SPDX-License-Identifier: BSD-3-Clause
// makeCentreObservation: a centre measured in the sensor frame becomes an observation whose
// sided centre and covariance are the measured ones, exactly, on either side of y = 0.
#include <gtest/gtest.h>

#include "spherecal/registration/observation.h"

namespace spherecal {
namespace {

TEST(CentreObservation, SidedCentreAndCovarianceAreTheMeasuredOnes) {
  Eigen::Matrix3d cov;
  cov << 4, 1, 2,  //
      1, 9, 3,     //
      2, 3, 16;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(10, 20, 30);
  for (const double y : {2.5, -2.5, 0.0}) {
    SCOPED_TRACE(y);
    const Eigen::Vector3d c(1.5, y, 400);
    const HandEyeObservation o = makeCentreObservation(c, cov, pose);
    EXPECT_GE(o.d, 0.0);
    EXPECT_EQ(o.side, y < 0 ? Side::Minus : Side::Plus);
    EXPECT_EQ(centerWithSide(o, o.side), c);
    EXPECT_EQ(covarianceWithSide(o, o.side), cov);
    EXPECT_EQ(o.T_BE.matrix(), pose.matrix());
    EXPECT_EQ(o.r, 0.0);  // no section: rigid+radius has nothing to work on
    EXPECT_EQ(o.sphere_radius, 0.0);
    EXPECT_EQ(o.bow_response, Eigen::Vector3d::Zero());
    EXPECT_TRUE(observationDefect(o).empty());
  }
}

}  // namespace
}  // namespace spherecal
