// SPDX-License-Identifier: BSD-3-Clause
// loadProfile / writeProfile: files written by PCL itself in every encoding, both point
// types, organized and not, with NaN points; and each malformed file, checking the
// exception, that the message names the file and the problem, and that PCL printed nothing.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/console/print.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using TempDir = spherecal::test::TempDir;

std::string readProfileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const float kNaNf = std::numeric_limits<float>::quiet_NaN();

template <typename PointT>
PointT makePoint(float x, float y, float z, float intensity) {
  PointT p;
  p.x = x;
  p.y = y;
  p.z = z;
  if constexpr (std::is_same_v<PointT, pcl::PointXYZI>) p.intensity = intensity;
  return p;
}

/// ~200 points on an arc of radius 14 mm in the XOZ plane, every 17th point NaN, y = 0.3
/// (which the reader must ignore). Organized as rows x cols when rows > 1.
template <typename PointT>
pcl::PointCloud<PointT> arcCloud(std::size_t rows, std::size_t cols, std::size_t& nan_count) {
  pcl::PointCloud<PointT> cloud;
  nan_count = 0;
  const std::size_t n = rows * cols;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.3 + 2.5 * static_cast<double>(i) / static_cast<double>(n);
    if (i % 17 == 5) {
      cloud.push_back(makePoint<PointT>(kNaNf, kNaNf, kNaNf, kNaNf));
      ++nan_count;
    } else {
      cloud.push_back(makePoint<PointT>(static_cast<float>(3.0 + 14.0 * std::cos(t)), 0.3f,
                                        static_cast<float>(120.0 - 14.0 * std::sin(t)),
                                        static_cast<float>(i)));
    }
  }
  cloud.width = static_cast<std::uint32_t>(cols);
  cloud.height = static_cast<std::uint32_t>(rows);
  cloud.is_dense = false;
  return cloud;
}

template <typename PointT>
class ProfileIo : public ::testing::Test {};
using ProfilePointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI>;
TYPED_TEST_SUITE(ProfileIo, ProfilePointTypes);

constexpr bool kHasIntensity(const pcl::PointXYZ*) { return false; }
constexpr bool kHasIntensity(const pcl::PointXYZI*) { return true; }

TYPED_TEST(ProfileIo, ReadsFilesWrittenByPcl) {
  using PointT = TypeParam;
  const bool has_i = kHasIntensity(static_cast<const PointT*>(nullptr));
  for (const auto& [rows, cols] : {std::pair<std::size_t, std::size_t>{1, 200}, {10, 21}}) {
    for (int encoding = 0; encoding < 3; ++encoding) {
      SCOPED_TRACE("rows " + std::to_string(rows) + " encoding " + std::to_string(encoding));
      TempDir dir;
      std::size_t nan_count = 0;
      const pcl::PointCloud<PointT> cloud = arcCloud<PointT>(rows, cols, nan_count);
      const fs::path p = dir / "scan.pcd";
      int rc = encoding == 0 ? pcl::io::savePCDFileASCII(p.string(), cloud)
             : encoding == 1 ? pcl::io::savePCDFileBinary(p.string(), cloud)
                             : pcl::io::savePCDFileBinaryCompressed(p.string(), cloud);
      ASSERT_EQ(rc, 0);
      for (double scale : {1.0, 1000.0}) {
        const Profile prof = loadProfile(p, scale);
        EXPECT_EQ(prof.points_in_file, rows * cols);
        EXPECT_EQ(prof.skipped_nan, nan_count);
        EXPECT_EQ(prof.has_intensity, has_i);
        ASSERT_EQ(prof.cloud->size(), rows * cols - nan_count);
        EXPECT_EQ(prof.cloud->height, 1u);
        EXPECT_TRUE(prof.cloud->is_dense);
        std::size_t k = 0;
        for (const PointT& q : cloud.points) {
          if (!std::isfinite(q.x)) continue;
          const pcl::PointXYZI& r = (*prof.cloud)[k++];
          // PCL's ascii writer keeps 8 significant digits: relative error <= 5e-8; binary is exact.
          const double rel = encoding == 0 ? 5e-8 : 0.0;
          EXPECT_NEAR(r.x, scale * q.x, std::abs(scale * q.x) * rel + std::abs(r.x) * std::numeric_limits<float>::epsilon());
          EXPECT_NEAR(r.z, scale * q.z, std::abs(scale * q.z) * rel + std::abs(r.z) * std::numeric_limits<float>::epsilon());
          EXPECT_EQ(r.y, 0.0f);
          if constexpr (std::is_same_v<PointT, pcl::PointXYZI>) EXPECT_EQ(r.intensity, q.intensity);
          else EXPECT_EQ(r.intensity, 0.0f);
        }
      }
    }
  }
}

