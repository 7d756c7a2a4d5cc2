// SPDX-License-Identifier: BSD-3-Clause
// `spherecal batch` end to end: a tree with good and broken datasets, resume, --force,
// --jobs 2 == --jobs 1, --shard coverage and --merge, and the summary CSV library functions
// (SIGKILL / SIGINT / SIGTERM: test_cli_batch_signals.cpp).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>

#include "spherecal/calibration/batch.h"
#include "spherecal/error.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"
#include "support/batch_tree.h"
#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::SummaryTable;
using spherecal::test::CliRun;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;
using namespace spherecal::test::batch;  // NOLINT(google-build-using-namespace): the tree helpers

using spherecal::test::q;

TEST(CliBatch, TreeWithBrokenDatasetsGivesTheRightSummaryAndExitCode) {
  TempDir dir;
  const fs::path root = dir / "archive";
  const std::map<std::string, Expect> expected = makeTree(root);
  // OUT inside ROOT, holding a stray manifest: must not be picked up.
  const fs::path out = root / "out";
  addDataset(out / "stray");

  const CliRun run = runCli("batch " + q(root) + " -o " + q(out) + " --jobs 2 --no-loo");
  EXPECT_EQ(run.exit_code, 3) << run.err;
  EXPECT_NE(run.out.find("4 ok, 7 failed, 0 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(spherecal::test::lineCount(run.out), 1) << run.out;
  // Plain (non-TTY) progress and the failures on stderr.
  EXPECT_NE(run.err.find("datasets/s"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("failed: broken/bad_pcd/dataset.yaml"), std::string::npos) << run.err;

  const SummaryTable t = spherecal::readSummary(out / "summary.csv");
  const std::vector<std::string> first5 = {"dataset", "status", "message", "rms", "max"};
  EXPECT_EQ(std::vector<std::string>(t.header.begin(), t.header.begin() + 5), first5);
  ASSERT_EQ(t.rows.size(), expected.size());
  std::vector<std::string> order;
  for (const auto& row : t.rows) order.push_back(row[0]);
  EXPECT_TRUE(std::is_sorted(order.begin(), order.end()));
  for (const auto& row : t.rows) {
    SCOPED_TRACE(row[0]);
    ASSERT_TRUE(expected.count(row[0])) << "unexpected dataset";
    const Expect& x = expected.at(row[0]);
    EXPECT_EQ(row[1], x.status) << row[2];
    const fs::path result = out / row[column(t, "result")];
    if (x.status == "ok") {
      EXPECT_EQ(row[2], "");
      EXPECT_GT(std::stod(row[3]), 0.0);
      EXPECT_GE(std::stod(row[4]), std::stod(row[3]));
      const spherecal::CalibrationResult r = spherecal::readResult(result);
      // The summary holds 9 significant digits (%.9g): half a unit of the 9th digit.
      EXPECT_NEAR(std::stod(row[3]), r.calibrate.rms, 5e-9 * r.calibrate.rms);
      EXPECT_EQ(std::stoi(row[column(t, "profiles")]), 10);
    } else {
      EXPECT_NE(row[2].find(x.message_part), std::string::npos) << row[2];
      EXPECT_EQ(row[3], "");
      EXPECT_EQ(row[4], "");
      EXPECT_EQ(row[column(t, "result")], "");
    }
  }
  // Results at the same relative path, NAME.result.yaml.
  EXPECT_TRUE(fs::exists(out / "cell_a/2024-02/session.result.yaml"));
  EXPECT_TRUE(fs::exists(out / "top/top.result.yaml"));
  EXPECT_EQ(filesUnder(out, ".result.yaml").size(), 4u);
  EXPECT_TRUE(temporariesUnder(out).empty());
}

TEST(CliBatch, RerunSkipsUpToDateResultsAndForceRecalibrates) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "a");
  addDataset(root / "b", "dataset.yaml", "clean", 2);
  const fs::path broken = addDataset(root / "c");
  fs::remove(broken.parent_path() / "poses.csv");

  CliRun run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 3) << run.err;
  EXPECT_EQ(run.err, "");
  auto first = rowsByDataset(spherecal::readSummary(out / "summary.csv"));

  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 3) << run.err;
  EXPECT_NE(run.out.find("0 ok, 1 failed, 2 skipped"), std::string::npos) << run.out;
  SummaryTable t = spherecal::readSummary(out / "summary.csv");
  auto second = rowsByDataset(t);
  for (const std::string d : {"a/dataset.yaml", "b/dataset.yaml"}) {
    SCOPED_TRACE(d);
    EXPECT_EQ(second[d][1], "skipped");
    EXPECT_EQ(second[d][2], "up to date");
    // Figures read back from the result equal those of the run that made it.
    for (std::size_t c = 3; c < second[d].size(); ++c) {
      EXPECT_EQ(second[d][c], first[d][c]) << t.header[c];
    }
  }
  EXPECT_EQ(second["c/dataset.yaml"][1], "failed");

  // A scan newer than the result makes its dataset stale; the others stay skipped.
  const fs::path scan = root / "b/scans/003.pcd";
  fs::last_write_time(out / "b/dataset.result.yaml", fs::last_write_time(scan) - std::chrono::seconds(1));
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --no-loo");
  second = rowsByDataset(spherecal::readSummary(out / "summary.csv"));
  EXPECT_EQ(second["a/dataset.yaml"][1], "skipped");
  EXPECT_EQ(second["b/dataset.yaml"][1], "ok");

  // A different method is not up to date either; --force recalibrates everything.
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --force --no-loo");
  EXPECT_NE(run.out.find("2 ok, 1 failed, 0 skipped"), std::string::npos) << run.out;
  // (paper-baseline: paper refuses these 10-sample sets, whose in-band sections are too few
  // for its affine; SectionBand.PaperRefusesTooFewInBandSamples...)
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper-baseline --no-loo");
  EXPECT_NE(run.out.find("2 ok, 1 failed, 0 skipped"), std::string::npos) << run.out;

  // The broken dataset fixed: exit 0.
  fs::copy_file(root / "a/poses.csv", root / "c/poses.csv");
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper-baseline --no-loo");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("1 ok, 0 failed, 2 skipped"), std::string::npos) << run.out;
  // The root spelled another way is the same archive: still up to date.
  run = runCli("batch " + q(root.string() + "/.") + " -o " + q(out) + " --quiet --method paper-baseline --no-loo");
  EXPECT_NE(run.out.find("0 ok, 0 failed, 3 skipped"), std::string::npos) << run.out;
  // Results without leave-one-out are not those of a default run, which computes them; they
  // are then up to date for it.
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper-baseline");
  EXPECT_NE(run.out.find("3 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  EXPECT_TRUE(spherecal::readResult(out / "a/dataset.result.yaml").loo_mean.has_value());
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper-baseline");
  EXPECT_NE(run.out.find("0 ok, 0 failed, 3 skipped"), std::string::npos) << run.out;
  // Another archive with the same layout and older files (a restore that kept the times):
  // OUT's results are another manifest's, so they are not up to date.
  const fs::path other = dir / "other";
  fs::copy(root, other, fs::copy_options::recursive);
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(other))
    fs::last_write_time(e.path(), fs::last_write_time(out / "a/dataset.result.yaml") - std::chrono::hours(1));
  run = runCli("batch " + q(other) + " -o " + q(out) + " --quiet --method paper-baseline");
  EXPECT_NE(run.out.find("3 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(fs::path(spherecal::readResult(out / "a/dataset.result.yaml").dataset), other / "a/dataset.yaml");
}


/// The summary's rows without elapsed_s (wall time), by dataset.
std::map<std::string, std::vector<std::string>> rowsWithoutTime(const fs::path& summary) {
  const SummaryTable t = spherecal::readSummary(summary);
  const std::size_t e = column(t, "elapsed_s");
  std::map<std::string, std::vector<std::string>> out;
  for (std::vector<std::string> r : t.rows) {
    r.erase(r.begin() + static_cast<std::ptrdiff_t>(e));
    out[r[0]] = r;
  }
  return out;
}

// A re-run read every up-to-date result back to rebuild its row: 93 % of a re-run, which took
// longer than calibrating the archive without leave-one-out (docs/batch.md). The row record
// beside each result (.NAME.row) gives the same row, and is believed only for the result it
// was made with, under the same run key.
TEST(CliBatch, RowRecordsGiveTheResultsRowsAndAreBelievedOnlyForTheirResult) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "a");
  addDataset(root / "b", "dataset.yaml", "clean", 2);
  const std::string cmd = "batch " + q(root) + " -o " + q(out) + " --quiet --no-loo";
  ASSERT_EQ(runCli(cmd).exit_code, 0);
  const fs::path result = out / "a/dataset.result.yaml", record = out / "a/.dataset.result.yaml.row";
  ASSERT_TRUE(fs::exists(record));
  ASSERT_TRUE(fs::exists(out / "b/.dataset.result.yaml.row"));
  CliRun run = runCli(cmd);
  EXPECT_NE(run.out.find("0 ok, 0 failed, 2 skipped"), std::string::npos) << run.out;
  const auto from_records = rowsWithoutTime(out / "summary.csv");
  // Without the records the rows come from the results: the same rows, and the records are
  // written again.
  fs::remove(record);
  fs::remove(out / "b/.dataset.result.yaml.row");
  run = runCli(cmd);
  EXPECT_NE(run.out.find("0 ok, 0 failed, 2 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(rowsWithoutTime(out / "summary.csv"), from_records);
  EXPECT_TRUE(fs::exists(record));
  // A result edited after its record (another size): the record is not believed.
  std::string text = readText(result);
  const std::size_t at = text.find("rms: ", text.find("calibrate: {"));
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find(',', at) - at, "rms: 0.5");
  writeText(result, text);
  run = runCli(cmd);
  EXPECT_NE(run.out.find("0 ok, 0 failed, 2 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(rowsWithoutTime(out / "summary.csv").at("a/dataset.yaml")[3], "0.5");
  // An edit of the same length with the mtime put back (touch -r; a rewrite within one tick
  // of a coarse-mtime file system): size and mtime agree, the ctime does not.
  {
    const fs::file_time_type t = fs::last_write_time(result);
    std::string same_length = readText(result);
    const std::size_t at5 = same_length.find("rms: 0.5,");
    ASSERT_NE(at5, std::string::npos);
    same_length.replace(at5, 9, "rms: 0.7,");
    ASSERT_EQ(runCli(cmd).exit_code, 0);  // the record now describes the 0.5 file
    writeText(result, same_length);
    fs::last_write_time(result, t);
    run = runCli(cmd);
    EXPECT_EQ(rowsWithoutTime(out / "summary.csv").at("a/dataset.yaml")[3], "0.7");
  }
  // A malformed record is not believed either: the result is read (the row stays its 0.7)
  // and the record written again. (The row alone cannot tell: the record held 0.7 too.)
  writeText(record, "spherecal-batch-row 2\tjunk\n");
  run = runCli(cmd);
  EXPECT_EQ(rowsWithoutTime(out / "summary.csv").at("a/dataset.yaml")[3], "0.7");
  EXPECT_NE(readText(record), "spherecal-batch-row 2\tjunk\n");
  EXPECT_EQ(readText(record).rfind("spherecal-batch-row 2\t", 0), 0u) << readText(record);
  // Another run key (a default run after --no-loo): recalibrated, as without records, and a
  // failing dataset loses its record with its result.
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet");
  EXPECT_NE(run.out.find("2 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  fs::remove(root / "a/poses.csv");
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet");
  EXPECT_NE(run.out.find("0 ok, 1 failed, 1 skipped"), std::string::npos) << run.out;
  EXPECT_FALSE(fs::exists(result));
  EXPECT_FALSE(fs::exists(record));
}

// A --fast-loo result was "up to date" for a default run (the result did not say which folds
// made it), so a default run after it kept the approximate figures. The result now says
// `folds: from-full`, and each run recalibrates the other's results, with or without records.
TEST(CliBatch, FastLooAndDefaultResultsAreEachOthersToRedo) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "a");
  const fs::path result = out / "a/dataset.result.yaml", record = out / "a/.dataset.result.yaml.row";
  const std::string base = "batch " + q(root) + " -o " + q(out) + " --quiet";
  CliRun run = runCli(base + " --fast-loo");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  EXPECT_NE(readText(result).find(", folds: from-full}\n"), std::string::npos) << readText(result);
  run = runCli(base + " --fast-loo");
  EXPECT_NE(run.out.find("0 ok, 0 failed, 1 skipped"), std::string::npos) << run.out;
  fs::remove(record);  // from the result itself too
  run = runCli(base + " --fast-loo");
  EXPECT_NE(run.out.find("0 ok, 0 failed, 1 skipped"), std::string::npos) << run.out;
  ASSERT_TRUE(fs::exists(record));
  run = runCli(base);
  EXPECT_NE(run.out.find("1 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(readText(result).find("folds:"), std::string::npos) << readText(result);
  run = runCli(base);
  EXPECT_NE(run.out.find("0 ok, 0 failed, 1 skipped"), std::string::npos) << run.out;
  fs::remove(record);
  run = runCli(base + " --fast-loo");
  EXPECT_NE(run.out.find("1 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  // --fast-loo with --no-loo: a usage error, nothing run.
  fs::remove_all(out);
  run = runCli(base + " --fast-loo --no-loo");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("excludes"), std::string::npos) << run.err;
  run = runCli(base + " --fast-loo --method paper");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("usage error: --fast-loo needs method best"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));
}

// A manifest path the result's YAML cannot hold byte for byte gets no row record, or the record
// and the result would name different manifests. An overlong sequence (C0 AF, a disguised
// '/') is not UTF-8 for the YAML writer, which writes it \xC0\xAF; a looser check (lead and
// continuation bytes only) took it for UTF-8.
TEST(CliBatch, NoRowRecordForAPathTheResultCannotHold) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "ok");
  addDataset(root / std::string("over\xC0\xAFlong"));
  ASSERT_EQ(runCli("batch " + q(root) + " -o " + q(out) + " --quiet --no-loo").exit_code, 0);
  EXPECT_TRUE(fs::exists(out / "ok/.dataset.result.yaml.row"));
  EXPECT_TRUE(fs::exists(out / std::string("over\xC0\xAFlong") / "dataset.result.yaml"));
  EXPECT_FALSE(fs::exists(out / std::string("over\xC0\xAFlong") / ".dataset.result.yaml.row"));
}

// Two archives with one layout, each run with a relative ROOT from its own folder into one
// OUT: the results named their manifest relative ("A/a/dataset.yaml"), which the second run
// resolved against its own folder, so the other archive's results passed as up to date and
// its figures were kept (found by a review, 2026-12-25). Manifests are absolute now.
TEST(CliBatch, ARelativeRootFromAnotherFolderIsAnotherArchive) {
  TempDir dir;
  const fs::path out = dir / "out";
  addDataset(dir / "x/A/a");
  addDataset(dir / "y/A/a", "dataset.yaml", "clean", 2);
  struct Cwd {
    fs::path saved = fs::current_path();
    ~Cwd() { fs::current_path(saved); }
  } restore;
  fs::current_path(dir / "x");
  CliRun run = runCli("batch A -o " + q(out) + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(fs::path(spherecal::readResult(out / "a/dataset.result.yaml").dataset), dir / "x/A/a/dataset.yaml");
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(dir / "y"))
    fs::last_write_time(e.path(), fs::last_write_time(out / "a/dataset.result.yaml") - std::chrono::hours(1));
  fs::current_path(dir / "y");
  run = runCli("batch A -o " + q(out) + " --quiet --no-loo");
  EXPECT_NE(run.out.find("1 ok, 0 failed, 0 skipped"), std::string::npos) << run.out;
  EXPECT_EQ(fs::path(spherecal::readResult(out / "a/dataset.result.yaml").dataset), dir / "y/A/a/dataset.yaml");
}

TEST(CliBatch, JobsTwoEqualsJobsOne) {
  TempDir dir;
  const fs::path root = dir / "archive";
  makeTree(root);
  makeGoodTree(root / "more", 6);
  const CliRun one = runCli("batch " + q(root) + " -o " + q(dir / "out1") + " --jobs 1 --quiet");
  const CliRun two = runCli("batch " + q(root) + " -o " + q(dir / "out2") + " --jobs 2 --quiet");
  EXPECT_EQ(one.exit_code, 3) << one.err;
  EXPECT_EQ(two.exit_code, 3) << two.err;
  const auto a = rowsByDataset(spherecal::readSummary(dir / "out1/summary.csv"));
  const auto b = rowsByDataset(spherecal::readSummary(dir / "out2/summary.csv"));
  EXPECT_EQ(a.size(), 17u);
  EXPECT_EQ(a, b);
  const auto results = filesUnder(dir / "out1", ".result.yaml");
  EXPECT_EQ(results.size(), 10u);
  for (const fs::path& r : results) {
    SCOPED_TRACE(r.string());
    const fs::path other = dir / "out2" / r.lexically_relative(dir / "out1");
    EXPECT_EQ(readText(r), readText(other));
  }
}

// runBatch writes the results on a thread of its own: a result that cannot be written still
// fails its row alone (with the reason, no result file), the rows stay in input order and the
// progress callback sees every dataset once.
// Found by a hostile-input review: run as a user who cannot read a dataset's folder or its
// manifest, batch passed over both without a word (skip_permission_denied; a manifest it
// could not open did not look like one) and exited 0. Each is now a failed row with the
// reason. Needs root to make the user (setpriv to nobody): root itself reads everything.
TEST(CliBatch, UnreadableFoldersAndManifestsAreFailedRowsNotSkipped) {
  if (::geteuid() != 0 || std::system("command -v setpriv >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "needs root and setpriv (util-linux) to run batch as another user";
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  for (const char* name : {"ok", "locked", "unreadable"}) addDataset(root / name);
  fs::create_directories(out);
  for (const fs::path& p : {dir.path(), root, out}) fs::permissions(p, fs::perms::all);
  fs::permissions(root / "locked", fs::perms::none);
  fs::permissions(root / "unreadable" / "dataset.yaml", fs::perms::none);
  const std::string cmd = "setpriv --reuid=65534 --regid=65534 --clear-groups '" + std::string(SPHERECAL_BIN) +
                          "' batch " + q(root) + " -o " + q(out) + " --no-loo --quiet >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  fs::permissions(root / "locked", fs::perms::owner_all);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3) << "some datasets failed";
  const SummaryTable t = spherecal::readSummary(out / "summary.csv");
  std::map<std::string, std::pair<std::string, std::string>> rows;
  for (const auto& row : t.rows) rows[row[0]] = {row[1], row[2]};
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows["ok/dataset.yaml"].first, "ok");
  EXPECT_EQ(rows["locked/"].first, "failed");
  EXPECT_NE(rows["locked/"].second.find("cannot list this folder (Permission denied)"), std::string::npos)
      << rows["locked/"].second;
  // An output folder it cannot write in: exit 2 at once, before any dataset is calibrated (every
  // row failed after the whole run, and no summary was written).
  const fs::path ro = dir / "readonly";
  fs::create_directories(ro);
  fs::permissions(ro, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                          fs::perms::others_exec);
  const std::string ro_cmd = "setpriv --reuid=65534 --regid=65534 --clear-groups '" + std::string(SPHERECAL_BIN) +
                             "' batch " + q(root / "ok") + " -o " + q(ro) + " --no-loo --quiet 2>" + q(dir / "ro.err");
  const int ro_status = std::system(ro_cmd.c_str());
  ASSERT_TRUE(WIFEXITED(ro_status));
  EXPECT_EQ(WEXITSTATUS(ro_status), 2);
  EXPECT_NE(readText(dir / "ro.err").find(ro.string() + ": cannot write in the output folder: Permission denied"),
            std::string::npos) << readText(dir / "ro.err");
  EXPECT_TRUE(fs::is_empty(ro));
  EXPECT_EQ(rows["unreadable/dataset.yaml"].first, "failed");
  EXPECT_NE(rows["unreadable/dataset.yaml"].second.find("ermission denied"), std::string::npos)
      << rows["unreadable/dataset.yaml"].second;
}

// Found by a hostile-input review: batch replaced its own inputs where calibrate refuses to.
// --summary naming a dataset's poses CSV replaced it with the summary; with OUT = ROOT a
// manifest x.result.yaml beside x.yaml was replaced by x's result, and a poses CSV named
// dataset.result.yaml by the result (a failed row would have removed it); --summary naming a
// folder was refused only after every dataset had been calibrated.
TEST(CliBatch, NeverReplacesAnInputAndChecksTheSummaryFirst) {
  TempDir dir;
  const fs::path root = dir / "archive";
  addDataset(root / "a");
  const std::string poses = readText(root / "a" / "poses.csv");
  const CliRun onto = runCli("batch " + q(root) + " -o " + q(dir / "out") + " --no-loo --quiet --summary " +
                             q(root / "a" / "poses.csv"));
  EXPECT_EQ(onto.exit_code, 2);
  EXPECT_NE(onto.err.find("poses.csv: --summary: exists and is not a batch summary"), std::string::npos) << onto.err;
  EXPECT_EQ(readText(root / "a" / "poses.csv"), poses);
  fs::create_directories(dir / "folder");
  const CliRun folder = runCli("batch " + q(root) + " -o " + q(dir / "out") + " --no-loo --quiet --summary " +
                               q(dir / "folder"));
  EXPECT_EQ(folder.exit_code, 2);
  EXPECT_NE(folder.err.find("not a regular file"), std::string::npos) << folder.err;
  EXPECT_TRUE(filesUnder(dir / "out", ".result.yaml").empty()) << "refused before any dataset ran";
  // OUT = ROOT: a manifest at another's result path, and a poses CSV named like a result.
  const fs::path b = addDataset(root / "b", "x.yaml");
  fs::copy_file(b, root / "b" / "x.result.yaml");
  const std::string manifest_b = readText(root / "b" / "x.result.yaml");
  fs::rename(root / "a" / "poses.csv", root / "a" / "dataset.result.yaml");
  {
    std::string m = readText(root / "a" / "dataset.yaml");
    m.replace(m.find("poses.csv"), 9, "dataset.result.yaml");
    writeText(root / "a" / "dataset.yaml", m);
  }
  const CliRun same = runCli("batch " + q(root) + " -o " + q(root) + " --no-loo --quiet");
  EXPECT_EQ(same.exit_code, 3) << same.err;
  EXPECT_EQ(readText(root / "a" / "dataset.result.yaml"), poses);
  EXPECT_EQ(readText(root / "b" / "x.result.yaml"), manifest_b);
  const SummaryTable t = spherecal::readSummary(root / "summary.csv");
  std::map<std::string, std::string> status;
  for (const auto& row : t.rows) status[row[0]] = row[1] + ": " + row[2];
  EXPECT_NE(status["a/dataset.yaml"].find("failed: " + (root / "a" / "dataset.result.yaml").string() +
                                          ": exists and is not a calibration result"),
            std::string::npos) << status["a/dataset.yaml"];
  EXPECT_NE(status["b/x.yaml"].find("exists and is not a calibration result"), std::string::npos) << status["b/x.yaml"];
  // A FIFO or an empty folder at a result path: the row fails and it stays (batch removed it).
  TempDir other;
  addDataset(other / "archive" / "f");
  addDataset(other / "archive" / "g");
  fs::create_directories(other / "out" / "f");
  ASSERT_EQ(::mkfifo((other / "out" / "f" / "dataset.result.yaml").c_str(), 0600), 0);
  fs::create_directories(other / "out" / "g" / "dataset.result.yaml");
  const CliRun fifo = runCli("batch " + q(other / "archive") + " -o " + q(other / "out") + " --no-loo --quiet");
  EXPECT_EQ(fifo.exit_code, 3) << fifo.err;
  EXPECT_EQ(fs::status(other / "out" / "f" / "dataset.result.yaml").type(), fs::file_type::fifo);
  EXPECT_TRUE(fs::is_directory(other / "out" / "g" / "dataset.result.yaml"));
}

TEST(CliBatch, AResultThatCannotBeWrittenFailsItsRowOnly) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  for (const char* name : {"a", "b", "c", "d"}) addDataset(root / name);
  writeText(out / "b", "a file where b's result folder must go\n");
  const std::vector<spherecal::BatchDataset> datasets = spherecal::discoverDatasets(root, out);
  ASSERT_EQ(datasets.size(), 4u);
  spherecal::BatchOptions options;
  options.jobs = 2;
  options.leave_one_out = false;
  std::vector<std::size_t> done;
  options.progress = [&](const spherecal::BatchProgress& p) { done.push_back(p.done); };
  const spherecal::BatchReport report = spherecal::runBatch(datasets, out, options);
  EXPECT_EQ(done, (std::vector<std::size_t>{1, 2, 3, 4}));
  ASSERT_EQ(report.rows.size(), 4u);
  EXPECT_EQ(report.ok, 3u);
  EXPECT_EQ(report.failed, 1u);
  for (std::size_t i = 0; i < 4; ++i) {
    const spherecal::BatchRow& row = report.rows[i];
    SCOPED_TRACE(row.dataset);
    EXPECT_EQ(row.dataset, datasets[i].relative);
    EXPECT_GT(row.elapsed_s, 0.0);
    if (row.dataset == "b/dataset.yaml") {
      EXPECT_EQ(row.status, spherecal::BatchStatus::Failed);
      EXPECT_NE(row.message.find((out / "b").string() + ": cannot create directory"), std::string::npos)
          << row.message;
      EXPECT_TRUE(row.result.empty());
      EXPECT_EQ(row.profiles, 10u);
    } else {
      EXPECT_EQ(row.status, spherecal::BatchStatus::Ok) << row.message;
      EXPECT_TRUE(fs::is_regular_file(out / row.result)) << row.result;
    }
  }
  EXPECT_TRUE(temporariesUnder(out).empty());
}

/// Minor page faults of the children waited for so far (the shell and what it ran).
long childMinorFaults() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return u.ru_minflt;
}

// Regression: batch set M_TRIM_THRESHOLD, which also froze glibc's mmap threshold at 128 KiB,
// so every 3m x 3m temporary of a 100-sample solve was mmapped and unmapped again: ~5,000
// page faults per dataset (1.6 M on 300 datasets, 40 % of the CPU). With the threshold raised
// a dataset costs a few faults; the process itself ~2,000.
TEST(CliBatch, LargeDatasetsDoNotFaultTheirTemporariesInAgain) {
#if defined(SPHERECAL_CLI_INSTRUMENTED) || !defined(__GLIBC__)
  GTEST_SKIP() << "the executable does not allocate through glibc's malloc here";
#endif
  TempDir dir;
  spherecal::SimConfig config = spherecal::simPreset("clean");
  config.n_calibrate = 100;
  config.n_verify = 0;
  config.scanner.points = 100;
  const spherecal::SimulatedDataset sim = spherecal::simulate(config, 3);
  for (int k = 0; k < 4; ++k)
    spherecal::writeSimulatedDataset(sim, dir / "archive" / ("d" + std::to_string(k)),
                                     spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  for (const char* jobs : {"1", "2"}) {
    SCOPED_TRACE(std::string("--jobs ") + jobs);
    const long before = childMinorFaults();
    const CliRun run = runCli("batch " + q(dir / "archive") + " -o " + q(dir / "out") + " --jobs " + jobs +
                              " --force --quiet");
    const long faults = childMinorFaults() - before;
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_LT(faults, 10000) << "4 datasets of 100 profiles";
  }
}

TEST(CliBatch, ShardsCoverEveryDatasetOnceAndMergeToTheFullSummary) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  std::map<std::string, Expect> expected = makeGoodTree(root, 9);
  const fs::path bad = addDataset(root / "bad");
  fs::remove(bad.parent_path() / "poses.csv");
  expected["bad/dataset.yaml"] = {"failed", "poses.csv"};

  const CliRun full = runCli("batch " + q(root) + " -o " + q(dir / "full") + " --quiet --no-loo");
  ASSERT_EQ(full.exit_code, 3) << full.err;
  for (unsigned n : {1u, 3u, 4u}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    fs::remove_all(out);
    std::map<std::string, int> seen;
    std::string summaries;
    for (unsigned k = 1; k <= n; ++k) {
      const CliRun run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --no-loo --shard " +
                                std::to_string(k) + "/" + std::to_string(n));
      ASSERT_TRUE(run.exit_code == 0 || run.exit_code == 3) << run.err;
      const fs::path s = n > 1 ? out / ("summary.shard-" + std::to_string(k) + "-of-" + std::to_string(n) + ".csv")
                               : out / "summary.csv";
      for (const auto& row : spherecal::readSummary(s).rows) {
        ++seen[row[0]];
        // The documented rule: FNV-1a 64 of the relative path, modulo N, is K - 1.
        EXPECT_EQ(spherecal::fnv1a64(row[0]) % n, k - 1) << row[0];
      }
      summaries += " " + q(s);
    }
    EXPECT_EQ(seen.size(), expected.size());
    for (const auto& [d, count] : seen) EXPECT_EQ(count, 1) << d;

    const CliRun merge = runCli("batch --merge" + summaries + " -o " + q(dir / "merged"));
    EXPECT_EQ(merge.exit_code, 3) << merge.err;  // the merged summary has a failed row
    EXPECT_EQ(rowsByDataset(spherecal::readSummary(dir / "merged/summary.csv")),
              rowsByDataset(spherecal::readSummary(dir / "full/summary.csv")));
    if (n == 3) {
      // A row of no batch's status (an edited summary) is refused, not counted as nothing.
      const fs::path s1 = out / "summary.shard-1-of-3.csv";
      SummaryTable t1 = spherecal::readSummary(s1);
      if (!t1.rows.empty()) {
        t1.rows[0][1] = "weird";
        writeText(dir / "weird.csv", spherecal::summaryTableToCsv(t1));
        const CliRun weird = runCli("batch --merge " + q(dir / "weird.csv") + " -o " + q(dir / "m3.csv"));
        EXPECT_EQ(weird.exit_code, 2);
        EXPECT_NE(weird.err.find("status 'weird', expected ok, failed or skipped"), std::string::npos) << weird.err;
        EXPECT_FALSE(fs::exists(dir / "m3.csv"));
      }
    }
    if (n > 1) {
      // The same shard twice overlaps: refused, naming the dataset and both files.
      const std::string s1 = q(out / ("summary.shard-1-of-" + std::to_string(n) + ".csv"));
      const CliRun twice = runCli("batch --merge " + s1 + " " + s1 + " -o " + q(dir / "m2.csv"));
      if (!spherecal::readSummary(out / ("summary.shard-1-of-" + std::to_string(n) + ".csv")).rows.empty()) {
        EXPECT_EQ(twice.exit_code, 2);
        EXPECT_NE(twice.err.find("is in both"), std::string::npos) << twice.err;
        EXPECT_FALSE(fs::exists(dir / "m2.csv"));
      }
    }
  }
  // Stable under added datasets: existing datasets keep their shard.
  const auto before = spherecal::discoverDatasets(root, out, spherecal::BatchShard{2, 4});
  addDataset(root / "new/one");
  addDataset(root / "new/two");
  const auto after = spherecal::discoverDatasets(root, out, spherecal::BatchShard{2, 4});
  std::set<std::string> after_set;
  for (const auto& d : after) after_set.insert(d.relative);
  for (const auto& d : before) EXPECT_TRUE(after_set.count(d.relative)) << d.relative;
}

// x.yaml and x.yml in one folder share a result path. In different shards each shard saw only
// its own and both wrote the one result; now the second in path order fails in its shard, as
// in one unsharded run.
TEST(CliBatch, AStemClashIsFoundWhateverShardsTheManifestsFallIn) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  writeText(root / "clash/dataset.yaml", "spherecal_dataset: 1\n");
  writeText(root / "clash/dataset.yml", "spherecal_dataset: 1\n");
  writeText(root / "clash/notes.yml", "not a manifest\n");
  unsigned n = 2;
  while (spherecal::fnv1a64("clash/dataset.yaml") % n == spherecal::fnv1a64("clash/dataset.yml") % n) ++n;
  std::map<std::string, std::string> collision;
  for (unsigned k = 1; k <= n; ++k)
    for (const spherecal::BatchDataset& d : spherecal::discoverDatasets(root, out, spherecal::BatchShard{k, n}))
      collision[d.relative] = d.collision;
  ASSERT_EQ(collision.size(), 2u);
  EXPECT_EQ(collision["clash/dataset.yaml"], "");
  EXPECT_NE(collision["clash/dataset.yml"].find("is also the result of clash/dataset.yaml"), std::string::npos)
      << collision["clash/dataset.yml"];
  // And unsharded, the same.
  const auto all = spherecal::discoverDatasets(root, out);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].collision, "");
  EXPECT_EQ(all[1].collision, collision["clash/dataset.yml"]);
  // A relative ROOT: the same (the message named no manifest, and which one failed was not
  // path order; found by a report review).
  const fs::path cwd = fs::current_path();
  fs::current_path(dir.path());
  const auto relative = spherecal::discoverDatasets("archive", "out");
  fs::current_path(cwd);
  ASSERT_EQ(relative.size(), 2u);
  EXPECT_EQ(relative[0].relative, "clash/dataset.yaml");
  EXPECT_EQ(relative[0].collision, "");
  EXPECT_NE(relative[1].collision.find("is also the result of clash/dataset.yaml (rename"), std::string::npos)
      << relative[1].collision;
}

