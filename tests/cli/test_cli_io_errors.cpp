// SPDX-License-Identifier: BSD-3-Clause
// `spherecal calibrate` on bad input (formats.md, "Command-line contract"): for each kind of
// malformed dataset, exit code 2, exactly one stderr line "spherecal: error: ..." naming the
// file and the row or key, and no result file. Each case starts from a valid dataset written
// here (manifest + poses CSV + PCD arcs consistent with a known eye-to-hand calibration) and
// breaks one thing. Also: PCDs converted by PCL's own pcl_convert_pcd_ascii_binary load.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "support/cli_dataset.h"
#include "support/temp_dir.h"
#include "spherecal/io/poses.h"
#include "spherecal/io/profile.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using namespace spherecal::test;

// The valid dataset itself: calibrate succeeds (needs the full pipeline; the bad-input cases
// below fail in loading, before any fitting).
TEST_F(CliIoErrors, ValidDatasetCalibrates) {
  const CliResult r = runIn(ds_.dir, "calibrate dataset.yaml -o out.result.yaml --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(ds_.dir / "out.result.yaml"));
}

// An output whose folder is missing fails before the calibration: exit 2, and neither the
// result nor the report is left behind (the report's folder was checked only after the
// result had been written).
TEST_F(CliIoErrors, AnOutputInAMissingFolderLeavesNoOtherOutput) {
  const CliResult r = runIn(ds_.dir, "calibrate dataset.yaml -o out.result.yaml --report nodir/r.html --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("nodir/r.html: cannot create file"));
  EXPECT_FALSE(fs::exists(ds_.dir / "out.result.yaml"));
  const CliResult o = runIn(ds_.dir, "calibrate dataset.yaml -o nodir/out.result.yaml --report r.html --quiet");
  EXPECT_EQ(o.exit_code, 2) << o.err;
  EXPECT_THAT(o.err, HasSubstr("nodir/out.result.yaml: cannot create file"));
  EXPECT_FALSE(fs::exists(ds_.dir / "r.html"));
}

TEST_F(CliIoErrors, MissingManifest) { expectRejected(ds_.dir, {"nope.yaml"}, "nope.yaml"); }

TEST_F(CliIoErrors, YamlSyntaxError) {
  editManifest("  radius: 15.0", "  radius: [15.0");
  expectRejected(ds_.dir, {"dataset.yaml:", "YAML syntax error"});
}

TEST_F(CliIoErrors, UnknownKey) {
  editManifest("  radius:", "  radus:");
  expectRejected(ds_.dir, {"dataset.yaml: unknown key 'sphere.radus'"});
}

TEST_F(CliIoErrors, MissingRequiredKey) {
  editManifest("setup: eye-to-hand\n", "");
  expectRejected(ds_.dir, {"dataset.yaml: missing required key 'setup'"});
}

TEST_F(CliIoErrors, WrongVersion) {
  editManifest("spherecal_dataset: 1", "spherecal_dataset: 2");
  expectRejected(ds_.dir, {"dataset.yaml: spherecal_dataset", "'2'"});
}

TEST_F(CliIoErrors, UnknownSetup) {
  editManifest("setup: eye-to-hand", "setup: eye-on-hand");
  expectRejected(ds_.dir, {"dataset.yaml: setup", "'eye-on-hand'"});
}

TEST_F(CliIoErrors, UnknownUnits) {
  editManifest("units: mm", "units: inch");
  expectRejected(ds_.dir, {"dataset.yaml: units", "'inch'"});
}

TEST_F(CliIoErrors, UnknownConvention) {
  editManifest("convention: quaternion", "convention: comau");
  expectRejected(ds_.dir, {"dataset.yaml: poses.convention", "'comau'"});
}

TEST_F(CliIoErrors, SphereRadiusNotPositive) {
  for (const char* bad : {"0", "-15.0"}) {
    SCOPED_TRACE(bad);
    editManifest("radius: 15.0", std::string("radius: ") + bad);
    expectRejected(ds_.dir, {"dataset.yaml: sphere.radius", "> 0"});
  }
}

TEST_F(CliIoErrors, PosesFileMissing) {
  fs::remove(ds_.dir / "poses.csv");
  expectRejected(ds_.dir, {"poses.csv", "not found"});
}

TEST_F(CliIoErrors, HeaderWithoutRequiredColumn) {
  spit(ds_.dir / "poses.csv", replaceOnce(slurp(ds_.dir / "poses.csv"), "qw,qx,", "qw,"));
  expectRejected(ds_.dir, {"poses.csv:1:", "missing column 'qx'"});
}

TEST_F(CliIoErrors, RowWithTooFewFields) {
  std::vector<std::string> cells = ds_.row(1);
  cells.pop_back();
  ds_.setRow(1, ValidDataset::join(cells));
  expectRejected(ds_.dir, {"poses.csv:3:", "7 fields, expected 8"});
}

TEST_F(CliIoErrors, RowWithTooManyFields) {
  ds_.setRow(4, ValidDataset::join(ds_.row(4)) + ",1");
  expectRejected(ds_.dir, {"poses.csv:6:", "9 fields, expected 8"});
}

TEST_F(CliIoErrors, NonNumericNumber) {
  std::vector<std::string> cells = ds_.row(1);
  cells[5] = "abc";  // qx
  ds_.setRow(1, ValidDataset::join(cells));
  expectRejected(ds_.dir, {"poses.csv:3: column 'qx': 'abc' is not a number"});
}

TEST_F(CliIoErrors, NonFiniteNumber) {
  std::vector<std::string> cells = ds_.row(2);
  cells[2] = "nan";  // y
  ds_.setRow(2, ValidDataset::join(cells));
  expectRejected(ds_.dir, {"poses.csv:4: column 'y': 'nan'", "finite"});
}

TEST_F(CliIoErrors, QuaternionNormOff) {
  std::vector<std::string> cells = ds_.row(0);
  for (int k = 4; k < 8; ++k) cells[k] = fmt(std::stod(cells[k]) * 0.93);
  ds_.setRow(0, ValidDataset::join(cells));
  expectRejected(ds_.dir, {"poses.csv:2: quaternion norm 0.93, expected 1"});
}

TEST(CliIoErrorsMatrix, NonOrthonormalMatrix) {
  IoTempDir tmp;
  const ValidDataset ds(tmp.path(), PoseConvention::Matrix);
  std::vector<std::string> cells = ds.row(3);
  cells[4] = fmt(std::stod(cells[4]) + 1e-4);  // r11
  ds.setRow(3, ValidDataset::join(cells));
  expectRejected(ds.dir, {"poses.csv:5: rotation matrix not orthonormal"});
}

TEST_F(CliIoErrors, ScanFileMissing) {
  fs::remove(ds_.dir / "scans/003.pcd");
  expectRejected(ds_.dir, {"scans/003.pcd", "not found"});
}

TEST_F(CliIoErrors, ScanNotAPcd) {
  spit(ds_.dir / "scans/002.pcd", "this is a text file\n");
  expectRejected(ds_.dir, {"scans/002.pcd", "not a PCD file"});
}

TEST_F(CliIoErrors, ScanTruncated) {
  const std::string bytes = slurp(ds_.dir / "scans/005.pcd");
  spit(ds_.dir / "scans/005.pcd", bytes.substr(0, bytes.size() - 300));
  expectRejected(ds_.dir, {"scans/005.pcd", "truncated"});
}

TEST_F(CliIoErrors, ScanWithoutXField) {
  spit(ds_.dir / "scans/001.pcd",
       "VERSION 0.7\nFIELDS a y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
       "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 0 200\n2 0 201\n");
  expectRejected(ds_.dir, {"scans/001.pcd", "no field 'x'"});
}

TEST_F(CliIoErrors, ScanWithoutZField) {
  spit(ds_.dir / "scans/001.pcd",
       "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\n"
       "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 0\n2 0\n");
  expectRejected(ds_.dir, {"scans/001.pcd", "no field 'z'"});
}

// A valid PCD without a finite point is a rejected sample, not invalid input.
void expectSampleRejected(const fs::path& dir, const std::string& line) {
  const CliResult r = runIn(dir, "calibrate dataset.yaml -o out.result.yaml --quiet --no-loo");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr(line));
  EXPECT_TRUE(fs::exists(dir / "out.result.yaml"));
}

TEST_F(CliIoErrors, ScanAllNaN) {
  pcl::PointCloud<pcl::PointXYZ> nans;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 50; ++i) nans.push_back(pcl::PointXYZ(nan, nan, nan));
  nans.is_dense = false;
  writeProfile(nans, ds_.dir / "scans/004.pcd", PcdEncoding::BinaryCompressed);
  expectSampleRejected(ds_.dir, "scans/004.pcd: no finite point (50 points in the file, all NaN or inf)");
}

