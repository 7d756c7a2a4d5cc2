// SPDX-License-Identifier: BSD-3-Clause
// loadCloud / parseCloud: a 3D cloud keeps y (a profile's y is ignored), extra fields such as
// an RGB-D camera's rgba are skipped, NaN points dropped and counted, and a file without y
// is refused naming the file and the field.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <limits>
#include <string>
#include <vector>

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

// The decoder's two binary loops (every wanted field a 4-byte float; any other layout through
// the per-value type switch) give the same bits: the same points (values exact in float) as
// F4 and as F8 fields behind a 3-element field, NaN and inf skipped alike, the same scaling.
std::string binaryPcd(bool doubles, const std::vector<float>& xyzi) {
  const std::size_t n = xyzi.size() / 4;
  const char* s = doubles ? "8" : "4";
  std::string b = std::string("VERSION 0.7\nFIELDS normal x y z intensity\nSIZE 4 ") + s + " " + s + " " + s + " " + s +
                  "\nTYPE F F F F F\nCOUNT 3 1 1 1 1\nWIDTH " + std::to_string(n) + "\nHEIGHT 1\nPOINTS " +
                  std::to_string(n) + "\nDATA binary\n";
  for (std::size_t i = 0; i < n; ++i) {
    const float normal[3] = {0.25f, -1.0f, 7.0f};
    b.append(reinterpret_cast<const char*>(normal), sizeof normal);
    for (std::size_t k = 0; k < 4; ++k) {
      const double d = xyzi[4 * i + k];
      const float f = xyzi[4 * i + k];
      b.append(doubles ? reinterpret_cast<const char*>(&d) : reinterpret_cast<const char*>(&f), doubles ? 8 : 4);
    }
  }
  return b;
}

TEST(IoCloud, FloatAndTypedBinaryLoopsAgreeBitForBit) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::vector<float> xyzi = {1.1f, 0.3f, 2.7f, 5,   nan, 0,    1,    2,   -3.3f, 1e-3f, 14.9f, nan,
                                   0.1f, inf, 0.2f, 3,   7.7f, -0.f, 10.0f, 0.5f, 2.2f,  nan,   3.3f,  9};
  for (const double scale : {1.0, 1e-3, 1000.0, 25.4}) {
    for (const bool cloud : {false, true}) {
      SCOPED_TRACE(std::to_string(scale) + (cloud ? " cloud" : " profile"));
      const auto parse = [&](bool doubles) {
        const std::string bytes = binaryPcd(doubles, xyzi);
        return cloud ? parseCloud(bytes, "b.pcd", scale) : parseProfile(bytes, "b.pcd", scale);
      };
      const Profile f = parse(false), d = parse(true);
      ASSERT_EQ(f.cloud->size(), d.cloud->size());
      EXPECT_EQ(f.cloud->size(), cloud ? 3u : 5u);
      EXPECT_EQ(f.skipped_nan, d.skipped_nan);
      EXPECT_EQ(f.cloud->size() + f.skipped_nan, 6u);
      for (std::size_t i = 0; i < f.cloud->size(); ++i)
        EXPECT_EQ(std::memcmp(&(*f.cloud)[i], &(*d.cloud)[i], sizeof(pcl::PointXYZI)), 0) << "point " << i;
    }
  }
  // A point beyond the plausible range: the same message from both loops.
  const std::vector<float> far = {1, 2, 3e30f, 4};
  for (const bool doubles : {false, true})
    EXPECT_THAT(test::invalidInputOf([&] { parseCloud(binaryPcd(doubles, far), "far.pcd"); }),
                HasSubstr("far.pcd: point 0: (x, y, z) = (1, 2, 3e+30) mm, outside"));
}

// Ascii tokens (std::from_chars first, strtod for the rest) give the bits of the same values
// as strtod reads them, written as 8-byte binary floats: every print format, signs, hex,
// subnormals, nan and inf.
TEST(IoCloud, AsciiTokensReadAsStrtodReadsThem) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> coord(-1500, 1500);
  // (Hex floats and digits beyond the largest double are refused since 2026-12-25: test
  // ProfileIoErrors.TruncatedAscii.)
  std::vector<std::string> tokens = {"+1.5", "-0", "1e-310", "4.9e-324", ".5", "7.", "1E2", "-2.5e+01", "1e-99999"};
  const char* formats[] = {"%.17g", "%.3f", "%.9e", "%g", "%.1f", "%+.6g"};
  char buf[64];
  for (int i = 0; i < 3000; ++i) {
    std::snprintf(buf, sizeof buf, formats[i % 6], coord(rng));
    tokens.emplace_back(buf);
  }
  tokens.insert(tokens.begin() + 12, {"nan", "-inf", "inf"});
  while (tokens.size() % 3) tokens.emplace_back("1");
  const std::size_t n = tokens.size() / 3;
  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                           std::to_string(n) + "\nHEIGHT 1\nPOINTS " + std::to_string(n) + "\nDATA ";
  std::string ascii = head, binary = head;
  ascii.replace(ascii.find("SIZE 8 8 8"), 10, "SIZE 4 4 4");
  ascii += "ascii\n";
  binary += "binary\n";
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    ascii += tokens[i] + (i % 3 == 2 ? "\n" : " ");
    const double d = std::strtod(tokens[i].c_str(), nullptr);
    binary.append(reinterpret_cast<const char*>(&d), sizeof d);
  }
  for (const double scale : {1.0, 1e-3}) {
    const Profile a = parseCloud(ascii, "a.pcd", scale), b = parseCloud(binary, "b.pcd", scale);
    ASSERT_EQ(a.cloud->size(), b.cloud->size());
    EXPECT_EQ(a.skipped_nan, b.skipped_nan);
    EXPECT_EQ(a.skipped_nan, 1u);  // the row of nan, -inf and inf
    for (std::size_t i = 0; i < a.cloud->size(); ++i)
      ASSERT_EQ(std::memcmp(&(*a.cloud)[i], &(*b.cloud)[i], sizeof(pcl::PointXYZI)), 0) << "point " << i;
  }
}

}  // namespace
}  // namespace spherecal
