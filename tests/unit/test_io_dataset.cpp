// SPDX-License-Identifier: BSD-3-Clause
// loadDataset / isDatasetManifest: the manifest keys and poses CSV of formats.md, and one
// test per malformed input checking the exception type and that the message names the
// file, the key or line, and the culprit.
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr double kTol = 500 * std::numeric_limits<double>::epsilon();

using TempDir = spherecal::test::TempDir;

const char* kDatasetManifest = R"(spherecal_dataset: 1
setup: eye-to-hand
units: mm
sphere:
  radius: 15.0
  center: [0.0, 0.0, 150.0]
center_side: +y
poses:
  file: poses.csv
  convention: abb
)";

const char* kPoses =
    "scan,x,y,z,qw,qx,qy,qz\n"
    "scans/000.pcd,100,200,300,1,0,0,0\n"
    "scans/001.pcd,1.5,-2.5,3.25,0.7071067811865476,0,0,0.7071067811865476\n";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) throw std::logic_error("test bug: '" + from + "' not in text");
  return text.replace(pos, from.size(), to);
}

/// Writes the manifest and poses, loads, and expects `E` with every `parts` in the message.
template <typename E>
void expectDatasetError(const std::string& manifest, const std::string& poses,
                 const std::vector<std::string>& parts) {
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", manifest);
  dir.write("poses.csv", poses);
  try {
    loadDataset(m);
    ADD_FAILURE() << "no exception; expected one naming " << parts.front();
  } catch (const E& e) {
    for (const std::string& p : parts) EXPECT_THAT(e.what(), HasSubstr(p));
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

void expectManifestError(const std::string& manifest, const std::vector<std::string>& parts) {
  expectDatasetError<InvalidInput>(manifest, kPoses, parts);
}
void expectPosesError(const std::string& poses, const std::vector<std::string>& parts) {
  expectDatasetError<InvalidInput>(kDatasetManifest, poses, parts);
}

TEST(LoadDataset, SpecExample) {
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", kDatasetManifest);
  dir.write("poses.csv", kPoses);
  const Dataset ds = loadDataset(m);
  EXPECT_EQ(ds.setup, Setup::EyeToHand);
  EXPECT_EQ(ds.units, "mm");
  EXPECT_EQ(ds.unit_scale, 1.0);
  EXPECT_EQ(ds.sphere_radius, 15.0);
  ASSERT_TRUE(ds.sphere_center.has_value());
  EXPECT_EQ(*ds.sphere_center, Eigen::Vector3d(0, 0, 150));
  EXPECT_EQ(ds.center_side, Side::Plus);
  EXPECT_EQ(ds.convention, PoseConvention::Quaternion);
  EXPECT_EQ(ds.manifest_path, m);
  EXPECT_EQ(ds.poses_path, dir.path() / "poses.csv");
  ASSERT_EQ(ds.samples.size(), 2u);
  EXPECT_EQ(ds.samples[0].scan, "scans/000.pcd");
  EXPECT_EQ(ds.samples[0].scan_path, dir.path() / "scans/000.pcd");
  EXPECT_EQ(ds.samples[0].line, 2);
  EXPECT_EQ(ds.samples[1].line, 3);
  EXPECT_EQ(ds.samples[0].role, Role::Calibrate);
  EXPECT_EQ(ds.samples[0].side, Side::Plus);
  EXPECT_EQ(ds.samples[0].T_BE.translation(), Eigen::Vector3d(100, 200, 300));
  EXPECT_LT((ds.samples[0].T_BE.linear() - Eigen::Matrix3d::Identity()).norm(), kTol);
  Eigen::Matrix3d rz90;
  rz90 << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_EQ(ds.samples[1].T_BE.translation(), Eigen::Vector3d(1.5, -2.5, 3.25));
  EXPECT_LT((ds.samples[1].T_BE.linear() - rz90).cwiseAbs().maxCoeff(), kTol);
}

TEST(LoadDataset, OptionalKeysColumnsOrderCommentsAndSides) {
  TempDir dir;
  std::string manifest = replaced(kDatasetManifest, "  center: [0.0, 0.0, 150.0]\n", "");
  manifest = replaced(manifest, "center_side: +y\n", "");
  manifest = replaced(manifest, "setup: eye-to-hand", "setup: eye-in-hand");
  const fs::path m = dir.write("sub/dataset.yaml", manifest);
  dir.write("sub/poses.csv",
            "# exported by the robot\n"
            "\n"
            "side, qz, role, scan, z, qy, x, qx, y, qw\r\n"
            "-y,0,verify,a.pcd,3,0,1,0,2,1\r\n"
            "   \r\n"
            "# a comment row\n"
            ",0,,\"b,c.pcd\",6,0,4,0,5,1\n");
  const Dataset ds = loadDataset(m);
  EXPECT_EQ(ds.setup, Setup::EyeInHand);
  EXPECT_FALSE(ds.sphere_center.has_value());
  EXPECT_EQ(ds.center_side, Side::Plus);  // default +y
  ASSERT_EQ(ds.samples.size(), 2u);
  EXPECT_EQ(ds.samples[0].line, 4);
  EXPECT_EQ(ds.samples[0].role, Role::Verify);
  EXPECT_EQ(ds.samples[0].side, Side::Minus);
  EXPECT_EQ(ds.samples[0].scan_path, dir.path() / "sub/a.pcd");
  EXPECT_EQ(ds.samples[0].T_BE.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(ds.samples[1].line, 7);
  EXPECT_EQ(ds.samples[1].scan, "b,c.pcd");
  EXPECT_EQ(ds.samples[1].role, Role::Calibrate);
  EXPECT_EQ(ds.samples[1].side, Side::Plus);
  EXPECT_EQ(ds.samples[1].T_BE.translation(), Eigen::Vector3d(4, 5, 6));
}

TEST(LoadDataset, CenterSideAutoAndMinus) {
  for (const std::string side : {"auto", "-y"}) {
    SCOPED_TRACE(side);
    TempDir dir;
    const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "center_side: +y", "center_side: " + side));
    dir.write("poses.csv", kPoses);
    const Dataset ds = loadDataset(m);
    const Side expected = side == "auto" ? kSideAuto : Side::Minus;
    EXPECT_EQ(ds.center_side, expected);
    EXPECT_EQ(ds.samples[0].side, expected);
  }
}

TEST(LoadDataset, ScannerBowAndFieldOfViewInTheManifestUnits) {
  TempDir dir;
  dir.write("poses.csv", kPoses);
  const Dataset none = loadDataset(dir.write("dataset.yaml", kDatasetManifest));
  EXPECT_FALSE(none.scanner);
  const Dataset mm = loadDataset(dir.write("dataset.yaml", std::string(kDatasetManifest) + "scanner: {bow: 0.05, fov_x: 32}\n"));
  ASSERT_TRUE(mm.scanner);
  EXPECT_EQ(mm.scanner->bow_mm, 0.05);
  EXPECT_EQ(mm.scanner->fov_x_mm, 32.0);
  const Dataset m = loadDataset(dir.write(
      "dataset.yaml", replaced(replaced(kDatasetManifest, "units: mm", "units: m"), "radius: 15.0", "radius: 0.015") +
                          "scanner:\n  bow: 0.00005\n  fov_x: 0.032\n"));
  ASSERT_TRUE(m.scanner);
  EXPECT_NEAR(m.scanner->bow_mm, 0.05, 1e-12);
  EXPECT_NEAR(m.scanner->fov_x_mm, 32.0, 1e-12);
}

TEST(LoadDatasetErrors, ScannerKeysAreCheckedAndNamed) {
  const std::string base(kDatasetManifest);
  expectManifestError(base + "scanner: {bow: 0.05}\n", {"dataset.yaml", "scanner.fov_x", "missing"});
  expectManifestError(base + "scanner: {bow: -0.05, fov_x: 32}\n", {"dataset.yaml: scanner.bow: must be >= 0"});
  expectManifestError(base + "scanner: {bow: 0.05, fov_x: 0}\n", {"dataset.yaml: scanner.fov_x: must be > 0"});
  expectManifestError(base + "scanner: {bow: 0.05, fov_x: 32, linearity: 1}\n", {"dataset.yaml: unknown key 'scanner.linearity'"});
  expectManifestError(base + "scanner: 3\n", {"dataset.yaml: scanner:", "expected a map"});
}

TEST(LoadDataset, MetresAreScaledToMillimetres) {
  TempDir dir;
  // A 15 mm sphere in metres (the manifest's 15.0 would be a 15 m sphere: beyond the
  // plausible 1 m, see HostileValues).
  const fs::path m = dir.write(
      "dataset.yaml", replaced(replaced(kDatasetManifest, "units: mm", "units: m"), "radius: 15.0", "radius: 0.015"));
  dir.write("poses.csv", kPoses);
  const Dataset ds = loadDataset(m);
  EXPECT_EQ(ds.units, "m");
  EXPECT_EQ(ds.unit_scale, 1000.0);
  EXPECT_EQ(ds.sphere_radius, 1000.0 * 0.015);
  EXPECT_EQ(*ds.sphere_center, Eigen::Vector3d(0, 0, 150000));
  EXPECT_EQ(ds.samples[1].T_BE.translation(), Eigen::Vector3d(1500, -2500, 3250));
}

TEST(LoadDataset, EveryConventionRoundTrips) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (PoseConvention c : allPoseConventions()) {
    SCOPED_TRACE(toString(c));
    Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
    q.normalize();
    const Eigen::Matrix3d r = q.toRotationMatrix();
    std::string header = "scan,x,y,z", row = "s.pcd,1,2,3";
    const std::vector<std::string> cols = rotationColumns(c);
    const std::vector<double> values = rotationToValues(c, r);
    for (std::size_t i = 0; i < cols.size(); ++i) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.17g", values[i]);
      header += "," + cols[i];
      row += std::string(",") + buf;
    }
    TempDir dir;
    const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "convention: abb", "convention: " + toString(c)));
    dir.write("poses.csv", header + "\n" + row + "\n");
    const Dataset ds = loadDataset(m);
    EXPECT_EQ(ds.convention, c);
    EXPECT_LT((ds.samples.at(0).T_BE.linear() - r).cwiseAbs().maxCoeff(), kTol);
  }
  // Aliases in the manifest
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "convention: abb", "convention: yaskawa"));
  dir.write("poses.csv", "scan,x,y,z,w,p,r\ns.pcd,0,0,0,0,0,90\n");
  EXPECT_EQ(loadDataset(m).convention, PoseConvention::Fanuc);
}