TYPED_TEST(ProfileIo, WriteProfileRoundTripsExactly) {
  using PointT = TypeParam;
  for (PcdEncoding enc : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed}) {
    SCOPED_TRACE(static_cast<int>(enc));
    TempDir dir;
    std::size_t nan_count = 0;
    const pcl::PointCloud<PointT> cloud = arcCloud<PointT>(1, 203, nan_count);
    const fs::path p = dir / "out.pcd";
    writeProfile(cloud, p, enc);
    // no temporary left beside it
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir / "")) (void)e, ++files;
    EXPECT_EQ(files, 1u);
    const Profile prof = loadProfile(p);
    ASSERT_EQ(prof.cloud->size(), cloud.size() - nan_count);
    std::size_t k = 0;
    for (const PointT& q : cloud.points) {
      if (!std::isfinite(q.x)) continue;
      EXPECT_EQ((*prof.cloud)[k].x, q.x);  // 9 digits in ascii: exact for float
      EXPECT_EQ((*prof.cloud)[k].z, q.z);
      ++k;
    }
    // replacing an existing file works too
    writeProfile(cloud, p, enc);
    EXPECT_EQ(loadProfile(p).cloud->size(), cloud.size() - nan_count);
  }
}

TEST(ProfileIoMisc, WriteProfileErrors) {
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back({1, 0, 2});
  EXPECT_THROW(writeProfile(cloud, dir / "no/such/dir/a.pcd", PcdEncoding::Binary), IoError);
  cloud.width = 5;  // inconsistent
  EXPECT_THROW(writeProfile(cloud, dir / "a.pcd", PcdEncoding::Binary), IoError);
  EXPECT_FALSE(fs::exists(dir / "a.pcd"));
}

