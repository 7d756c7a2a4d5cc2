// SPDX-License-Identifier: BSD-3-Clause
// Text profiles (vendor/profile_text.h): OpenCV FileStorage YAML/JSON layouts, delimited
// columns with and without header, label/intensity columns, round trips, and every
// bad-input case (message naming file and line).
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/error.h"
#include "spherecal/cell_io/profile_text.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace spherecal::cell_io {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

using test::invalidInputOf;

ProfileText openCv(const std::string& text, OpenCvOptions o = {}) { return parseOpenCvProfile(text, "p.yml", o); }
ProfileText cols(const std::string& text, ColumnsOptions o = {}) { return parseColumnsProfile(text, "p.csv", o); }
ColumnsOptions named(std::vector<std::string> c) {
  ColumnsOptions o;
  o.columns = std::move(c);
  return o;
}

TEST(VendorOpenCv, HandEyeSyncFlatListXyz) {
  // As HandEyeSync's p1.yml: %YAML:1.0, a flat list [x, 0, z, ...] over several lines.
  const auto p = openCv("%YAML:1.0\n---\nprofile: [ 4.1350000000000001e+01, 0., -1.9662510000000001e+01,\n"
                        "    41.4, 0., -19.5, 42., 0.,\n    -17.4 ]\nfeature_point: [ 0., 0., 0. ]\ntype: \"Sphere\"\n");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_DOUBLE_EQ(p.x[0], 41.35);
  EXPECT_DOUBLE_EQ(p.z[2], -17.4);
  EXPECT_THAT(p.y, ElementsAre(0.0, 0.0, 0.0));
  EXPECT_EQ(p.line[0], 3);
  EXPECT_EQ(p.line[2], 4);
}

TEST(VendorOpenCv, JsonPointListMatrixFieldsAndNan) {
  const auto j = openCv("{\n  \"scan\": [[1, 2], [3, 4], [.Nan, 5]]\n}\n");  // the only list: found without --key
  ASSERT_EQ(j.size(), 3u);
  EXPECT_TRUE(j.y.empty());
  EXPECT_DOUBLE_EQ(j.z[1], 4);
  EXPECT_TRUE(std::isnan(j.x[2]));
  // opencv-matrix, 1 x 4 of 2 channels: four points (x, z).
  const auto m = openCv("%YAML:1.0\nprofile: !!opencv-matrix\n  rows: 1\n  cols: 4\n  dt: 2d\n  data: [1, 2, 3, 4, 5, 6, 7, 8]\n");
  ASSERT_EQ(m.size(), 4u);
  EXPECT_DOUBLE_EQ(m.x[3], 7);
  EXPECT_DOUBLE_EQ(m.z[3], 8);
  // N x 3 single-channel matrix, and a flat list read as x,z with --fields.
  const auto n = openCv("profile: {rows: 2, cols: 3, dt: f, data: [1, 0, 2, 3, 0, 4]}\n");
  EXPECT_EQ(n.size(), 2u);
  OpenCvOptions xz;
  xz.fields = {"x", "z"};
  xz.key = "line";
  const auto f = openCv("line: [1, 2, 3, 4]\nother: [9, 9]\n", xz);
  EXPECT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f.z[1], 4);
}