// --- manifest errors -------------------------------------------------------------------

TEST(LoadDatasetErrors, MissingManifest) {
  TempDir dir;
  try {
    loadDataset(dir.path() / "nope.yaml");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("nope.yaml"));
  }
}

TEST(LoadDatasetErrors, YamlSyntaxErrorHasLine) {
  expectManifestError(replaced(kDatasetManifest, "  radius: 15.0", "  radius: [15.0"), {"dataset.yaml:", "YAML syntax error"});
  expectManifestError("spherecal_dataset: 1\nsetup: eye-to-hand\nunits: {mm\n", {"dataset.yaml:", "YAML syntax error"});
  expectManifestError("spherecal_dataset: 1\n  setup: x\n", {"dataset.yaml:2: YAML syntax error"});
}

TEST(LoadDatasetErrors, PosesFileNameWithNewlinesStaysOneLine) {
  // fuzz_manifest found it: a YAML flow scalar folds blank lines into newlines, and the
  // "poses file not found" message quoted the path raw, two lines on stderr.
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "  file: poses.csv", "  file: \"pos\\n\\nes.csv\""));
  try {
    loadDataset(m);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("pos\\n\\nes.csv: poses file not found"));
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

TEST(LoadDatasetErrors, PosesFileNameTooLongIsSaidShortly) {
  // fuzz_manifest: a 100,000-character poses.file gave a 2 kB "not found" message quoting it.
  TempDir dir;
  const std::string name(100000, 'a');
  const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "  file: poses.csv", "  file: " + name));
  try {
    loadDataset(m);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr("dataset.yaml: poses.file: file name too long ('aaaa"));
    EXPECT_THAT(what, HasSubstr("... (100000 characters)')"));
    EXPECT_LT(what.size(), 80u + 2 * m.string().size() + 80u) << what.size();
  }
}