TEST_F(CliIoErrors, ScanEmpty) {
  writeProfile(pcl::PointCloud<pcl::PointXYZ>(), ds_.dir / "scans/004.pcd", PcdEncoding::Ascii);
  expectSampleRejected(ds_.dir, "scans/004.pcd: no finite point (0 points in the file)");
}

// PCL's own converter: its ascii, binary and binary_compressed outputs load identically.
TEST(CliIoPclConvert, ConvertedPcdsLoad) {
  const fs::path tool = "/usr/bin/pcl_convert_pcd_ascii_binary";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not installed (Debian package pcl-tools)";
  IoTempDir tmp;
  const pcl::PointCloud<pcl::PointXYZ> cloud = ValidDataset::arc(Eigen::Vector3d(3.5, 6.0, 210.25));
  const fs::path src = tmp.path() / "src.pcd";
  writeProfile(cloud, src, PcdEncoding::Ascii);  // 9 digits: exact floats
  for (int format = 0; format < 3; ++format) {
    SCOPED_TRACE("format " + std::to_string(format));
    const fs::path dst = tmp.path() / ("conv" + std::to_string(format) + ".pcd");
    const std::string cmd = shellQuote(tool.string()) + " " + shellQuote(src.string()) + " " +
                            shellQuote(dst.string()) + " " + std::to_string(format) + " >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const std::string head = slurp(dst).substr(0, 400);
    EXPECT_THAT(head, HasSubstr(format == 0 ? "DATA ascii" : format == 1 ? "DATA binary\n" : "DATA binary_compressed"));
    const Profile p = loadProfile(dst);
    ASSERT_EQ(p.cloud->size(), cloud.size());
    // The tool writes ascii with 7 significant digits (measured: 15.749314 -> 15.74931), a
    // relative error <= 5e-7 plus float rounding; binary keeps the exact floats it read
    // from our 9-digit ascii.
    const double rel = format == 0 ? 5e-7 + std::numeric_limits<float>::epsilon() : 0.0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      EXPECT_NEAR((*p.cloud)[i].x, cloud[i].x, rel * std::abs(cloud[i].x));
      EXPECT_NEAR((*p.cloud)[i].z, cloud[i].z, rel * std::abs(cloud[i].z));
    }
  }
}

// A dataset whose scans were all converted to binary_compressed by PCL calibrates.
TEST(CliIoPclConvert, CalibrateOnConvertedScans) {
  const fs::path tool = "/usr/bin/pcl_convert_pcd_ascii_binary";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not installed (Debian package pcl-tools)";
  IoTempDir tmp;
  const ValidDataset ds(tmp.path());
  for (int i = 0; i < ValidDataset::kSamples; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "scans/%03d.pcd", i);
    const fs::path p = ds.dir / name, conv = ds.dir / "conv.pcd";
    const std::string cmd = shellQuote(tool.string()) + " " + shellQuote(p.string()) + " " +
                            shellQuote(conv.string()) + " 2 >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    fs::rename(conv, p);
  }
  const CliResult r = runIn(ds.dir, "calibrate dataset.yaml -o out.result.yaml --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(ds.dir / "out.result.yaml"));
}

}  // namespace
}  // namespace spherecal
