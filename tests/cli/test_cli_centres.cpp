// SPDX-License-Identifier: BSD-3-Clause
// A centres-only dataset (docs/formats.md, "Measured centres") through every command on files
// the test writes: calibrate (every method and model), verify, apply, report, check, batch and
// simulate --centres; and the bad inputs (NaN, a missing column, a covariance that is not
// positive semi-definite, scans mixed with centres): exit 2, one line naming file, row, column.
#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include "support/cli_dataset.h"
#include "support/run_cli.h"
#include "spherecal/io/result.h"

namespace spherecal::test {
namespace {

using ::testing::HasSubstr;

constexpr int kPoses = 24;
constexpr double kNoiseMm = 0.05;  // isotropic centre noise injected in the sensor frame

/// An eye-in-hand centres-only dataset in `dir`: true T_EC and p_B, random flange poses looking
/// at the sphere, each centre c_i = T_EC^-1 T_BE_i^-1 p_B plus N(0, kNoiseMm^2 I); the last
/// four rows are verify samples. `sigmas`: also columns sx, sy, sz stating the noise.
void writeCentres(const fs::path& dir, bool sigmas = false) {
  fs::create_directories(dir);
  std::mt19937 rng(26);
  std::normal_distribution<double> noise(0.0, kNoiseMm);
  std::uniform_real_distribution<double> ua(-0.6, 0.6), ut(-80, 80);
  Eigen::Isometry3d T_EC = Eigen::Isometry3d::Identity();
  T_EC.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -2, 1).normalized()).toRotationMatrix();
  T_EC.translation() = Eigen::Vector3d(30, -60, 120);
  const Eigen::Vector3d p_B(900, 100, 200);
  std::string csv = std::string("x,y,z,qw,qx,qy,qz,cx,cy,cz") + (sigmas ? ",sx,sy,sz" : "") + ",role\n";
  for (int i = 0; i < kPoses; ++i) {
    Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();
    T_BE.linear() = (Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitX()) *
                     Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(3 * ua(rng), Eigen::Vector3d::UnitZ())).toRotationMatrix();
    // The sensor about 400 mm from the sphere along its z, wherever the flange turns.
    const Eigen::Vector3d c0(ut(rng) / 4, ut(rng) / 4, 400 + ut(rng));
    T_BE.translation() = p_B - T_BE.linear() * (T_EC * c0);
    const Eigen::Vector3d c = c0 + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Quaterniond q(T_BE.linear());
    const Eigen::Vector3d t = T_BE.translation();
    csv += fmt(t.x()) + "," + fmt(t.y()) + "," + fmt(t.z()) + "," + fmt(q.w()) + "," + fmt(q.x()) + "," + fmt(q.y()) +
           "," + fmt(q.z()) + "," + fmt(c.x()) + "," + fmt(c.y()) + "," + fmt(c.z());
    if (sigmas) csv += "," + fmt(kNoiseMm) + "," + fmt(kNoiseMm) + "," + fmt(kNoiseMm);
    csv += i >= kPoses - 4 ? ",verify\n" : ",calibrate\n";
  }
  spit(dir / "poses.csv", csv);
  spit(dir / "dataset.yaml",
       "spherecal_dataset: 1\nsetup: eye-in-hand\nunits: mm\nsphere:\n  radius: 20\n"
       "poses:\n  file: poses.csv\n  convention: abb\n");
}

class CliCentres : public ::testing::Test {
protected:
  TempDir tmp_;
  fs::path dir_ = tmp_.path() / "cell";
  void SetUp() override { writeCentres(dir_); }
};

