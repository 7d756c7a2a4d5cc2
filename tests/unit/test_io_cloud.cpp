// SPDX-License-Identifier: BSD-3-Clause
// loadCloud / parseCloud: a 3D cloud keeps y (a profile's y is ignored), extra fields such as
// an RGB-D camera's rgba are skipped, NaN points dropped and counted, and a file without y
// is refused naming the file and the field.
#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/error_of.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

const char* const kRgbdHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\n"
    "TYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n";

TEST(IoCloud, KeepsYAndSkipsRgbaAndNan) {
  const std::string bytes = std::string(kRgbdHeader) +
                            "-0.054 -0.211 0.8 4293838781\nnan nan nan 0\n0.01 0.02 0.75 4287597957\n";
  const Profile cloud = parseCloud(bytes, "pointcloud_000.pcd", 1000.0);
  ASSERT_EQ(cloud.cloud->size(), 2u);
  EXPECT_EQ(cloud.skipped_nan, 1u);
  EXPECT_FLOAT_EQ((*cloud.cloud)[0].y, -211.0f);
  EXPECT_FLOAT_EQ((*cloud.cloud)[1].x, 10.0f);
  EXPECT_FLOAT_EQ((*cloud.cloud)[1].z, 750.0f);
  // The same bytes as a profile: y ignored, as formats.md says of profiles.
  const Profile profile = parseProfile(bytes, "pointcloud_000.pcd", 1000.0);
  EXPECT_EQ((*profile.cloud)[0].y, 0.0f);
}

TEST(IoCloud, RefusesACloudWithoutY) {
  const std::string bytes =
      "VERSION 0.7\nFIELDS x z\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n";
  const std::string what = test::invalidInputOf([&] { parseCloud(bytes, "scan.pcd"); });
  EXPECT_THAT(what, HasSubstr("scan.pcd: no field 'y'"));
  EXPECT_NO_THROW(parseProfile(bytes, "scan.pcd"));
}

TEST(IoCloud, RefusesAnImplausibleY) {
  const std::string bytes = std::string(kRgbdHeader) + "0 1e30 0.8 0\n0 0 0.8 0\n0 0 0.8 0\n";
  EXPECT_THAT(test::invalidInputOf([&] { parseCloud(bytes, "c.pcd"); }),
              HasSubstr("c.pcd: point 0: (x, y, z) = (0, 1e+30, 0.8) mm, outside the plausible range"));
}

}  // namespace
}  // namespace spherecal