TEST(CliBatch, RemovesStaleTemporariesOfItsOwnFilesOnly) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "a");
  // Leftovers of a SIGKILLed run (hidden temporaries of atomic writes), and files that are
  // not ours to remove.
  writeText(out / "a/.dataset.result.yaml.tmp.999999.0", "spherecal_calibration: 1\nsetu");
  writeText(out / "a/..dataset.result.yaml.row.tmp.999999.1", "spherecal-batch-row 1\t");
  writeText(out / ".summary.csv.tmp.999999.3", "dataset,sta");
  writeText(out / "a/.other.yaml.tmp.1.0", "keep");
  writeText(out / "a/notes.tmp.txt", "keep");
  // A stem holding ".tmp." itself: its temporaries were missed (the name was cut at its first
  // ".tmp.").
  addDataset(root / "t", "x.tmp.y.yaml");
  writeText(out / "t/.x.tmp.y.result.yaml.tmp.999999.2", "spherecal_calibration: 1\n");
  const CliRun run = runCli("batch " + q(root) + " -o " + q(out) + " --no-loo");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("removed 4 stale temporary"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out / "t/.x.tmp.y.result.yaml.tmp.999999.2"));
  EXPECT_FALSE(fs::exists(out / "a/.dataset.result.yaml.tmp.999999.0"));
  EXPECT_FALSE(fs::exists(out / "a/..dataset.result.yaml.row.tmp.999999.1"));
  EXPECT_FALSE(fs::exists(out / ".summary.csv.tmp.999999.3"));
  EXPECT_TRUE(fs::exists(out / "a/.other.yaml.tmp.1.0"));
  EXPECT_TRUE(fs::exists(out / "a/notes.tmp.txt"));
  EXPECT_NO_THROW(spherecal::readResult(out / "a/dataset.result.yaml"));
}

