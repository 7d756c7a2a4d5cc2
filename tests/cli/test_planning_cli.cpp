// SPDX-License-Identifier: BSD-3-Clause
// `spherecal plan` and `spherecal check` end to end: exit codes 0 / 4 / 2, one stderr line,
// no partial output.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "spherecal/io/dataset.h"
#include "spherecal/planning/cell.h"
#include "support/run_cli.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using test::runCli;

using spherecal::test::q;

class PlanCheckCli : public ::testing::Test {
protected:
  void SetUp() override {
    CellDescription cell = cellFromSimConfig(simPreset("paper"));
    cell.convention = PoseConvention::Fanuc;
    cell.program = "fanuc-ls";
    cell_path = dir.path() / "cell.yaml";
    std::ofstream(cell_path) << formatCell(cell);
  }
  test::TempDir dir;
  fs::path cell_path;
};

TEST_F(PlanCheckCli, PlanThenCheckIsGood) {
  const fs::path out = dir.path() / "plan";
  const test::CliRun plan = runCli("plan " + q(cell_path) + " -o " + q(out) + " --seed 3 --candidates 800");
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find("planned 20 poses"), std::string::npos) << plan.out;
  // What planning bought, and the receiver's visibility (the simulator's receiver is in the cell).
  EXPECT_NE(plan.out.find("random feasible sets of 20 poses (50 drawn under the same rules): predicted"),
            std::string::npos)
      << plan.out;
  EXPECT_NE(plan.out.find("receiver visibility: checked"), std::string::npos) << plan.out;
  for (const char* f : {"poses.csv", "dataset.yaml", "plan.ls", "prediction.yaml"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // The folder has a plain mkdir's mode under the umask (it was mkdtemp's 0700).
  {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    struct stat st {};
    ASSERT_EQ(::stat(out.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0777 & ~mask);
  }
  // The manifest keeps the band the poses were planned for (calibrate used its default).
  const Dataset planned = loadDataset(out / "dataset.yaml");
  const CellDescription cell_read = loadCell(cell_path);
  EXPECT_TRUE(planned.section_band_given);
  EXPECT_EQ(planned.section_band_low, cell_read.band_min);
  EXPECT_EQ(planned.section_band_high, cell_read.band_max);
  const test::CliRun check = runCli("check " + q(out / "dataset.yaml") + " --cell " + q(cell_path));
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
  EXPECT_NE(check.out.find("verdict: good"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("predicted error at the working volume"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("condition number"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("receiver visibility: 0 of 20 poses in the receiver's shadow"), std::string::npos)
      << check.out;
  // A cell that does not give the receiver: both commands say visibility was not checked.
  std::string text = test::readText(cell_path);
  const std::size_t at = text.find("  receiver: ");
  ASSERT_NE(at, std::string::npos) << text;
  text.erase(at, text.find('\n', at) + 1 - at);
  const fs::path blind = dir.path() / "blind.yaml";
  std::ofstream(blind) << text;
  const test::CliRun blind_plan = runCli("plan " + q(blind) + " -o " + q(dir.path() / "blind") + " --candidates 300");
  ASSERT_EQ(blind_plan.exit_code, 0) << blind_plan.err;
  // The cell's min_visible is said to go unused (it was silently ignored).
  EXPECT_NE(blind_plan.out.find("receiver visibility: not checked (the cell gives no scanner.receiver; min_visible is "
                                "not applied)"),
            std::string::npos)
      << blind_plan.out;
  const test::CliRun blind_check = runCli("check " + q(out / "dataset.yaml") + " --cell " + q(blind) + " -q");
  EXPECT_NE(blind_check.out.find("min_visible is not applied"), std::string::npos) << blind_check.out;
  // Fewer candidates than twice the poses: named as the option, not as a cell too narrow.
  const test::CliRun few = runCli("plan " + q(cell_path) + " -o " + q(dir.path() / "few") + " --candidates 39");
  EXPECT_EQ(few.exit_code, 2) << few.out;
  EXPECT_NE(few.err.find("--candidates 39: at least twice the poses planned (2 x 20 = 40)"), std::string::npos) << few.err;
  EXPECT_FALSE(fs::exists(dir.path() / "few"));
  // The same seed gives the same poses.
  const fs::path again = dir.path() / "again";
  ASSERT_EQ(runCli("plan " + q(cell_path) + " -o " + q(again) + " --seed 3 --candidates 800").exit_code, 0);
  EXPECT_EQ(test::readText(out / "poses.csv"), test::readText(again / "poses.csv"));
  EXPECT_EQ(test::readText(out / "plan.ls"), test::readText(again / "plan.ls"));

  // Weak: a stricter error budget than the prediction meets: exit 4, says why.
  const test::CliRun weak =
      runCli("check " + q(out / "dataset.yaml") + " --cell " + q(cell_path) + " --max-error 0.001 -q");
  EXPECT_EQ(weak.exit_code, 4) << weak.out << weak.err;
  EXPECT_NE(weak.out.find("verdict: usable but weak"), std::string::npos) << weak.out;
  EXPECT_NE(weak.out.find("exceeds 0.001 mm"), std::string::npos) << weak.out;
}

// plan writes its program with the cell's tool and user frame; import reads it back
// (the frames kept, or removed with their values) to the planned flange poses, and check
// converts kept frames with the cell's values.
TEST_F(PlanCheckCli, ProgramInTheCellsToolAndUserFrameRoundTripsThroughImport) {
  std::string text = test::readText(cell_path);
  text += "tool: {name: UTOOL 4, pose: [1.5, -2, 182, 0, 0, 90]}\n"
          "user_frame: {name: UFRAME 1, pose: [500, -200, 30, 5, -3, 30]}\n";
  const fs::path framed = dir.path() / "framed.yaml";
  std::ofstream(framed) << text;
  const fs::path out = dir.path() / "plan";
  const test::CliRun plan = runCli("plan " + q(framed) + " -o " + q(out) + " --seed 3 --poses 12 --candidates 400");
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find("program: the moves are the TCP of UTOOL 4 in UFRAME 1"), std::string::npos) << plan.out;
  const std::string ls = test::readText(out / "plan.ls");
  EXPECT_NE(ls.find("UFRAME_NUM=1 ;"), std::string::npos) << ls;
  EXPECT_NE(ls.find("UTOOL_NUM=4 ;"), std::string::npos) << ls;
  EXPECT_NE(ls.find("! TCP of UTOOL 4 in UFRAME 1 ;"), std::string::npos) << ls;
  EXPECT_NE(ls.find("UF : 1, UT : 4,"), std::string::npos) << ls;
  EXPECT_EQ(ls.find("UF : 0"), std::string::npos) << ls;
  const Dataset planned = loadDataset(out / "dataset.yaml");
  EXPECT_TRUE(planned.pose_tool.empty() && planned.pose_frame.empty());

  const test::CliRun list = runCli("import --list-poses --poses " + q(out / "plan.ls"));
  EXPECT_EQ(list.exit_code, 0) << list.err;
  EXPECT_NE(list.out.find("frames UTOOL 4 / UFRAME 1: 12 positions"), std::string::npos) << list.out;
  // Profiles to pair with (arcs of a 15 mm sphere; only the poses matter here).
  for (int i = 0; i < 12; ++i) {
    std::string csv = "x,z\n";
    for (int k = 0; k < 40; ++k) {
      const double a = 3.14159265358979323846 * (0.2 + 0.6 * k / 39.0);
      csv += std::to_string(10 * std::cos(a)) + "," + std::to_string(100 - 10 * std::sin(a)) + "\n";
    }
    char name[32];
    std::snprintf(name, sizeof name, "in/p%02d.csv", i);
    fs::create_directories(dir.path() / "in");
    std::ofstream(dir.path() / name) << csv;
  }
  const std::string common = " --poses " + q(out / "plan.ls") + " --setup eye-to-hand --radius 15 " + q(dir.path() / "in");
  const test::CliRun removed = runCli("import -q -o " + q(dir.path() / "flange") + common +
                                      " --tool 1.5,-2,182,0,0,90 --user-frame 500,-200,30,5,-3,30");
  ASSERT_EQ(removed.exit_code, 0) << removed.err;
  const Dataset back = loadDataset(dir.path() / "flange" / "dataset.yaml");
  ASSERT_EQ(back.samples.size(), planned.samples.size());
  // Fanuc's 3 decimals of mm and deg, the angles through the lever of the tool and frame
  // (|t| < 3 m here).
  const double kRound = 0.5e-3, kLever = 3000, kDeg = 3.14159265358979323846 / 180;
  for (std::size_t i = 0; i < back.samples.size(); ++i)
    EXPECT_LT((back.samples[i].T_BE.translation() - planned.samples[i].T_BE.translation()).norm(),
              std::sqrt(3.0) * kRound + 3 * kRound * kDeg * kLever)
        << i;
  // Kept frames: check converts them with the cell's values (the same cell), and refuses a
  // cell that does not name them.
  ASSERT_EQ(runCli("import -q -o " + q(dir.path() / "tcp") + common).exit_code, 0);
  const test::CliRun check = runCli("check -q " + q(dir.path() / "tcp" / "dataset.yaml") + " --cell " + q(framed));
  EXPECT_NE(check.out.find("poses: converted to the flange in the base with the cell's tool UTOOL 4 and user_frame UFRAME 1"),
            std::string::npos)
      << check.out << check.err;
  EXPECT_NE(check.out.find("in view: 12 of 12 poses"), std::string::npos) << check.out;
  const test::CliRun unframed = runCli("check -q " + q(dir.path() / "tcp" / "dataset.yaml") + " --cell " + q(cell_path));
  EXPECT_EQ(unframed.exit_code, 2);
  EXPECT_NE(unframed.err.find("the poses are the TCP of UTOOL 4 in the UFRAME 1 (poses.tool / poses.frame), but "),
            std::string::npos)
      << unframed.err;
  EXPECT_EQ(test::lineCount(unframed.err), 1) << unframed.err;
}

TEST_F(PlanCheckCli, DegenerateSetExitsTwoWithTheSolversWordsOnOneLine) {
  const fs::path out = dir.path() / "plan";
  ASSERT_EQ(runCli("plan " + q(cell_path) + " -o " + q(out) + " --seed 1 --candidates 800").exit_code, 0);
  // Same orientation at every pose, the sphere where the plan put it: translations only.
  Dataset ds = loadDataset(out / "dataset.yaml");
  const Eigen::Vector3d p_E = loadCell(cell_path).sphere_center;
  const Eigen::Matrix3d R0 = ds.samples[0].T_BE.linear();
  for (DatasetSample& s : ds.samples) {
    const Eigen::Vector3d q = s.T_BE * p_E;
    s.T_BE.linear() = R0;
    s.T_BE.translation() = q - R0 * p_E;
  }
  const fs::path bad = dir.path() / "bad" / "dataset.yaml";
  fs::create_directories(bad.parent_path());
  writeDatasetFiles(ds, bad, "poses.csv");
  const test::CliRun r = runCli("check " + q(bad) + " --cell " + q(cell_path));
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("the robot rotations are all equal"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("verdict: degenerate"), std::string::npos) << r.out;
}

// `check MANIFEST` with no --cell: what the poses alone determine, what a cell
// would add, and the documented exit codes.
TEST_F(PlanCheckCli, CheckRunsWithoutACell) {
  const fs::path out = dir.path() / "plan";
  ASSERT_EQ(runCli("plan " + q(cell_path) + " -o " + q(out) + " --seed 1 --candidates 800").exit_code, 0);
  const test::CliRun r = runCli("check " + q(out / "dataset.yaml"));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("poses alone (no cell)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rotation spread (RMS)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("a cell file (--cell, docs/planning.md) would add"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("verdict (poses alone): good"), std::string::npos) << r.out;
  Dataset ds = loadDataset(out / "dataset.yaml");
  const Eigen::Matrix3d R0 = ds.samples[0].T_BE.linear();
  for (DatasetSample& s : ds.samples) s.T_BE.linear() = R0;  // one orientation: degenerate
  const fs::path bad = dir.path() / "bad" / "dataset.yaml";
  fs::create_directories(bad.parent_path());
  writeDatasetFiles(ds, bad, "poses.csv");
  const test::CliRun d = runCli("check " + q(bad));
  EXPECT_EQ(d.exit_code, 2) << d.out << d.err;
  EXPECT_EQ(test::lineCount(d.err), 1) << d.err;
  EXPECT_NE(d.err.find("the robot rotations are all equal"), std::string::npos) << d.err;
  const test::CliRun c = runCli("check " + q(bad) + " --calibration x.yaml");
  EXPECT_EQ(c.exit_code, 2) << c.err;
  EXPECT_NE(c.err.find("usage error: --calibration needs --cell"), std::string::npos) << c.err;
}

TEST_F(PlanCheckCli, InvalidInputExitsTwoAndWritesNothing) {
  const test::CliRun missing = runCli("check " + q(dir.path() / "none.yaml") + " --cell " + q(cell_path));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_EQ(test::lineCount(missing.err), 1) << missing.err;
  EXPECT_NE(missing.err.find("none.yaml"), std::string::npos) << missing.err;

  const fs::path bad_cell = dir.path() / "bad.yaml";
  std::ofstream(bad_cell) << test::readText(cell_path) << "colour: red\n";
  const fs::path out = dir.path() / "out";
  const test::CliRun bad = runCli("plan " + q(bad_cell) + " -o " + q(out));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(test::lineCount(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("colour"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(out));
  // --seed -1 wrapped to 18446744073709551615 with exit 0 (a review): a usage error, as simulate's.
  const test::CliRun negative = runCli("plan " + q(cell_path) + " -o " + q(out) + " --seed -1");
  EXPECT_EQ(negative.exit_code, 2) << negative.out;
  EXPECT_NE(negative.err.find("usage error: --seed: must be a whole number in [0, 18446744073709551615], got '-1'"),
            std::string::npos)
      << negative.err;
  // Beyond 2^64 - 1 it was saturated to it, recorded as the seed (a review).
  const test::CliRun huge = runCli("plan " + q(cell_path) + " -o " + q(out) + " --seed 18446744073709551616");
  EXPECT_EQ(huge.exit_code, 2) << huge.out;
  EXPECT_NE(huge.err.find("got '18446744073709551616'"), std::string::npos) << huge.err;
  EXPECT_FALSE(fs::exists(out));
  // A leading zero was read as octal: --seed 010 planned seed 8 and recorded it (a review).
  const test::CliRun octal = runCli("plan " + q(cell_path) + " -o " + q(dir.path() / "octal") + " --seed 010");
  ASSERT_EQ(octal.exit_code, 0) << octal.err;
  EXPECT_NE(octal.out.find("seed 10;"), std::string::npos) << octal.out;

  fs::create_directories(out);
  std::ofstream(out / "keep.txt") << "x";
  const test::CliRun busy = runCli("plan " + q(cell_path) + " -o " + q(out) + " --candidates 100");
  EXPECT_EQ(busy.exit_code, 2);
  EXPECT_NE(busy.err.find("--force"), std::string::npos) << busy.err;
  EXPECT_TRUE(fs::exists(out / "keep.txt"));
  EXPECT_FALSE(fs::exists(out / "poses.csv"));
}

TEST_F(PlanCheckCli, APreviousCalibrationReplacesTheNominal) {
  const std::string sample = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand/dataset.yaml";
  const fs::path result = dir.path() / "sample.result.yaml";
  ASSERT_EQ(runCli("calibrate '" + sample + "' -o " + q(result) + " -q").exit_code, 0);
  const test::CliRun r = runCli("check '" + sample + "' --cell " + q(cell_path) + " --calibration " + q(result));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("in view: 20 of 20 poses"), std::string::npos) << r.out;
  // A result of the other setup is refused, naming it.
  CellDescription other = cellFromSimConfig(simPreset("eye-in-hand"));
  const fs::path other_cell = dir.path() / "eih.yaml";
  std::ofstream(other_cell) << formatCell(other);
  const test::CliRun bad = runCli("check '" + sample + "' --cell " + q(other_cell) + " --calibration " + q(result));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(test::lineCount(bad.err), 1) << bad.err;
  EXPECT_NE(r.out.find("nominal transform from"), std::string::npos) << r.out;
  // A manifest of another sphere than the cell's is named, not read as every pose out of view.
  std::string other_radius = test::readText(sample);
  other_radius.replace(other_radius.find("radius: 15"), 10, "radius: 25");
  std::ofstream(dir.path() / "r25.yaml") << other_radius;
  fs::copy_file(fs::path(sample).parent_path() / "poses.csv", dir.path() / "poses.csv",
                fs::copy_options::overwrite_existing);
  const test::CliRun mismatch = runCli("check " + q(dir.path() / "r25.yaml") + " --cell " + q(cell_path));
  EXPECT_EQ(mismatch.exit_code, 2) << mismatch.out;
  EXPECT_NE(mismatch.err.find("sphere radius 25 mm, but"), std::string::npos) << mismatch.err;
  // A refused calibration's transform is not used (formats.md: status failed).
  std::string text = test::readText(result);
  text.replace(text.find("status: ok"), 10, "status: failed");
  std::ofstream(dir.path() / "failed.result.yaml") << text;
  const test::CliRun failed =
      runCli("check '" + sample + "' --cell " + q(cell_path) + " --calibration " + q(dir.path() / "failed.result.yaml"));
  EXPECT_EQ(failed.exit_code, 2) << failed.out;
  EXPECT_NE(failed.err.find("the calibration was refused (status: failed)"), std::string::npos) << failed.err;
}

// A pose in the receiver's shadow is in view (its margin >= 0), not "OUT OF VIEW": the in-view
// count keeps it and says how many are usable; a pose seen too little to fit says so.
TEST_F(PlanCheckCli, AShadowedPoseIsInViewNotOutOfView) {
  const std::string cells = std::string(SPHERECAL_SOURCE_DIR) + "/samples/cells/eye-in-hand.cell.yaml";
  ASSERT_EQ(runCli("plan '" + cells + "' -o " + q(dir.path() / "eih") + " --seed 1 --candidates 300").exit_code, 0);
  std::string text = test::readText(cells);
  text.replace(text.find("receiver: [0, 30, 0]"), 20, "receiver: [0, -70, 0]");
  std::ofstream(dir.path() / "shadow.yaml") << text;
  const test::CliRun r = runCli("check " + q(dir.path() / "eih" / "dataset.yaml") + " --cell " + q(dir.path() / "shadow.yaml"));
  EXPECT_NE(r.out.find("in view: 20 of 20 poses ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("in view, too little seen"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("OUT OF VIEW"), std::string::npos) << r.out;
}

TEST_F(PlanCheckCli, HelpHasAnExampleAndTheExitCodes) {
  for (const char* cmd : {"plan", "check"}) {
    const test::CliRun r = runCli(std::string(cmd) + " --help");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("Example: spherecal " + std::string(cmd)), std::string::npos) << r.out;
  }
  EXPECT_NE(runCli("check --help").out.find("4 usable but weak"), std::string::npos);
  EXPECT_NE(runCli("--help").out.find("4 usable but weak"), std::string::npos);
}

}  // namespace
}  // namespace spherecal