TEST(ProfileIoMisc, DoubleFieldsAndExtraFields) {
  TempDir dir;
  const fs::path p = dir.write("d.pcd",
                               "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity quality\nSIZE 8 8 8 2 1\n"
                               "TYPE F F F U U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                               "POINTS 3\nDATA ascii\n1.25 7 2.5 100 1\nnan nan nan 0 0\n-3.5 7 4.75 65535 2\n");
  const Profile prof = loadProfile(p);
  ASSERT_EQ(prof.cloud->size(), 2u);
  EXPECT_EQ(prof.skipped_nan, 1u);
  EXPECT_TRUE(prof.has_intensity);
  EXPECT_EQ((*prof.cloud)[1].x, -3.5f);
  EXPECT_EQ((*prof.cloud)[1].z, 4.75f);
  EXPECT_EQ((*prof.cloud)[1].intensity, 65535.0f);
  // y is optional
  const fs::path q = dir.write("xz.pcd", "VERSION .7\nFIELDS x z\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n");
  EXPECT_EQ(loadProfile(q).cloud->size(), 1u);
}

// Header words are split at any of the classic locale's white-space characters, runs of them
// and leading or trailing ones included (CRLF files, tab-aligned headers).
TEST(ProfileIoMisc, HeaderWordsSplitAtEveryAsciiWhiteSpace) {
  TempDir dir;
  const fs::path p = dir.write("ws.pcd",
                               "  VERSION\t0.7 \r\nFIELDS x\t\ty \v z\fintensity\r\nSIZE 4 4 4 4\nTYPE F F F F\n"
                               "COUNT 1 1 1 1\nWIDTH \t 2\nHEIGHT 1\t\nPOINTS 2\nDATA ascii \r\n1 0 2 5\n3 0 4 6\n");
  const Profile prof = loadProfile(p);
  ASSERT_EQ(prof.cloud->size(), 2u);
  EXPECT_TRUE(prof.has_intensity);
  EXPECT_EQ((*prof.cloud)[1].x, 3.0f);
  EXPECT_EQ((*prof.cloud)[1].z, 4.0f);
  EXPECT_EQ((*prof.cloud)[1].intensity, 6.0f);
}

// Mixed field sizes and a multi-element field in the binary encodings: binary_compressed
// stores each field's values for all points in turn, so offsets depend on every field.
TEST(ProfileIoMisc, MixedFieldSizesInBinaryEncodingsWrittenByPcl) {
  TempDir dir;
  pcl::PCLPointCloud2 cloud;
  cloud.width = 4;
  cloud.height = 1;
  const auto add = [&](const char* name, std::uint8_t type, std::uint32_t count, std::uint32_t size) {
    pcl::PCLPointField f;
    f.name = name;
    f.offset = cloud.point_step;
    f.datatype = type;
    f.count = count;
    cloud.fields.push_back(f);
    cloud.point_step += count * size;
  };
  add("q", pcl::PCLPointField::UINT8, 3, 1);
  add("x", pcl::PCLPointField::FLOAT64, 1, 8);
  add("intensity", pcl::PCLPointField::UINT16, 1, 2);
  add("z", pcl::PCLPointField::FLOAT32, 1, 4);
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.data.resize(cloud.row_step);
  cloud.is_dense = false;
  for (std::uint32_t i = 0; i < cloud.width; ++i) {
    std::uint8_t* rec = cloud.data.data() + i * cloud.point_step;
    const std::uint8_t q[3] = {7, 8, 9};
    const double x = i == 2 ? std::numeric_limits<double>::quiet_NaN() : 1.5 + i;
    const std::uint16_t in = static_cast<std::uint16_t>(1000 + i);
    const float z = -2.25f * static_cast<float>(i + 1);
    std::memcpy(rec, q, 3);
    std::memcpy(rec + 3, &x, 8);
    std::memcpy(rec + 11, &in, 2);
    std::memcpy(rec + 13, &z, 4);
  }
  for (bool compressed : {false, true}) {
    SCOPED_TRACE(compressed);
    const fs::path p = dir / (compressed ? "c.pcd" : "b.pcd");
    pcl::PCDWriter writer;
    const int rc = compressed ? writer.writeBinaryCompressed(p.string(), cloud)
                              : writer.writeBinary(p.string(), cloud);
    ASSERT_EQ(rc, 0);
    const Profile prof = loadProfile(p);
    ASSERT_EQ(prof.cloud->size(), 3u);
    EXPECT_EQ(prof.skipped_nan, 1u);
    std::size_t k = 0;
    for (std::uint32_t i = 0; i < cloud.width; ++i) {
      if (i == 2) continue;
      const pcl::PointXYZI& r = (*prof.cloud)[k++];
      EXPECT_EQ(r.x, static_cast<float>(1.5 + i));
      EXPECT_EQ(r.z, -2.25f * static_cast<float>(i + 1));
      EXPECT_EQ(r.intensity, static_cast<float>(1000 + i));
    }
  }
}

// --- bad files -------------------------------------------------------------------------

// pcl::console's level is process-global: the library leaves it to the host process (a
// per-call switch would race between threads), the CLI silences it at start. Here, as in
// the CLI: what is left on stderr would be ours, and we never print.
template <typename E>
void expectBad(const fs::path& p, const std::vector<std::string>& parts) {
  const auto level = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  ::testing::internal::CaptureStderr();
  try {
    loadProfile(p);
    ADD_FAILURE() << "no exception for " << p;
  } catch (const E& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string()));
    for (const std::string& s : parts) EXPECT_THAT(e.what(), HasSubstr(s));
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "spherecal printed to stderr";
  pcl::console::setVerbosityLevel(level);
}

pcl::PointCloud<pcl::PointXYZ> smallArc(std::size_t n) {
  std::size_t nan_count = 0;
  return arcCloud<pcl::PointXYZ>(1, n, nan_count);
}

TEST(ProfileIoErrors, MissingFile) {
  TempDir dir;
  expectBad<IoError>(dir / "nope.pcd", {"not found"});
}