TEST(VendorOpenCvErrors, EachNamesFileAndLine) {
  OpenCvOptions xz;
  xz.fields = {"x", "q"};
  const std::vector<std::tuple<std::string, OpenCvOptions, std::string>> cases = {
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n", {}, "p.yml:1: OpenCV XML FileStorage is not supported"},
      {"%YAML:1.0\nprofile: [1, 2\n", {}, "p.yml:3: YAML/JSON syntax error"},
      {"- 1\n- 2\n", {}, "p.yml: expected an OpenCV FileStorage map"},
      {"a: [1, 2, 3]\nb: [4, 5, 6]\n", {}, "p.yml: no 'profile' key and 2 lists of numbers (keys: a,b)"},
      {"profile: [1, 0, 2, 3]\n", {}, "p.yml:1: profile: 4 values, not a multiple of 3 (x,y,z)"},
      {"profile: [1, 0, 2,\n  3, 0, .inf]\n", {}, "p.yml:2: profile[1].z: '.inf' is not finite"},
      {"profile: [1, 0, 2,\n  3, 0, abc]\n", {}, "p.yml:2: profile[1].z: 'abc' is not a number"},
      {"profile: [1, 0, 2e9]\n", {}, "p.yml:1: profile[0].z: 2e9 is absurd"},
      {"profile: [[1, 2, 3], [4, 5]]\n", {}, "p.yml:1: profile[1]: expected a point of 3 numbers"},
      {"profile: {rows: 2, cols: 3, dt: d, data: [1, 2, 3]}\n", {}, "opencv-matrix data has 3 values, expected rows x cols x channels = 6"},
      {"profile: {rows: 0, cols: 3, data: []}\n", {}, "opencv-matrix 'rows' must be a positive integer"},
      {"profile: []\n", {}, "p.yml:1: profile: empty list"},
      // yaml-cpp kept the first key and the first document without a word.
      {"profile: [1, 0, 2]\nprofile: [3, 0, 4]\n", {}, "p.yml:2: profile: key given twice"},
      {"profile: [1, 0, 2]\n---\nprofile: [3, 0, 4]\n", {}, "p.yml: 2 YAML documents, expected one profile"},
      {"profile: [1, 2]\n", xz, "unknown column 'q'"},
      {"profile: 3\n", {}, "expected a list of numbers or an opencv-matrix"},
      {"profile: " + std::string(100000, '[') + "\n", {}, "p.yml:1: brackets nested deeper than 32"},
      {"a: \"[[[[\"\nprofile: [1, 0, 2]\n" + std::string(33, '{'), {}, "p.yml:3: brackets nested deeper than 32"},
  };
  for (const auto& [text, options, expected] : cases) {
    SCOPED_TRACE(text);
    EXPECT_THAT(invalidInputOf([&, &o = options, &t = text] { openCv(t, o); }), HasSubstr(expected));
  }
  // x, z pairs whose count is a multiple of 3, read as x, y, z: the "y" spreads as x and z do,
  // refused with the fix (it was read as 8 points with y up to 190 mm).
  EXPECT_THAT(invalidInputOf([] { openCv("profile: [-10, 190, -5, 185, 0, 180, 5, 185, 10, 190, 12, 195]\n", {}); }),
              HasSubstr("give fields x,z"));
  // Every point nan: the sphere not seen, a profile still (calibrate rejects its sample).
  const auto unseen = openCv("profile: [.nan, 0, .nan]\n", {});
  ASSERT_EQ(unseen.size(), 1u);
  EXPECT_TRUE(std::isnan(unseen.x[0]));
}

TEST(VendorColumns, HeaderlessHeaderCommentHeaderAndDelimiters) {
  const auto two = cols("1.5 2.5\n3.5\t4.5\n");  // blanks and tabs: whitespace-separated x z
  ASSERT_EQ(two.size(), 2u);
  EXPECT_DOUBLE_EQ(two.z[1], 4.5);
  // As the labelled set's README: a "# x, z, label" comment names the columns.
  const auto lab = cols("# x,    z,      label\n69.280,114.785,0.000\n69.050,115.510,1.000\n");
  EXPECT_THAT(lab.label, ElementsAre(0, 1));
  EXPECT_EQ(lab.line[1], 3);
  const auto hdr = cols("X;Z;Intensity;Y\n1;2;300;0\n3;4;301;0\n");
  EXPECT_THAT(hdr.intensity, ElementsAre(300, 301));
  EXPECT_EQ(hdr.y.size(), 2u);
  const auto skip = cols("10,99,20\n11,99,21\n", named({"x", "-", "z"}));
  EXPECT_THAT(skip.z, ElementsAre(20, 21));
  const auto nan = cols("x,z\nnan,nan\n1,2\n");
  EXPECT_TRUE(std::isnan(nan.x[0]));
  ColumnsOptions semi = named({"x", "z"});
  semi.delimiter = Delimiter{';', false};
  EXPECT_EQ(cols("1;2\n3;4\n", semi).size(), 2u);
}