TEST(LoadDatasetErrors, NotAMap) {
  expectManifestError("- 1\n- 2\n", {"dataset.yaml", "map"});
  expectManifestError("", {"dataset.yaml", "map"});
}

TEST(LoadDatasetErrors, UnknownKeysAtAnyLevel) {
  expectManifestError(replaced(kDatasetManifest, "  radius:", "  radus:"), {"dataset.yaml: unknown key 'sphere.radus'"});
  expectManifestError(std::string(kDatasetManifest) + "colour: red\n", {"dataset.yaml: unknown key 'colour'"});
  expectManifestError(replaced(kDatasetManifest, "  file:", "  fle:"), {"dataset.yaml: unknown key 'poses.fle'"});
}

TEST(LoadDatasetErrors, MissingRequiredKeys) {
  expectManifestError(replaced(kDatasetManifest, "spherecal_dataset: 1\n", ""), {"dataset.yaml", "'spherecal_dataset'", "missing"});
  expectManifestError(replaced(kDatasetManifest, "setup: eye-to-hand\n", ""), {"dataset.yaml: missing required key 'setup'"});
  expectManifestError(replaced(kDatasetManifest, "units: mm\n", ""), {"dataset.yaml: missing required key 'units'"});
  expectManifestError(replaced(kDatasetManifest, "  radius: 15.0\n", ""), {"dataset.yaml: missing required key 'sphere.radius'"});
  expectManifestError(replaced(kDatasetManifest, "  file: poses.csv\n", ""), {"dataset.yaml: missing required key 'poses.file'"});
  expectManifestError(replaced(kDatasetManifest, "  convention: abb\n", ""), {"dataset.yaml: missing required key 'poses.convention'"});
  expectManifestError(replaced(replaced(kDatasetManifest, "  file: poses.csv\n", ""), "  convention: abb\n", ""),
                      {"dataset.yaml: missing required key 'poses'"});
}