TEST(ProfileIoErrors, NotAPcd) {
  TempDir dir;
  expectBad<InvalidInput>(dir.write("a.pcd", "hello world\n"), {"not a PCD file"});
  expectBad<InvalidInput>(dir.write("b.pcd", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16)), {"not a PCD file"});
  expectBad<InvalidInput>(dir.write("c.pcd", ""), {"not a PCD file"});
  expectBad<InvalidInput>(dir.write("d.pcd", "spherecal_dataset: 1\nsetup: eye-to-hand\n"), {"not a PCD file"});
  expectBad<InvalidInput>(dir.write("e.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n"), {"not a PCD file", "DATA"});
  expectBad<InvalidInput>(dir.write("f.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n"),
                          {"not a PCD file", "SIZE"});
  expectBad<InvalidInput>(dir.write("g.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 3\nDATA ascii\n1 2 3\n"),
                          {"POINTS 3"});
  expectBad<InvalidInput>(dir.write("i.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n"),
                          {"not a PCD file", "POINTS"});
  expectBad<InvalidInput>(dir.write("h.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA xml\n"),
                          {"DATA"});
}

TEST(ProfileIoErrors, TruncatedBinary) {
  TempDir dir;
  const fs::path full = dir / "full.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(full.string(), smallArc(200)), 0);
  const std::string bytes = readProfileBytes(full);
  expectBad<InvalidInput>(dir.write("cut.pcd", bytes.substr(0, bytes.size() - 100)), {"truncated"});
  expectBad<InvalidInput>(dir.write("cut1.pcd", bytes.substr(0, bytes.size() - 1)), {"truncated"});
}

TEST(ProfileIoErrors, TruncatedCompressed) {
  TempDir dir;
  const fs::path full = dir / "full.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(full.string(), smallArc(200)), 0);
  const std::string bytes = readProfileBytes(full);
  expectBad<InvalidInput>(dir.write("cut.pcd", bytes.substr(0, bytes.size() - 50)), {"truncated"});
  const std::size_t data = bytes.find("DATA binary_compressed\n") + 23;
  expectBad<InvalidInput>(dir.write("cut2.pcd", bytes.substr(0, data + 3)), {"truncated"});
}

TEST(ProfileIoErrors, CorruptCompressedStream) {
  TempDir dir;
  const fs::path full = dir / "full.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(full.string(), smallArc(200)), 0);
  std::string bytes = readProfileBytes(full);
  const std::size_t data = bytes.find("DATA binary_compressed\n") + 23;
  // Overwrite the LZF stream (sizes intact) with back-references far before its start:
  // the decoder must fail, and we must say so once, without PCL printing.
  for (std::size_t i = data + 8; i < bytes.size(); ++i) bytes[i] = static_cast<char>(0xff);
  expectBad<InvalidInput>(dir.write("bad.pcd", bytes), {"corrupt"});
}

TEST(ProfileIoErrors, TruncatedAscii) {
  TempDir dir;
  const fs::path full = dir / "full.pcd";
  ASSERT_EQ(pcl::io::savePCDFileASCII(full.string(), smallArc(200)), 0);
  const std::string bytes = readProfileBytes(full);
  // drop the last 3 lines (and cut the one before in half: wrong value count)
  std::size_t cut = bytes.size() - 1;
  for (int i = 0; i < 3; ++i) cut = bytes.rfind('\n', cut - 1);
  expectBad<InvalidInput>(dir.write("cut.pcd", bytes.substr(0, cut + 1)), {"truncated", "197 of 200"});
  const std::size_t mid = bytes.rfind(' ', bytes.size() - 2);
  expectBad<InvalidInput>(dir.write("half.pcd", bytes.substr(0, mid) + "\n"), {"2 values, expected 3"});
  expectBad<InvalidInput>(dir.write("word.pcd", bytes.substr(0, mid) + " abc\n"), {"'abc' is not a number"});
  // A hostile-input review: 1e99999 overflowed to infinity and the point was passed over as a
  // missing one (1e308 is refused as beyond the limits), and a hex float was read.
  expectBad<InvalidInput>(dir.write("huge.pcd", bytes.substr(0, mid) + " 1e99999\n"),
                          {"'1e99999' is out of range"});
  expectBad<InvalidInput>(dir.write("hex.pcd", bytes.substr(0, mid) + " 0x1p3\n"),
                          {"'0x1p3' is a hexadecimal number, expected a decimal one"});
  expectBad<InvalidInput>(dir.write("neghex.pcd", bytes.substr(0, mid) + " -0X1P3\n"), {"is a hexadecimal number"});
  // Written infinity and NaN stay missing points, as PCL writes them.
  EXPECT_NO_THROW(loadProfile(dir.write("inf.pcd", bytes.substr(0, mid) + " inf\n"), 1.0));
}