TEST_F(CliCentres, CalibrateWithEveryMethodAndModel) {
  for (const std::string& args : {std::string(""), std::string("--method paper"), std::string("--method paper-baseline"),
                                  std::string("--model rigid"), std::string("--model rigid+scale"),
                                  std::string("--model affine")}) {
    SCOPED_TRACE(args);
    const CliResult r = runIn(dir_, "calibrate dataset.yaml -o r.yaml --quiet " + args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const CalibrationResult res = readResult(dir_ / "r.yaml");
    EXPECT_TRUE(res.centres_only);
    EXPECT_FALSE(res.section_band.has_value());
    EXPECT_EQ(res.samples.size(), static_cast<std::size_t>(kPoses));
    EXPECT_EQ(res.samples[0].scan, "poses.csv:2");
    // Residuals of the injected noise: a 3D error of sd kNoiseMm per axis has rms
    // kNoiseMm sqrt(3); 5 x that bounds the calibrate rms of any of these fits.
    EXPECT_LT(res.calibrate.rms, 5 * kNoiseMm * std::sqrt(3.0));
  }
}

TEST_F(CliCentres, RigidRadiusAndAnEstimatedRadiusAreRefused) {
  const CliResult r = runIn(dir_, "calibrate dataset.yaml -o r.yaml --quiet --model rigid+radius");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("model rigid+radius needs sections"));
  EXPECT_FALSE(fs::exists(dir_ / "r.yaml"));
  spit(dir_ / "dataset.yaml", replaceOnce(slurp(dir_ / "dataset.yaml"), "radius: 20", "radius: estimate\n  nominal: 20"));
  expectRejected(dir_, {"dataset.yaml", "sphere.radius: estimate", "needs sections"});
}

TEST_F(CliCentres, VerifyApplyReportAndCheck) {
  ASSERT_EQ(runIn(dir_, "calibrate dataset.yaml -o r.yaml --quiet").exit_code, 0);
  const CliResult v = runIn(dir_, "verify r.yaml dataset.yaml");
  ASSERT_EQ(v.exit_code, 0) << v.err;
  EXPECT_THAT(v.out, HasSubstr(std::to_string(kPoses) + " samples evaluated"));

  const CliResult a = runIn(dir_, "apply r.yaml dataset.yaml -o c.pcd --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_THAT(a.out, HasSubstr(std::to_string(kPoses) + " points from " + std::to_string(kPoses) + " measured centres"));
  // Eye-in-hand: every centre lands on p_B in the base frame, within the noise (5 sd of a 3D
  // error of kNoiseMm per axis, with the calibration's own error on top of the same order).
  pcl::PointCloud<pcl::PointXYZ> cloud;  // PCL's reader: loadProfile would drop y
  ASSERT_EQ(pcl::io::loadPCDFile((dir_ / "c.pcd").string(), cloud), 0);
  ASSERT_EQ(cloud.size(), static_cast<std::size_t>(kPoses));
  const CalibrationResult res = readResult(dir_ / "r.yaml");
  for (const auto& p : cloud)
    EXPECT_LT((p.getVector3fMap().cast<double>() - res.sphere_center).norm(), 2 * 5 * kNoiseMm * std::sqrt(3.0));

  const CliResult rep = runIn(dir_, "report r.yaml --dataset dataset.yaml -o r.html");
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const std::string html = slurp(dir_ / "r.html");
  EXPECT_THAT(html, HasSubstr("no profile panels"));
  EXPECT_THAT(html, HasSubstr("plot-residuals"));
  EXPECT_THAT(html, HasSubstr("plot-coverage-xy"));
  EXPECT_EQ(html.find("plot-profiles"), std::string::npos);
  // Another measurement of the same layout (rows named poses.csv:LINE alike): refused, where its
  // poses were drawn beside this result's residuals (found by a second reading)
  std::string other = slurp(dir_ / "poses.csv");
  const std::size_t row = other.find('\n') + 1;
  const std::size_t cx = [&] {
    std::size_t at = row;
    for (int k = 0; k < 7; ++k) at = other.find(',', at) + 1;
    return at;
  }();
  other.insert(other[cx] == '-' ? cx + 1 : cx, "1");  // the first row's cx gains a leading digit
  fs::create_directories(tmp_.path() / "other");
  spit(tmp_.path() / "other" / "poses.csv", other);
  spit(tmp_.path() / "other" / "dataset.yaml", slurp(dir_ / "dataset.yaml"));
  const CliResult mismatch = runIn(dir_, "report r.yaml --dataset " + (tmp_.path() / "other" / "dataset.yaml").string() + " -o m.html");
  EXPECT_EQ(mismatch.exit_code, 2) << mismatch.out;
  EXPECT_THAT(mismatch.err, HasSubstr("sample 0's measured centre is not the result's"));
  EXPECT_FALSE(fs::exists(dir_ / "m.html"));

  const CliResult c = runIn(dir_, "check dataset.yaml");
  EXPECT_TRUE(c.exit_code == 0 || c.exit_code == 4) << c.exit_code << c.err;
  EXPECT_THAT(c.out, HasSubstr("20 calibrate poses"));
}

TEST_F(CliCentres, BatchTreeWithACentresDataset) {
  const fs::path root = tmp_.path() / "tree", out = tmp_.path() / "out";
  writeCentres(root / "a" / "centres");
  writeCentres(root / "b" / "stated", true);
  const CliResult r = runIn(tmp_.path(), "batch tree -o out --quiet --jobs 1");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const std::string summary = slurp(out / "summary.csv");
  EXPECT_THAT(summary, HasSubstr("a/centres/dataset.yaml,ok"));
  EXPECT_THAT(summary, HasSubstr("b/stated/dataset.yaml,ok"));
  EXPECT_TRUE(readResult(out / "a" / "centres" / "dataset.result.yaml").centres_only);
  // Up to date on a second run: a centres dataset has no scans to compare with.
  const CliResult again = runIn(tmp_.path(), "batch tree -o out --jobs 1");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(slurp(out / "summary.csv"), HasSubstr("a/centres/dataset.yaml,skipped"));
}

TEST(CliCentresSimulate, SimulatedCentresCalibrateLikeTheirProfiles) {
  TempDir tmp;
  const CliResult s = runIn(tmp.path(), "simulate --preset paper --seed 4 --centres -o c --quiet");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "c" / "scans"));
  ASSERT_EQ(runIn(tmp.path(), "simulate --preset paper --seed 4 -o p --quiet").exit_code, 0);
  // Same profiles, measured by the same fit: model rigid gives the same transform bit for bit.
  ASSERT_EQ(runIn(tmp.path(), "calibrate c/dataset.yaml -o c.yaml --quiet --model rigid").exit_code, 0);
  ASSERT_EQ(runIn(tmp.path(), "calibrate p/dataset.yaml -o p.yaml --quiet --model rigid").exit_code, 0);
  const CalibrationResult c = readResult(tmp.path() / "c.yaml"), p = readResult(tmp.path() / "p.yaml");
  EXPECT_EQ(c.transform.matrix(), p.transform.matrix());
  EXPECT_EQ(c.sphere_center, p.sphere_center);
  const CliResult t = runIn(tmp.path(), "calibrate c/dataset.yaml -o c.yaml --quiet --truth c/truth.yaml");
  EXPECT_EQ(t.exit_code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("versus truth"));
}

