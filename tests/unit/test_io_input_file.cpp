// SPDX-License-Identifier: BSD-3-Clause
// The defences every reader shares (io/input_file.h, quoteInput in error.h): only regular
// files, bounded sizes, no NUL in text, checked size arithmetic, short one-line quotes.
// And the limits as the readers apply them: values just inside are accepted.
#include <sys/stat.h>

#include <functional>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/profile.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using TempDir = spherecal::test::TempDir;

template <typename E>
std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "no exception of the expected type";
  return "";
}

TEST(QuoteInput, ShortTextIsQuotedWhole) { EXPECT_EQ(quoteInput("abc"), "'abc'"); }

TEST(QuoteInput, ControlCharactersAreEscapedSoTheMessageStaysOneLine) {
  EXPECT_EQ(quoteInput(std::string("a\nb\rc\td\0e\x1b", 10)), "'a\\nb\\rc\\td\\0e\\x1b'");
}

TEST(ErrorMessage, EveryExceptionIsOneLineWhateverWentIntoIt) {
  // The message is escaped on construction, not cut, and already escaped text is unchanged.
  EXPECT_STREQ(IoError("/d/pos\n\nes.csv: not found").what(), "/d/pos\\n\\nes.csv: not found");
  EXPECT_STREQ(InvalidOption("robot_sigma", "a\tb").what(), "a\\tb");
  EXPECT_EQ(oneLineMessage("x\\n"), "x\\n");
  const std::string long_text(10 * kMaxQuotedChars, 'z');
  EXPECT_EQ(std::string(DegenerateData(long_text).what()), long_text);
}

TEST(QuoteInput, LongTextIsCutAfterTheLimitWithAnEllipsis) {
  const std::string q = quoteInput(std::string(kMaxQuotedChars, 'x'));
  EXPECT_EQ(q, "'" + std::string(kMaxQuotedChars, 'x') + "'");
  const std::string cut = quoteInput(std::string(20 << 20, 'y'));
  EXPECT_EQ(cut, "'" + std::string(kMaxQuotedChars, 'y') + "'...");
}

TEST(ReadInputFile, ReadsARegularFileWhole) {
  TempDir dir;
  const std::string bytes("a\0b", 3);
  const fs::path p = dir.write("f.bin", bytes);
  EXPECT_EQ(readInputFile(p, "scan file", 100, InputText::No), bytes);
}

TEST(ReadInputFile, RefusesWhatIsNotARegularFile) {
  TempDir dir;
  ASSERT_EQ(::mkfifo((dir / "pipe").c_str(), 0600), 0);
  const std::string fifo =
      messageOf<IoError>([&] { readInputFile(dir / "pipe", "manifest", 100, InputText::Yes); });
  EXPECT_THAT(fifo, HasSubstr("pipe: cannot read manifest: a FIFO (named pipe), expected a regular file"));
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile("/dev/zero", "poses file", 100, InputText::Yes); }),
              HasSubstr("/dev/zero: cannot read poses file: a character device"));
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile(dir.path(), "scan file", 100, InputText::No); }),
              HasSubstr("a directory"));
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile(dir / "none", "scan file", 100, InputText::No); }),
              HasSubstr("none: scan file not found"));
}

// The checks run on the opened descriptor (open, fstat, read): symbolic links are followed,
// a dangling one is "not found", a loop and a path through a file say what the OS said.
TEST(ReadInputFile, FollowsLinksAndNamesWhatTheOsRefused) {
  TempDir dir;
  const fs::path target = dir.write("scan.pcd", "bytes");
  fs::create_symlink(target, dir / "link.pcd");
  EXPECT_EQ(readInputFile(dir / "link.pcd", "scan file", 100, InputText::No), "bytes");
  fs::create_symlink(dir / "gone.pcd", dir / "dangling.pcd");
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile(dir / "dangling.pcd", "scan file", 100, InputText::No); }),
              HasSubstr("dangling.pcd: scan file not found"));
  fs::create_symlink(dir / "loop_b", dir / "loop_a");
  fs::create_symlink(dir / "loop_a", dir / "loop_b");
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile(dir / "loop_a", "scan file", 100, InputText::No); }),
              HasSubstr("loop_a: cannot read scan file: Too many levels of symbolic links"));
  EXPECT_THAT(messageOf<IoError>([&] { readInputFile(target / "x", "scan file", 100, InputText::No); }),
              HasSubstr("scan.pcd/x: scan file not found"));
}

TEST(ReadInputFile, SizeLimitIsInclusive) {
  TempDir dir;
  const fs::path p = dir.write("f.txt", std::string(100, 'a'));
  EXPECT_EQ(readInputFile(p, "manifest", 100, InputText::Yes).size(), 100u);
  EXPECT_THAT(messageOf<InvalidInput>([&] { readInputFile(p, "manifest", 99, InputText::Yes); }),
              HasSubstr("manifest of 100 bytes, larger than the"));
}