TEST(ProfileIoErrors, MissingOrNonFloatFields) {
  TempDir dir;
  expectBad<InvalidInput>(dir.write("nox.pcd", "VERSION 0.7\nFIELDS u y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                          {"no field 'x'", "u y z"});
  expectBad<InvalidInput>(dir.write("noz.pcd", "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n"),
                          {"no field 'z'"});
  expectBad<InvalidInput>(dir.write("intx.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE I F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                          {"field 'x'", "float"});
}

// Found by fuzz_pcd (2026-12-25): the "no field" message listed the FIELDS names as the file's
// raw bytes, so a name of 1,800 control characters made a message of 1,882 bytes, over the
// readers' one-line, bounded contract. The list is now escaped and capped as any quoted input.
TEST(ProfileIoErrors, AHostileFieldsLineGivesAShortEscapedMessage) {
  TempDir dir;
  const std::string junk(1800, '\x15');
  const fs::path p = dir.write("junk.pcd", "VERSION 0.7\nFIELDS x " + junk + " y\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n"
                                           "POINTS 1\nDATA ascii\n1 2 3\n");
  try {
    loadProfile(p);
    ADD_FAILURE() << "accepted";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr("no field 'z' (fields: x "));
    EXPECT_LT(what.size(), 600u) << what.size();
    EXPECT_EQ(what.find('\x15'), std::string::npos);
  }
}

TEST(ProfileIoErrors, NoFinitePoint) {
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> nans;
  for (int i = 0; i < 10; ++i) nans.push_back({kNaNf, kNaNf, kNaNf});
  nans.is_dense = false;
  for (int enc = 0; enc < 3; ++enc) {
    SCOPED_TRACE(enc);
    const fs::path p = dir / ("nan" + std::to_string(enc) + ".pcd");
    writeProfile(nans, p, static_cast<PcdEncoding>(enc));
    expectBad<InvalidInput>(p, {"no finite point", "10 points"});
  }
  pcl::PointCloud<pcl::PointXYZ> empty;
  for (int enc = 0; enc < 3; ++enc) {
    SCOPED_TRACE(enc);
    const fs::path p = dir / ("empty" + std::to_string(enc) + ".pcd");
    writeProfile(empty, p, static_cast<PcdEncoding>(enc));
    expectBad<InvalidInput>(p, {"no finite point", "0 points"});
  }
  // x finite but z NaN: still not a point
  expectBad<InvalidInput>(dir.write("zn.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 0 nan\n"),
                          {"no finite point"});
}

// PCL's PCLPointCloud2 writer (PCDWriter::writeBinary / writeBinaryCompressed of a blob, as
// ROS's pointcloud_to_pcd saves) names each gap of a padded point `_`: PointXYZI gives
// `FIELDS x y z _ intensity _`, which was refused as a field named twice; in a compressed
// block the padding has no bytes. Read as PCL reads them: the same points, bit for bit.
TEST(ProfileIoMisc, PaddingFieldsOfPclsBlobWriterAreSkipped) {
  TempDir dir;
  std::size_t nan_count = 0;
  const pcl::PointCloud<pcl::PointXYZI> cloud = arcCloud<pcl::PointXYZI>(1, 200, nan_count);
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(cloud, blob);
  for (const int mode : {0, 1, 2}) {
    SCOPED_TRACE(mode);
    const fs::path p = dir / ("pad" + std::to_string(mode) + ".pcd");
    pcl::PCDWriter writer;
    const int rc = mode == 0   ? writer.writeASCII(p.string(), blob)
                   : mode == 1 ? writer.writeBinary(p.string(), blob)
                               : writer.writeBinaryCompressed(p.string(), blob);
    ASSERT_EQ(rc, 0);
    if (mode == 1) {
      ASSERT_THAT(readProfileBytes(p), HasSubstr("FIELDS x y z _ intensity _"));
    }
    const Profile prof = loadProfile(p);
    pcl::PointCloud<pcl::PointXYZI> ref;
    ASSERT_EQ(pcl::io::loadPCDFile(p.string(), ref), 0);
    std::size_t k = 0;
    for (const pcl::PointXYZI& q : ref) {
      if (!std::isfinite(q.x) || !std::isfinite(q.z)) continue;
      ASSERT_LT(k, prof.cloud->size());
      const pcl::PointXYZI& r = (*prof.cloud)[k++];
      EXPECT_EQ(r.x, q.x);
      EXPECT_EQ(r.z, q.z);
      EXPECT_EQ(r.intensity, q.intensity);
    }
    EXPECT_EQ(k, prof.cloud->size());
    EXPECT_EQ(prof.skipped_nan, nan_count);
  }
}

// Headers of old archives and other tools that PCL's reader takes, each with the same three
// points: refused before with "no WIDTH", "SIZE needs one entry per field", "DATA must be
// ...", "TYPE of ...", "COUNT of ...", "WIDTH '...'" or a bare "not a PCD file" (the BOM);
// MSVC's NaN spellings were "not a number".
TEST(ProfileIoMisc, OldAndLenientHeadersReadAsPclReadsThem) {
  TempDir dir;
  const std::string pts = "1 0 2\n3 0 4\n5 0 6\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"no-width-height", "VERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 3\nDATA ascii\n" + pts},
      {"columns", "COLUMNS x y z\nPOINTS 3\nDATA ascii\n" + pts},
      {"data-upper", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nPOINTS 3\nDATA ASCII\n" + pts},
      {"type-lower", "FIELDS x y z\nSIZE 4 4 4\nTYPE f f f\nWIDTH 3\nPOINTS 3\nDATA ascii\n" + pts},
      {"comment", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3 # points\nPOINTS 3\nDATA ascii\n" + pts},
      {"count-0", "FIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 0\nWIDTH 3\nPOINTS 3\nDATA ascii\n" + pts},
      {"bom", "\xEF\xBB\xBFVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nPOINTS 3\nDATA ascii\n" + pts},
      {"pad-ascii", "FIELDS x _ z _\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 2\nWIDTH 3\nPOINTS 3\nDATA ascii\n"
                    "1 9 2 9 9\n3 9 4 9 9\n5 9 6 9 9\n"},
  };
  for (const auto& [name, text] : files) {
    SCOPED_TRACE(name);
    const Profile prof = loadProfile(dir.write(name + ".pcd", text));
    ASSERT_EQ(prof.cloud->size(), 3u);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ((*prof.cloud)[i].x, static_cast<float>(1 + 2 * i));
      EXPECT_EQ((*prof.cloud)[i].z, static_cast<float>(2 + 2 * i));
    }
  }
  const Profile msvc = loadProfile(dir.write(
      "msvc.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 5\nPOINTS 5\nDATA ascii\n1 0 2\n1.#QNAN 0 1.#QNAN\n"
                  "-1.#IND 0 3\n1.#INF 0 -1.#INF\n1.#QNAN0 0 5\n"));
  EXPECT_EQ(msvc.cloud->size(), 1u);
  EXPECT_EQ(msvc.skipped_nan, 4u);
  // Still refused: HEIGHT without WIDTH (PCL too), a named field twice, a lone SIZE, and a
  // token that only looks like MSVC's.
  expectBad<InvalidInput>(dir.write("hw.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nHEIGHT 1\nPOINTS 3\nDATA ascii\n" + pts),
                          {"no WIDTH"});
  expectBad<InvalidInput>(dir.write("xx.pcd", "FIELDS x x z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nPOINTS 3\nDATA ascii\n" + pts),
                          {"field 'x' appears twice"});
  expectBad<InvalidInput>(dir.write("sz.pcd", "FIELDS x y z\nSIZE 4 4 4\nWIDTH 3\nPOINTS 3\nDATA ascii\n" + pts),
                          {"TYPE needs one entry per field"});
  expectBad<InvalidInput>(dir.write("nan.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n2.#QNAN 0 1\n"),
                          {"'2.#QNAN' is not a number"});
}

}  // namespace
}  // namespace spherecal
