// SPDX-License-Identifier: BSD-3-Clause
// validateHandEyeOptions: each bad option is refused as InvalidOption naming its field, so
// that a front end names it in its own spelling (the CLI's --robot-sigma, --gate).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/registration/hand_eye.h"

namespace spherecal {
namespace {

std::string fieldOf(const HandEyeOptions& opt) {
  try {
    validateHandEyeOptions(opt);
  } catch (const InvalidOption& e) {
    EXPECT_NE(std::string(e.what()).find(e.field()), std::string::npos) << e.what();
    return e.field();
  }
  return "(accepted)";
}

TEST(HandEyeOptions, EachBadOptionNamesItsField) {
  const HandEyeOptions good;
  EXPECT_EQ(fieldOf(good), "(accepted)");
  HandEyeOptions bad = good;
  bad.robot_sigma = -0.1;
  EXPECT_EQ(fieldOf(bad), "robot_sigma");
  bad = good;
  bad.robot_sigma = std::nan("");
  EXPECT_EQ(fieldOf(bad), "robot_sigma");
  bad = good;
  bad.outlier_gate = 0;
  EXPECT_EQ(fieldOf(bad), "outlier_gate");
  bad = good;
  bad.sphere_center = Eigen::Vector3d(0, std::nan(""), 0);
  EXPECT_EQ(fieldOf(bad), "sphere_center");
  bad = good;
  bad.min_rotation_spread_deg = -1;
  EXPECT_EQ(fieldOf(bad), "min_rotation_spread_deg");
  bad = good;
  bad.min_spread_ratio = 1;
  EXPECT_EQ(fieldOf(bad), "min_spread_ratio");
  bad = good;
  bad.max_iterations = 0;
  EXPECT_EQ(fieldOf(bad), "max_iterations");
}

TEST(HandEyeOptions, InvalidOptionIsAnInvalidInput) {
  HandEyeOptions bad;
  bad.outlier_gate = -1;
  EXPECT_THROW(validateHandEyeOptions(bad), InvalidInput);  // callers catching InvalidInput still do
}

}  // namespace
}  // namespace spherecal