TEST(CliBatch, UsageErrors) {
  TempDir dir;
  CliRun run = runCli("batch " + q(dir / "nope") + " -o " + q(dir / "out"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("nope"), std::string::npos) << run.err;
  for (const std::string bad : {"0/3", "4/3", "1/0", "a/2", "3"}) {
    run = runCli("batch " + q(dir.path()) + " -o " + q(dir / "out") + " --shard " + bad);
    EXPECT_EQ(run.exit_code, 2) << bad;
    EXPECT_NE(run.err.find("--shard " + bad), std::string::npos) << run.err;
  }
  writeText(dir / "bad.csv", "name,status\nx,ok\n");
  run = runCli("batch --merge " + q(dir / "bad.csv") + " -o " + q(dir / "m"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("bad.csv:1"), std::string::npos) << run.err;
  run = runCli("batch --help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("Exit codes"), std::string::npos);
  EXPECT_NE(run.out.find("143"), std::string::npos);
}

/// Starts the binary in the background (stdout/stderr to files); returns its pid.
// An interrupted run's summary keeps the previous summary's rows of the datasets it did not
// start (their results are untouched); before, a second interrupted run dropped them, 4 of 20
// rows left while all 20 results stood.
TEST(BatchSummary, AnInterruptedRunKeepsThePreviousRowsOfWhatItDidNotStart) {
  TempDir dir;
  const fs::path path = dir / "summary.csv";
  auto row = [](const std::string& d, double rms) {
    spherecal::BatchRow r;
    r.dataset = d;
    r.status = spherecal::BatchStatus::Ok;
    r.calibrate = spherecal::ResidualStats{};
    r.calibrate->rms = rms;
    return r;
  };
  spherecal::writeSummary({row("a", 1), row("b", 2), row("c", 3)}, path);
  spherecal::writeSummaryKeeping({row("b", 20)}, {"a", "c"}, path);
  const SummaryTable t = spherecal::readSummary(path);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][0], "a");
  EXPECT_EQ(t.rows[0][3], "1");
  EXPECT_EQ(t.rows[1][3], "20");  // the dataset it ran: its new row
  EXPECT_EQ(t.rows[2][0], "c");
  // A dataset not started that the previous summary did not have has no row (it never ran);
  // nothing to keep without a previous summary.
  spherecal::writeSummaryKeeping({row("b", 20)}, {"d"}, path);
  EXPECT_EQ(spherecal::readSummary(path).rows.size(), 1u);
  spherecal::writeSummaryKeeping({row("b", 20)}, {"a"}, dir / "new.csv");
  EXPECT_EQ(spherecal::readSummary(dir / "new.csv").rows.size(), 1u);
}

TEST(BatchSummary, CsvQuotingRoundTrips) {
  spherecal::BatchRow r;
  r.dataset = "b/with,comma.yaml";
  r.status = spherecal::BatchStatus::Failed;
  r.message = "poses.csv:3: bad \"qw\" value\nsecond line";
  spherecal::BatchRow ok;
  ok.dataset = "a/dataset.yaml";
  ok.status = spherecal::BatchStatus::Ok;
  ok.calibrate = spherecal::ResidualStats{20, 0.0125, 0.011, 0.031};
  ok.translation = Eigen::Vector3d(1, 2, 3);
  ok.rotation_deg = Eigen::Vector3d(0, 0, 90);
  TempDir dir;
  spherecal::writeSummary({r, ok}, dir / "s.csv");
  const SummaryTable t = spherecal::readSummary(dir / "s.csv");
  EXPECT_EQ(t.header, spherecal::summaryColumns());
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0][0], "a/dataset.yaml");  // sorted
  EXPECT_EQ(t.rows[0][3], "0.0125");
  EXPECT_EQ(t.rows[0][6], "20");
  EXPECT_EQ(t.rows[1][0], r.dataset);
  EXPECT_EQ(t.rows[1][2], r.message);
  EXPECT_EQ(t.rows[1][1], "failed");
  // Truncated quoted field: error naming the file and line.
  writeText(dir / "t.csv", "dataset,status\n\"a,ok\n");
  try {
    spherecal::readSummary(dir / "t.csv");
    FAIL() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("t.csv:2"), std::string::npos) << e.what();
  }
}

TEST(BatchSummary, Fnv1a64KnownValuesAndShardParsing) {
  EXPECT_EQ(spherecal::fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(spherecal::fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(spherecal::fnv1a64("foobar"), 0x85944171f73967e8ull);
  const spherecal::BatchShard s = spherecal::parseShard("3/8");
  EXPECT_EQ(s.index, 3u);
  EXPECT_EQ(s.count, 8u);
  EXPECT_THROW(spherecal::parseShard("9/8"), spherecal::InvalidInput);
}

}  // namespace