TEST(VendorColumnsErrors, EachNamesFileAndLine) {
  const std::vector<std::tuple<std::string, ColumnsOptions, std::string>> cases = {
      {"1,2,3\n", {}, "p.csv:1: 3 columns and no header: name them (columns x,y,z or x,z,label"},
      {"x,z\n1,2\n3\n", {}, "p.csv:3: 1 fields, expected 2 (x,z)"},
      {"x,z\n1,2\n3,q\n", {}, "p.csv:3: z: 'q' is not a number"},
      {"x,z\n1,2\n3,inf\n", {}, "p.csv:3: z: 'inf' is not finite"},
      {"x,z\n1,2\n3,1e7\n", {}, "p.csv:3: z: 1e7 is absurd"},
      {"x,z,label\n1,2,0.5\n", {}, "p.csv:2: label: '0.5' is not an integer class"},
      {"x,z,label\n1,2,nan\n", {}, "p.csv:2: label: 'nan' is not finite"},
      {"x,when\n1,2\n", {}, "p.csv:1: unknown column 'when'"},
      {"x,y\n1,2\n", {}, "p.csv:1: columns 'x,y' lack x or z"},
      {"x,x,z\n1,2,3\n", {}, "p.csv:1: column 'x' named twice"},
      {"# nothing\n\n", {}, "p.csv: no points in the profile"},
      {"x,z\n1,2\n", named({"x", "z", "label"}), "p.csv:1: header has 2 columns, columns names 3"},
      {"x,z\n\"1,2\n", {}, "p.csv:2: unterminated quoted field"},
  };
  for (const auto& [text, options, expected] : cases) {
    SCOPED_TRACE(text);
    EXPECT_THAT(invalidInputOf([&, &o = options, &t = text] { cols(t, o); }), HasSubstr(expected));
  }
}

TEST(VendorProfileText, RoundTripsAndFileReading) {
  ProfileText p;
  p.x = {1.25, 2.5, std::nan("")};
  p.y = {0, 0, 0};
  p.z = {-3.125, 1e-3, 7};
  p.intensity = {10, 20, 30};
  p.label = {1, 0, 1};
  p.line = {0, 0, 0};
  for (bool json : {false, true}) {
    const auto back = parseOpenCvProfile(formatOpenCvProfile(p, "profile", json), "w", {});
    ASSERT_EQ(back.size(), 3u);
    EXPECT_EQ(back.x[1], 2.5);
    EXPECT_EQ(back.z[0], -3.125);
    EXPECT_TRUE(std::isnan(back.x[2]));
  }
  const auto back = parseColumnsProfile(formatColumnsProfile(p, {"x", "z", "label", "intensity"}, '\t'), "w", {});
  EXPECT_EQ(back.label, p.label);
  EXPECT_EQ(back.intensity, p.intensity);
  EXPECT_EQ(back.z[1], 1e-3);

  test::TempDir dir;
  const auto f = dir.write("a.json", formatOpenCvProfile(p, "profile", true));
  EXPECT_EQ(readProfileText(f, {}).size(), 3u);
  const auto unknown = dir.write("a.bin", "1,2\n");
  EXPECT_THAT(invalidInputOf([&] { readProfileText(unknown, {}); }), HasSubstr("a.bin: cannot tell the profile format"));
  ProfileTextOptions csv;
  csv.format = ProfileTextFormat::Columns;
  EXPECT_EQ(readProfileText(unknown, csv).size(), 1u);
  const auto nul = dir.write("n.csv", std::string("1,2\n3,\0\n", 8));
  EXPECT_THAT(invalidInputOf([&] { readProfileText(nul, {}); }), HasSubstr("n.csv:2: NUL byte"));
}

}  // namespace
}  // namespace spherecal::cell_io