class CliCentresErrors : public CliCentres {
protected:
  void setRow(int row, const std::string& text) const {
    std::istringstream in(slurp(dir_ / "poses.csv"));
    std::string line, out;
    for (int i = -1; std::getline(in, line); ++i) out += (i == row ? text : line) + "\n";
    spit(dir_ / "poses.csv", out);
  }
};

TEST_F(CliCentresErrors, NaNInACentre) {
  setRow(3, "1,2,3,1,0,0,0,1,nan,400,calibrate");
  expectRejected(dir_, {"poses.csv:5", "'cy'", "finite"});
}

TEST_F(CliCentresErrors, MissingColumn) {
  setRow(-1, "x,y,z,qw,qx,qy,qz,cx,cy,role");
  expectRejected(dir_, {"poses.csv:1", "missing column 'cz'"});
}

TEST_F(CliCentresErrors, CovarianceNotPositiveSemiDefinite) {
  setRow(-1, "x,y,z,qw,qx,qy,qz,cx,cy,cz,cxx,cxy,cxz,cyy,cyz,czz");
  for (int i = 0; i < kPoses; ++i) setRow(i, "1,2,3,1,0,0,0,1,2,400,1,0,0,1,0,1");
  setRow(6, "1,2,3,1,0,0,0,1,2,400,1,0,0,1,0,-0.5");
  expectRejected(dir_, {"poses.csv:8", "cxx..czz", "not positive semi-definite"});
}

TEST_F(CliCentresErrors, ScansMixedWithCentres) {
  setRow(-1, "scan,x,y,z,qw,qx,qy,qz,cx,cy,cz,role");
  expectRejected(dir_, {"poses.csv:1", "'scan'", "either scans or measured centres"});
}

}  // namespace
}  // namespace spherecal::test