TEST(LoadDatasetErrors, WrongVersion) {
  expectManifestError(replaced(kDatasetManifest, "spherecal_dataset: 1", "spherecal_dataset: 2"),
                      {"dataset.yaml: spherecal_dataset:", "'2'", "expected 1"});
}

TEST(LoadDatasetErrors, UnknownEnumValues) {
  expectManifestError(replaced(kDatasetManifest, "eye-to-hand", "eye_to_hand"), {"dataset.yaml: setup", "'eye_to_hand'"});
  expectManifestError(replaced(kDatasetManifest, "units: mm", "units: cm"), {"dataset.yaml: units", "'cm'"});
  expectManifestError(replaced(kDatasetManifest, "convention: abb", "convention: abc"), {"dataset.yaml: poses.convention", "'abc'"});
  expectManifestError(replaced(kDatasetManifest, "center_side: +y", "center_side: up"), {"dataset.yaml: center_side", "'up'"});
}

TEST(LoadDatasetErrors, SphereValues) {
  expectManifestError(replaced(kDatasetManifest, "radius: 15.0", "radius: 0"), {"dataset.yaml: sphere.radius", "> 0"});
  expectManifestError(replaced(kDatasetManifest, "radius: 15.0", "radius: -3"), {"dataset.yaml: sphere.radius", "> 0", "-3"});
  expectManifestError(replaced(kDatasetManifest, "radius: 15.0", "radius: big"), {"dataset.yaml: sphere.radius", "'big' is not a number"});
  expectManifestError(replaced(kDatasetManifest, "radius: 15.0", "radius: .nan"), {"dataset.yaml: sphere.radius", "not finite"});
  expectManifestError(replaced(kDatasetManifest, "[0.0, 0.0, 150.0]", "[0.0, 150.0]"), {"dataset.yaml: sphere.center", "3 numbers"});
  expectManifestError(replaced(kDatasetManifest, "[0.0, 0.0, 150.0]", "[0.0, x, 150.0]"), {"dataset.yaml: sphere.center[1]", "'x'"});
}

// --- poses CSV errors ------------------------------------------------------------------

TEST(LoadDatasetErrors, PosesFileMissing) {
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "file: poses.csv", "file: robot/poses.csv"));
  try {
    loadDataset(m);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("robot/poses.csv"));
    EXPECT_THAT(e.what(), HasSubstr("dataset.yaml"));
  }
}

TEST(LoadDatasetErrors, HeaderProblems) {
  expectPosesError("scan,x,y,z,qw,qy,qz\ns.pcd,0,0,0,1,0,0\n", {"poses.csv:1:", "missing column 'qx'"});
  expectPosesError("scan,x,z,qw,qx,qy,qz\ns.pcd,0,0,1,0,0,0\n", {"poses.csv:1:", "missing column 'y'"});
  expectPosesError("# c\nscan,x,y,z,qw,qx,qy,qz,speed\ns.pcd,0,0,0,1,0,0,0,5\n", {"poses.csv:2:", "unknown column 'speed'"});
  expectPosesError("scan,x,y,z,qw,qx,qy,qz,x\n", {"poses.csv:1:", "'x' appears twice"});
  // kuka columns with the abb convention: names the missing quaternion column
  expectPosesError("scan,x,y,z,a,b,c\ns.pcd,0,0,0,0,0,0\n", {"poses.csv:1:", "'a'"});
  expectPosesError("", {"poses.csv", "header"});
  expectPosesError("# only a comment\n\n", {"poses.csv", "header"});
}

TEST(LoadDatasetErrors, NoRows) {
  expectPosesError("scan,x,y,z,qw,qx,qy,qz\n# nothing\n", {"poses.csv", "no pose rows"});
}