TEST(ReadInputFile, NulInTextNamesTheLine) {
  TempDir dir;
  const fs::path p = dir.write("poses.csv", std::string("a\nb\nc\0d\n", 8));
  EXPECT_THAT(messageOf<InvalidInput>([&] { readInputFile(p, "poses file", 100, InputText::Yes); }),
              HasSubstr("poses.csv:3: NUL byte in poses file"));
  const std::string nul_name = (dir.path() / "poses.csv").string() + std::string(1, '\0') + "x";
  EXPECT_THAT(messageOf<InvalidInput>([&] { readInputFile(nul_name, "poses file", 100, InputText::Yes); }),
              HasSubstr("NUL byte in the poses file's file name"));
}

TEST(CheckedArithmetic, DetectsOverflow) {
  const std::size_t max = std::numeric_limits<std::size_t>::max();
  std::size_t out = 0;
  EXPECT_TRUE(checkedMultiply(1u << 20, 1u << 20, out));
  EXPECT_EQ(out, std::size_t{1} << 40);
  EXPECT_FALSE(checkedMultiply(max / 2 + 1, 2, out));
  EXPECT_TRUE(checkedMultiply(0, max, out));
  EXPECT_EQ(out, 0u);
  EXPECT_TRUE(checkedAdd(max - 1, 1, out));
  EXPECT_FALSE(checkedAdd(max, 1, out));
}

// Values at the documented limits are accepted; just beyond, refused.
TEST(InputLimits, ManifestLengthsAtTheLimitAreAccepted) {
  TempDir dir;
  const std::string manifest_head = "spherecal_dataset: 1\nsetup: eye-to-hand\nunits: mm\nsphere:\n";
  const std::string poses = "scan,x,y,z,qw,qx,qy,qz\na.pcd,1e6,-1e6,0,1,0,0,0\n";
  dir.write("poses.csv", poses);
  const auto manifest = [&](const std::string& radius, const std::string& center) {
    return dir.write("dataset.yaml", manifest_head + "  radius: " + radius + "\n  center: " + center +
                                         "\nposes: {file: poses.csv, convention: abb}\n");
  };
  const Dataset ds = loadDataset(manifest("1000", "[1e6, 0, -1e6]"));
  EXPECT_EQ(ds.sphere_radius, kMaxSphereRadiusMm);
  EXPECT_EQ(ds.samples[0].T_BE.translation().x(), kMaxLengthMm);
  EXPECT_THAT(messageOf<InvalidInput>([&] { loadDataset(manifest("1000.001", "[0, 0, 0]")); }),
              HasSubstr("sphere.radius: '1000.001' is outside the plausible range +-1000 mm"));
  EXPECT_THAT(messageOf<InvalidInput>([&] { loadDataset(manifest("15", "[0, 1000000.1, 0]")); }),
              HasSubstr("sphere.center[1]"));
  dir.write("poses.csv", "scan,x,y,z,qw,qx,qy,qz\na.pcd,0,0,1000000.5,1,0,0,0\n");
  EXPECT_THAT(messageOf<InvalidInput>([&] { loadDataset(manifest("15", "[0, 0, 0]")); }),
              HasSubstr("poses.csv:2: column 'z': '1000000.5' is outside the plausible range"));
}

TEST(InputLimits, PcdFieldCountsOfRealDescriptorsLoad) {
  // PCL's descriptors have counts of a few hundred (SHOT 352); a profile may carry one.
  TempDir dir;
  std::string body;
  for (int i = 0; i < 3; ++i) {
    body += std::to_string(i) + " 0 " + std::to_string(100 + i);
    for (int k = 0; k < 352; ++k) body += " 0.5";
    body += "\n";
  }
  const fs::path p = dir.write("d.pcd", "VERSION 0.7\nFIELDS x y z shot\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                        "COUNT 1 1 1 352\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n" + body);
  const Profile profile = loadProfile(p, 1.0);
  ASSERT_EQ(profile.cloud->size(), 3u);
  EXPECT_EQ(profile.cloud->points[2].z, 102.0f);
}

TEST(InputLimits, CompressedBlockAtTheLzfRatioBoundIsNotRefusedForItsSize) {
  // A real, highly compressible file (all points equal) compresses close to LZF's bound; it
  // must load, so the bound is not set tighter than LZF's format allows.
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (int i = 0; i < 200000; ++i) cloud.push_back(pcl::PointXYZ(1.0f, 0.0f, 2.0f));
  writeProfile(cloud, dir / "same.pcd", PcdEncoding::BinaryCompressed);
  const std::uintmax_t bytes = fs::file_size(dir / "same.pcd");
  EXPECT_LT(bytes, 200000u * 12u / 40u) << "not compressible enough to test the bound";
  EXPECT_EQ(loadProfile(dir / "same.pcd", 1.0).cloud->size(), 200000u);
}

}  // namespace
}  // namespace spherecal
