// SPDX-License-Identifier: BSD-3-Clause
// The manifest's `sensor` key and centres-only poses CSVs (docs/formats.md, "Measured
// centres"): what loadDataset reads, what writeDatasetFiles writes back, and one test per
// malformed input naming the file, the row and the column.
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using TempDir = spherecal::test::TempDir;

const std::string kManifest = R"(spherecal_dataset: 1
setup: eye-in-hand
units: mm
sphere:
  radius: 20.0
poses:
  file: poses.csv
  convention: abb
)";

const std::string kCentres =
    "x,y,z,qw,qx,qy,qz,cx,cy,cz\n"
    "100,200,300,1,0,0,0,1.5,-2.5,400\n"
    "# a comment\n"
    "10,20,30,0.7071067811865476,0,0,0.7071067811865476,3,4,500\n";

Dataset load(const TempDir& dir, const std::string& manifest, const std::string& poses) {
  const fs::path m = dir.write("dataset.yaml", manifest);
  dir.write("poses.csv", poses);
  return loadDataset(m);
}

void expectError(const std::string& manifest, const std::string& poses, const std::vector<std::string>& parts) {
  TempDir dir;
  try {
    load(dir, manifest, poses);
    ADD_FAILURE() << "no exception; expected one naming " << parts.front();
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    for (const std::string& p : parts) EXPECT_THAT(what, HasSubstr(p));
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

TEST(SensorKey, DefaultsToProfileAndReadsCloud) {
  TempDir dir;
  const std::string scans = "scan,x,y,z,qw,qx,qy,qz\nscans/000.pcd,1,2,3,1,0,0,0\n";
  EXPECT_EQ(load(dir, kManifest, scans).sensor, SensorKind::Profile);
  EXPECT_FALSE(load(dir, kManifest, scans).centres_only);
  EXPECT_EQ(load(dir, kManifest + "sensor: cloud\n", scans).sensor, SensorKind::Cloud);
  EXPECT_EQ(load(dir, kManifest + "sensor: profile\n", scans).sensor, SensorKind::Profile);
}

TEST(SensorKey, BadValueNamesTheKey) {
  expectError(kManifest + "sensor: camera\n", kCentres, {"dataset.yaml", "sensor", "'camera'", "profile or cloud"});
}

TEST(Centres, ReadWithoutScans) {
  TempDir dir;
  const Dataset ds = load(dir, kManifest, kCentres);
  EXPECT_TRUE(ds.centres_only);
  ASSERT_EQ(ds.samples.size(), 2u);
  EXPECT_EQ(ds.samples[0].centre, Eigen::Vector3d(1.5, -2.5, 400));
  EXPECT_EQ(ds.samples[1].centre, Eigen::Vector3d(3, 4, 500));
  EXPECT_FALSE(ds.samples[0].centre_covariance_given);
  EXPECT_EQ(ds.samples[0].scan, "poses.csv:2");  // the row's label
  EXPECT_EQ(ds.samples[1].scan, "poses.csv:4");
  EXPECT_TRUE(ds.samples[0].scan_path.empty());
  EXPECT_EQ(ds.samples[1].T_BE.translation(), Eigen::Vector3d(10, 20, 30));
}

TEST(Centres, SigmasAndCovarianceInManifestUnits) {
  TempDir dir;
  std::string manifest = kManifest;
  manifest.replace(manifest.find("units: mm"), 9, "units: m");
  manifest.replace(manifest.find("radius: 20.0"), 12, "radius: 0.02");
  const Dataset sig = load(dir, manifest,
                           "name,x,y,z,qw,qx,qy,qz,cx,cy,cz,sx,sy,sz,role\n"
                           "a,0.1,0.2,0.3,1,0,0,0,0.001,0.002,0.4,0.0001,0.0002,0.0003,verify\n");
  ASSERT_EQ(sig.samples.size(), 1u);
  EXPECT_EQ(sig.samples[0].scan, "a");
  EXPECT_EQ(sig.samples[0].role, Role::Verify);
  EXPECT_TRUE(sig.samples[0].centre_covariance_given);
  EXPECT_NEAR(sig.samples[0].centre.z(), 400, 1e-9);
  const Eigen::Matrix3d c = sig.samples[0].centre_covariance;
  EXPECT_NEAR(c(0, 0), 0.01, 1e-12);  // (0.1 mm)^2
  EXPECT_NEAR(c(1, 1), 0.04, 1e-12);
  EXPECT_NEAR(c(2, 2), 0.09, 1e-12);
  EXPECT_EQ(c(0, 1), 0.0);

  const Dataset cov = load(dir, kManifest,
                           "x,y,z,qw,qx,qy,qz,cx,cy,cz,cxx,cxy,cxz,cyy,cyz,czz\n"
                           "0,0,0,1,0,0,0,1,2,3,4,1,2,9,3,16\n");
  Eigen::Matrix3d want;
  want << 4, 1, 2, 1, 9, 3, 2, 3, 16;
  EXPECT_EQ(cov.samples[0].centre_covariance, want);
}

TEST(Centres, WriterRoundTrips) {
  TempDir dir;
  Dataset ds = load(dir, kManifest + "sensor: cloud\n",
                    "x,y,z,qw,qx,qy,qz,cx,cy,cz,cxx,cxy,cxz,cyy,cyz,czz\n"
                    "100,200,300,1,0,0,0,1.5,-2.5,400,4,1,2,9,3,16\n"
                    "1,2,3,0,1,0,0,-1,2,300,1,0,0,1,0,1\n");
  const fs::path out = dir.path() / "copy" / "dataset.yaml";
  fs::create_directories(out.parent_path());
  writeDatasetFiles(ds, out, "centres.csv");
  const Dataset back = loadDataset(out);
  EXPECT_TRUE(back.centres_only);
  EXPECT_EQ(back.sensor, SensorKind::Cloud);
  ASSERT_EQ(back.samples.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.samples[i].centre, ds.samples[i].centre);
    EXPECT_EQ(back.samples[i].centre_covariance, ds.samples[i].centre_covariance);
    EXPECT_TRUE(back.samples[i].centre_covariance_given);
    EXPECT_EQ(back.samples[i].scan, ds.samples[i].scan);  // the label is the name column
  }
  // A profile dataset's manifest stays as it was: no sensor key.
  ds.sensor = SensorKind::Profile;
  writeDatasetFiles(ds, out, "centres.csv");
  EXPECT_EQ(test::readText(out).find("sensor"), std::string::npos);
}

TEST(CentresErrors, NaNNamesRowAndColumn) {
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz\n0,0,0,1,0,0,0,1,nan,3\n",
              {"poses.csv:2", "'cy'", "finite"});
}