TEST(LoadDatasetErrors, FieldCount) {
  const std::string h = "scan,x,y,z,qw,qx,qy,qz\ns.pcd,0,0,0,1,0,0,0\n";
  expectPosesError(h + "t.pcd,0,0,0,1,0,0\n", {"poses.csv:3:", "7 fields, expected 8"});
  expectPosesError(h + "t.pcd,0,0,0,1,0,0,0,9\n", {"poses.csv:3:", "9 fields, expected 8"});
  expectPosesError(h + "\"t.pcd,0,0,0,1,0,0,0\n", {"poses.csv:3:", "quote"});
}

TEST(LoadDatasetErrors, BadNumbers) {
  const std::string h = "scan,x,y,z,qw,qx,qy,qz\n";
  expectPosesError(h + "s.pcd,0,0,0,1,abc,0,0\n", {"poses.csv:2: column 'qx': 'abc' is not a number"});
  expectPosesError(h + "s.pcd,0,0,0,1,0,0,0\ns.pcd,1.2.3,0,0,1,0,0,0\n", {"poses.csv:3: column 'x': '1.2.3' is not a number"});
  expectPosesError(h + "s.pcd,0,nan,0,1,0,0,0\n", {"poses.csv:2: column 'y': 'nan'", "finite"});
  expectPosesError(h + "s.pcd,0,0,inf,1,0,0,0\n", {"poses.csv:2: column 'z': 'inf'", "finite"});
  expectPosesError(h + "s.pcd,0,0,1e999,1,0,0,0\n", {"poses.csv:2: column 'z': '1e999'", "finite"});
  expectPosesError(h + "s.pcd,0,0,,1,0,0,0\n", {"poses.csv:2: column 'z': empty"});
  expectPosesError(h + "s.pcd,0,0,0x10,1,0,0,0\n", {"poses.csv:2: column 'z'", "not a number"});
  expectPosesError(h + ",0,0,0,1,0,0,0\n", {"poses.csv:2: column 'scan': empty"});
}

TEST(LoadDatasetErrors, BadRotations) {
  const double k = 0.93 / 2;
  expectPosesError("scan,x,y,z,qw,qx,qy,qz\ns.pcd,0,0,0," + std::to_string(k) + "," + std::to_string(k) + "," +
                       std::to_string(k) + "," + std::to_string(k) + "\n",
                   {"poses.csv:2: quaternion norm 0.93, expected 1"});
  TempDir dir;
  const fs::path m = dir.write("dataset.yaml", replaced(kDatasetManifest, "convention: abb", "convention: matrix"));
  dir.write("poses.csv", "scan,x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33\ns.pcd,0,0,0,1,0,0,0,1,0,0,0,1.01\n");
  try {
    loadDataset(m);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("poses.csv:2: rotation matrix not orthonormal"));
  }
}

TEST(LoadDatasetErrors, BadRoleAndSide) {
  expectPosesError("scan,x,y,z,qw,qx,qy,qz,role\ns.pcd,0,0,0,1,0,0,0,test\n", {"poses.csv:2: column 'role'", "'test'"});
  expectPosesError("scan,x,y,z,qw,qx,qy,qz,side\ns.pcd,0,0,0,1,0,0,0,auto\n", {"poses.csv:2: column 'side'", "'auto'"});
}

// --- isDatasetManifest -----------------------------------------------------------------

TEST(IsDatasetManifest, RecognisesOnlyManifests) {
  TempDir dir;
  EXPECT_TRUE(isDatasetManifest(dir.write("a.yaml", kDatasetManifest)));
  EXPECT_TRUE(isDatasetManifest(dir.write("b.yml", "spherecal_dataset: 2\n")));  // a manifest, if a bad one
  EXPECT_FALSE(isDatasetManifest(dir.write("r.yaml", "spherecal_calibration: 1\nsetup: eye-to-hand\n")));
  EXPECT_FALSE(isDatasetManifest(dir.write("l.yaml", "- spherecal_dataset\n")));
  EXPECT_FALSE(isDatasetManifest(dir.write("c.yaml", "# spherecal_dataset: 1\nfoo: 1\n")));
  EXPECT_FALSE(isDatasetManifest(dir.write("s.yaml", "spherecal_dataset: [1\n")));
  EXPECT_FALSE(isDatasetManifest(dir.write("x.pcd", std::string("\0\x01\xff spherecal_dataset", 22))));
  EXPECT_FALSE(isDatasetManifest(dir.write("h.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS spherecal_dataset\n")));
  EXPECT_TRUE(isDatasetManifest(dir.write("long.yaml", std::string(600, '#') + "\n# pad\n" + kDatasetManifest)));
  EXPECT_FALSE(isDatasetManifest(dir.path() / "missing.yaml"));
  EXPECT_FALSE(isDatasetManifest(dir.path()));
}

}  // namespace
}  // namespace spherecal
