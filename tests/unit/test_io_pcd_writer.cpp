// SPDX-License-Identifier: BSD-3-Clause
// pcdFileBytes / writePcd and the LZF codec against PCL's own writer and codec: the same
// bytes for every encoding, point type (padding, integer, double and rgb fields included),
// NaN and inf values, organized and empty clouds; LZF on inputs built to hit each of the
// encoder's branches (long runs, the 8 KiB window, matches near the end).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/console/print.h>
#include <pcl/io/lzf.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "spherecal/io/lzf.h"
#include "spherecal/io/pcd_writer.h"
#include "support/temp_dir.h"

namespace spherecal::test_pcd {

struct EIGEN_ALIGN16 PointMixed {
  PCL_ADD_POINT4D;
  double weight = 0;
  std::int8_t code = 0;
  std::uint16_t ring = 0;
  std::int32_t id = 0;
  std::uint32_t sample = 0;
  float rgb = 0;
  float pair[2] = {0, 0};
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace spherecal::test_pcd

POINT_CLOUD_REGISTER_POINT_STRUCT(spherecal::test_pcd::PointMixed,
                                  (float, x, x)(float, y, y)(float, z, z)(double, weight, weight)(
                                      std::int8_t, code, code)(std::uint16_t, ring, ring)(
                                      std::int32_t, id, id)(std::uint32_t, sample, sample)(
                                      float, rgb, rgb)(float[2], pair, pair))

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using TempDir = spherecal::test::TempDir;
using test_pcd::PointMixed;

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The file PCL's writer makes for `cloud`.
template <typename PointT>
std::string pclBytes(const pcl::PointCloud<PointT>& cloud, PcdEncoding encoding, const fs::path& path) {
  pcl::PCDWriter writer;
  int rc = -1;
  switch (encoding) {
    case PcdEncoding::Ascii: rc = writer.writeASCII(path.string(), cloud, 9); break;
    case PcdEncoding::Binary: rc = writer.writeBinary(path.string(), cloud); break;
    case PcdEncoding::BinaryCompressed: rc = writer.writeBinaryCompressed(path.string(), cloud); break;
  }
  EXPECT_EQ(rc, 0);
  return readBytes(path);
}

template <typename PointT>
void setCommon(PointT& p, std::mt19937& rng, std::size_t i) {
  std::uniform_real_distribution<float> u(-200.f, 200.f);
  p.x = u(rng);
  p.y = i % 5 == 0 ? 0.f : u(rng) * 1e-6f;
  p.z = i % 3 == 0 ? std::round(u(rng)) : u(rng);
  if (i % 17 == 3) p.x = std::numeric_limits<float>::quiet_NaN();
  if (i % 19 == 4) p.z = -std::numeric_limits<float>::infinity();
  if (i % 23 == 5) p.y = -std::numeric_limits<float>::quiet_NaN();
}

template <typename PointT>
pcl::PointCloud<PointT> randomCloud(std::size_t rows, std::size_t cols, unsigned seed) {
  std::mt19937 rng(seed);
  pcl::PointCloud<PointT> cloud;
  for (std::size_t i = 0; i < rows * cols; ++i) {
    PointT p;
    setCommon(p, rng, i);
    if constexpr (std::is_same_v<PointT, pcl::PointXYZI>) {
      p.intensity = i % 7 == 0 ? 0.f : static_cast<float>(rng() % 4096) / 3.f;
    }
    if constexpr (std::is_same_v<PointT, PointMixed>) {
      p.weight = std::ldexp(static_cast<double>(rng()), -20) - 1000.0;
      if (i % 11 == 0) p.weight = std::numeric_limits<double>::quiet_NaN();
      p.code = static_cast<std::int8_t>(rng());
      p.ring = static_cast<std::uint16_t>(rng());
      p.id = static_cast<std::int32_t>(rng());
      p.sample = static_cast<std::uint32_t>(i / 40);
      const std::uint32_t bits = i % 2 ? 0xff102030u : 0xffffffffu;  // the second is a NaN float
      std::memcpy(&p.rgb, &bits, 4);
      p.pair[0] = static_cast<float>(i);
      p.pair[1] = -0.1f * static_cast<float>(i);
    }
    cloud.push_back(p);
  }
  cloud.width = static_cast<std::uint32_t>(cols);
  cloud.height = static_cast<std::uint32_t>(rows);
  cloud.is_dense = false;
  return cloud;
}

template <typename PointT>
class PcdWriter : public ::testing::Test {};
using WriterPointTypes = ::testing::Types<pcl::PointXYZ, pcl::PointXYZI, PointMixed>;
TYPED_TEST_SUITE(PcdWriter, WriterPointTypes);

TYPED_TEST(PcdWriter, EveryEncodingMatchesPcl) {
  TempDir dir;
  const struct {
    std::size_t rows, cols;
  } shapes[] = {{1, 1}, {1, 2}, {1, 7}, {1, 800}, {4, 250}, {1, 3000}};
  for (unsigned seed = 1; seed <= 3; ++seed) {
    for (const auto& shape : shapes) {
      const pcl::PointCloud<TypeParam> cloud = randomCloud<TypeParam>(shape.rows, shape.cols, seed);
      for (PcdEncoding e : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed}) {
        SCOPED_TRACE("seed " + std::to_string(seed) + ", " + std::to_string(shape.rows) + " x " +
                     std::to_string(shape.cols) + ", encoding " + std::to_string(static_cast<int>(e)));
        const std::string expected = pclBytes(cloud, e, dir.path() / "pcl.pcd");
        EXPECT_EQ(pcdFileBytes(cloud, e), expected);
        writePcd(cloud, dir.path() / "ours.pcd", e);
        EXPECT_EQ(readBytes(dir.path() / "ours.pcd"), expected);
      }
    }
  }
}

TYPED_TEST(PcdWriter, EmptyAndViewpointMatchPcl) {
  TempDir dir;
  pcl::PointCloud<TypeParam> cloud = randomCloud<TypeParam>(1, 5, 9);
  cloud.sensor_origin_ = Eigen::Vector4f(1.5f, -2.25f, 1e-7f, 0.f);
  cloud.sensor_orientation_ = Eigen::Quaternionf(0.5f, 0.5f, -0.5f, 0.5f);
  for (PcdEncoding e : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed})
    EXPECT_EQ(pcdFileBytes(cloud, e), pclBytes(cloud, e, dir.path() / "pcl.pcd"));
  pcl::PointCloud<TypeParam> empty;
  for (PcdEncoding e : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed})
    EXPECT_EQ(pcdFileBytes(empty, e), pclBytes(empty, e, dir.path() / "pcl.pcd"));
}