TEST(CentresErrors, MissingColumn) {
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy\n0,0,0,1,0,0,0,1,2\n", {"poses.csv:1", "missing column 'cz'"});
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz,sx,sz\n0,0,0,1,0,0,0,1,2,3,1,1\n",
              {"poses.csv:1", "missing column 'sy'"});
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz,cxx,cyy,czz\n0,0,0,1,0,0,0,1,2,3,1,1,1\n",
              {"poses.csv:1", "missing column 'cxy'"});
}

TEST(CentresErrors, CovarianceNotPositiveSemiDefinite) {
  expectError(kManifest,
              "x,y,z,qw,qx,qy,qz,cx,cy,cz,cxx,cxy,cxz,cyy,cyz,czz\n"
              "0,0,0,1,0,0,0,1,2,3,1,0,0,1,0,1\n"
              "0,0,0,1,0,0,0,1,2,3,1,2,0,1,0,1\n",
              {"poses.csv:3", "cxx..czz", "not positive semi-definite"});
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz,sx,sy,sz\n0,0,0,1,0,0,0,1,2,3,0.1,-0.1,0.1\n",
              {"poses.csv:2", "'sy'", "negative"});
}

TEST(CentresErrors, MixOfScansAndCentres) {
  expectError(kManifest, "scan,x,y,z,qw,qx,qy,qz,cx,cy,cz\na.pcd,0,0,0,1,0,0,0,1,2,3\n",
              {"poses.csv:1", "'scan'", "either scans or measured centres"});
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz,side\n0,0,0,1,0,0,0,1,2,3,+y\n", {"poses.csv:1", "'side'"});
  expectError(kManifest, "x,y,z,qw,qx,qy,qz,cx,cy,cz,sx,sy,sz,cxx,cxy,cxz,cyy,cyz,czz\n0,0,0,1,0,0,0,1,2,3,1,1,1,1,0,0,1,0,1\n",
              {"poses.csv:1", "one way"});
}

}  // namespace
}  // namespace spherecal
