// SPDX-License-Identifier: BSD-3-Clause
// centerWithSide and covarianceWithSide: the centre of a decided side and its covariance,
// which the solvers whiten with (hand_eye_problem.cpp, hand_eye_models.cpp).
#include <stdexcept>

#include <gtest/gtest.h>

#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/observation.h"

namespace spherecal {
namespace {

HandEyeObservation observation() {
  HandEyeObservation o;
  o.x = 1.5;
  o.d = 4.25;
  o.z = -2.0;
  o.covariance << 4, 1, 2,  //
      1, 9, 3,              //
      2, 3, 16;             // of (x, d, z)
  return o;
}

TEST(ObservationSide, CovarianceIsThatOfTheSidedCentre) {
  const HandEyeObservation o = observation();
  EXPECT_EQ(centerWithSide(o, Side::Plus), Eigen::Vector3d(1.5, 4.25, -2.0));
  EXPECT_EQ(centerWithSide(o, Side::Minus), Eigen::Vector3d(1.5, -4.25, -2.0));
  EXPECT_EQ(covarianceWithSide(o, Side::Plus), o.covariance);
  // y = -d: cov(x, y) = -cov(x, d), cov(y, z) = -cov(d, z), var(y) = var(d); exact.
  Eigen::Matrix3d minus;
  minus << 4, -1, 2,  //
      -1, 9, -3,      //
      2, -3, 16;
  EXPECT_EQ(covarianceWithSide(o, Side::Minus), minus);
}

TEST(ObservationSide, AutoIsNotASide) {
  const HandEyeObservation o = observation();
  EXPECT_THROW(centerWithSide(o, Side::Auto), std::logic_error);
  EXPECT_THROW(covarianceWithSide(o, Side::Auto), std::logic_error);
}

}  // namespace
}  // namespace spherecal
