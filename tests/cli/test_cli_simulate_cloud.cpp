// SPDX-License-Identifier: BSD-3-Clause
// `spherecal simulate --sensor cloud` (the depth camera) on the real binary: the dataset's
// manifest and clouds, then `calibrate --truth` with the true error within the injected
// noise's prediction; bad camera values and a sensor the preset lacks: exit 2, one line, no
// output directory; --force over an earlier run.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/io/profile.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

using ::testing::HasSubstr;

/// The number after `label` in `text` (NaN when absent).
double simCloudNumberAfter(const std::string& text, const std::string& label) {
  const std::regex re(label + " ([-0-9.eE+]+)");
  std::smatch m;
  return std::regex_search(text, m, re) ? std::stod(m[1].str()) : NAN;
}

TEST(CliSimulateCloud, DepthCameraDatasetCalibratesWithinItsNoise) {
  test::TempDir dir;
  const auto sim = dir.path() / "sim";
  constexpr int kPoses = 12, kWidth = 160, kHeight = 120;
  const test::CliRun made = test::runCli("simulate --sensor cloud --seed 3 --calibrate 12 --verify 0 --resolution 160,120 -q -o " +
                                         test::q(sim));
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_THAT(test::readText(sim / "dataset.yaml"), HasSubstr("sensor: cloud"));
  const Profile first = loadProfile(sim / "scans/000.pcd");  // x y z, organised
  EXPECT_EQ(first.cloud->width * first.cloud->height, static_cast<std::uint32_t>(kWidth * kHeight));

  const test::CliRun cal = test::runCli("calibrate " + test::q(sim / "dataset.yaml") + " --truth " +
                                        test::q(sim / "truth.yaml") + " --no-loo -q -o " + test::q(dir.path() / "r.yaml"));
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  const double trans = simCloudNumberAfter(cal.out, "translation error");
  const double rot = simCloudNumberAfter(cal.out, "rotation error");
  // The injected noise's prediction. Range noise at the far end of the sphere's depths:
  // sigma = a + b z^2; the fewest points on the ball there: its disc over the pixel's footprint.
  // A cap's centre is ~3x worse fixed along the view than a full sphere's sigma / sqrt(n).
  const SimConfig cfg = simPreset("depth-camera");
  const double z = cfg.camera.sphere_range_max, zm = z * 1e-3;
  const double sigma = cfg.camera.noise_a + cfg.camera.noise_b * zm * zm;
  const double pixel = 2 * z * std::tan(0.5 * cfg.camera.fov_x_deg * M_PI / 180) / kWidth;
  const double n = M_PI * cfg.sphere_radius * cfg.sphere_radius / (pixel * pixel);
  const double centre_sd = 3 * sigma / std::sqrt(n);
  // Over kPoses poses whose centres spread over ~the sphere's depth range (lever), the
  // rotation's sd is centre_sd / lever / sqrt(poses); the camera origin sits z away from
  // the centres, so its translation carries that rotation times z as well.
  const double lever = cfg.camera.sphere_range_max - cfg.camera.sphere_range_min;
  const double rot_sd = centre_sd / lever / std::sqrt(kPoses);
  const double trans_sd = centre_sd / std::sqrt(kPoses) + rot_sd * z;
  EXPECT_LT(trans, 5 * trans_sd) << cal.out;
  EXPECT_LT(rot, 5 * rot_sd * 180 / M_PI) << cal.out;
}

TEST(CliSimulateCloud, BadCameraValuesAreRefusedWithOneLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--sensor cloud --resolution 0,240", "camera.width"},
      {"--sensor cloud --fov 200,45", "camera.fov_x_deg"},
      {"--sensor cloud --range-noise -1,1.6", "camera.noise_a"},
      {"--sensor cloud --preset paper", "line-laser"},
      {"--sensor laser", "--sensor"},
      {"--preset paper --resolution 160,120", "--resolution"},
      {"--preset depth-camera --receiver -70,0", "--receiver"},
  };
  for (const auto& [args, says] : cases) {
    SCOPED_TRACE(args);
    test::TempDir dir;
    const auto out = dir.path() / "out";
    const test::CliRun run = test::runCli("simulate " + args + " -o " + test::q(out));
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_EQ(test::lineCount(run.err), 1) << run.err;
    EXPECT_THAT(run.err, HasSubstr(says));
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

// --force over an earlier, larger run: the scans the new manifest does not list used to stay
// in scans/ (25 + 10 samples, then 5 + 5: 25 of 35 left over), so a folder import or a glob
// read another run's profiles. They are removed, the user's own files are not.
TEST(CliSimulate, ForceRemovesTheScansOfAnEarlierRun) {
  namespace fs = std::filesystem;
  test::TempDir dir;
  const fs::path out = dir.path() / "sim";
  ASSERT_EQ(test::runCli("simulate --calibrate 25 --verify 10 -q -o " + test::q(out)).exit_code, 0);
  std::ofstream(out / "scans" / "notes.txt") << "mine\n";
  std::ofstream(out / "scans" / "mine.pcd") << "mine\n";
  const test::CliRun again = test::runCli("simulate --calibrate 5 --verify 5 --force -o " + test::q(out));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err, HasSubstr("removed 25 scans of an earlier run"));
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(out / "scans")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  std::vector<std::string> expect;
  for (int i = 0; i < 10; ++i) expect.push_back("00" + std::to_string(i) + ".pcd");
  expect.push_back("mine.pcd");
  expect.push_back("notes.txt");
  EXPECT_EQ(names, expect);
  // Centres only: no scan is listed, so every scan of the profile run goes.
  const test::CliRun centres = test::runCli("simulate --centres --force -q -o " + test::q(out));
  ASSERT_EQ(centres.exit_code, 0) << centres.err;
  EXPECT_FALSE(fs::exists(out / "scans" / "000.pcd"));
  EXPECT_TRUE(fs::exists(out / "scans" / "notes.txt"));
}

}  // namespace
}  // namespace spherecal