TEST(PcdWriterProfile, WriteProfileIsReadBack) {
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZI> cloud = randomCloud<pcl::PointXYZI>(1, 300, 4);
  for (PcdEncoding e : {PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed}) {
    writeProfile(cloud, dir.path() / "p.pcd", e);
    const Profile back = loadProfile(dir.path() / "p.pcd");
    EXPECT_EQ(back.points_in_file, cloud.size());
  }
}

std::vector<unsigned char> lzfInput(int kind, std::size_t n, std::mt19937& rng) {
  std::vector<unsigned char> in(n);
  for (std::size_t i = 0; i < n; ++i) {
    switch (kind) {
      case 0: in[i] = static_cast<unsigned char>(rng()); break;            // incompressible
      case 1: in[i] = 0; break;                                             // one long run
      case 2: in[i] = static_cast<unsigned char>(rng() % 3); break;        // short matches
      case 3: in[i] = static_cast<unsigned char>((i * 7) % 251); break;    // periodic
      case 4: in[i] = i < n / 2 ? static_cast<unsigned char>(rng()) : in[i - n / 2]; break;  // far copy
      default: in[i] = static_cast<unsigned char>(i % 9000 < 20 ? 1 : rng() % 2); break;
    }
  }
  return in;
}

/// PCL's encoder warns on stderr whenever the output does not fit; this test asks for that.
class QuietPcl {
public:
  QuietPcl() : level_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level_); }

private:
  pcl::console::VERBOSITY_LEVEL level_;
};

TEST(Lzf, MatchesPcl) {
  const QuietPcl quiet;
  std::mt19937 rng(12);
  const std::size_t sizes[] = {1, 2, 3, 4, 5, 17, 18, 19, 20, 21, 33, 34, 100, 263, 264, 265, 266,
                               267, 1000, 8193, 9000, 20000, 70000};
  for (int kind = 0; kind < 6; ++kind) {
    for (std::size_t n : sizes) {
      for (double room : {1.5, 1.0, 0.5, 0.05}) {
        SCOPED_TRACE("kind " + std::to_string(kind) + ", " + std::to_string(n) + " bytes, room " +
                     std::to_string(room));
        const std::vector<unsigned char> in = lzfInput(kind, n, rng);
        if (n < 3) continue;  // PCL's encoder reads in[1] of a 1-byte input
        const auto cap = static_cast<unsigned>(static_cast<double>(n) * room) + 1;
        std::vector<unsigned char> a(cap + 16, 0xAA), b(cap + 16, 0xAA);
        const unsigned na = pcl::lzfCompress(in.data(), static_cast<unsigned>(n), a.data(), cap);
        const unsigned nb = detail::lzfCompress(in.data(), static_cast<unsigned>(n), b.data(), cap);
        ASSERT_EQ(nb, na);
        ASSERT_TRUE(std::equal(a.begin(), a.begin() + na, b.begin()));
        if (na == 0) continue;
        std::vector<unsigned char> back(n);
        EXPECT_EQ(detail::lzfDecompress(b.data(), nb, back.data(), static_cast<unsigned>(n)), n);
        EXPECT_EQ(back, in);
        // Too small an output: both refuse.
        EXPECT_EQ(detail::lzfDecompress(b.data(), nb, back.data(), static_cast<unsigned>(n - 1)), 0u);
      }
    }
  }
}

TEST(Lzf, DecompressAgreesWithPclOnDamagedBlocks) {
  std::mt19937 rng(5);
  const std::vector<unsigned char> in = lzfInput(2, 5000, rng);
  std::vector<unsigned char> packed(8000);
  const unsigned n = detail::lzfCompress(in.data(), 5000, packed.data(), 8000);
  ASSERT_GT(n, 0u);
  for (int trial = 0; trial < 2000; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    std::vector<unsigned char> damaged(packed.begin(), packed.begin() + n);
    damaged[rng() % n] = static_cast<unsigned char>(rng());
    const unsigned len = trial % 3 == 0 ? 1 + rng() % n : n;
    const unsigned out_len = trial % 5 == 0 ? rng() % 6000 : 5000;
    std::vector<unsigned char> a(out_len + 1), b(out_len + 1);
    const unsigned ga = pcl::lzfDecompress(damaged.data(), len, a.data(), out_len);
    const unsigned gb = detail::lzfDecompress(damaged.data(), len, b.data(), out_len);
    ASSERT_EQ(gb, ga);
    if (ga > 0) {
      EXPECT_TRUE(std::equal(a.begin(), a.begin() + ga, b.begin()));
    }
  }
}

}  // namespace
}  // namespace spherecal
