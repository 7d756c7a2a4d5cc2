// SPDX-License-Identifier: BSD-3-Clause
// `spherecal batch` end to end: a tree with good and broken datasets, resume, --force,
// --jobs 2 == --jobs 1, --shard coverage and --merge, SIGKILL / SIGINT / SIGTERM, and the
// summary CSV library functions.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "spherecal/calibration/batch.h"
#include "spherecal/error.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::SummaryTable;
using spherecal::test::CliRun;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

void writeText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

/// Small simulated datasets (8 profiles of 200 points) so the suite stays fast. Simulated
/// once per preset and seed, then copied.
const fs::path& baseDataset(const std::string& preset, std::uint64_t seed) {
  static TempDir cache;
  static std::map<std::string, fs::path> made;
  const std::string key = preset + "-" + std::to_string(seed);
  auto it = made.find(key);
  if (it != made.end()) return it->second;
  spherecal::SimConfig config = spherecal::simPreset(preset);
  config.n_calibrate = 8;
  config.n_verify = 2;
  config.scanner.points = 200;
  const spherecal::SimulatedDataset sim = spherecal::simulate(config, seed);
  const fs::path dir = cache / key;
  spherecal::writeSimulatedDataset(sim, dir, spherecal::PoseConvention::Quaternion,
                                   spherecal::PcdEncoding::Binary);
  return made.emplace(key, dir).first->second;
}

/// Copy a simulated dataset to `dir` (manifest renamed to `manifest_name`).
fs::path addDataset(const fs::path& dir, const std::string& manifest_name = "dataset.yaml",
                    const std::string& preset = "clean", std::uint64_t seed = 1) {
  fs::create_directories(dir);
  fs::copy(baseDataset(preset, seed), dir, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  if (manifest_name != "dataset.yaml") fs::rename(dir / "dataset.yaml", dir / manifest_name);
  return dir / manifest_name;
}

/// Every data line of poses.csv gets the rotation of the first (pure translations).
void sameRotation(const fs::path& poses) {
  std::ifstream in(poses);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  in.close();
  const auto& header = rows.at(0);
  std::ofstream out(poses);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const bool rot = header[c] == "qw" || header[c] == "qx" || header[c] == "qy" || header[c] == "qz";
      out << (c ? "," : "") << (r > 1 && rot ? rows[1][c] : rows[r][c]);
    }
    out << '\n';
  }
}

/// Expected status and a fragment of the message, per dataset.
struct Expect {
  std::string status, message_part;
};

/// The tree of the issue: good datasets and each kind of bad input.
std::map<std::string, Expect> makeTree(const fs::path& root) {
  std::map<std::string, Expect> e;
  addDataset(root / "cell_a/2024-01");
  e["cell_a/2024-01/dataset.yaml"] = {"ok", ""};
  addDataset(root / "cell_a/2024-02", "session.yml", "clean", 2);
  e["cell_a/2024-02/session.yml"] = {"ok", ""};
  addDataset(root / "cell_b", "dataset.yaml", "eye-in-hand", 3);
  e["cell_b/dataset.yaml"] = {"ok", ""};
  addDataset(root / "top", "top.yaml", "clean", 4);
  e["top/top.yaml"] = {"ok", ""};

  // Broken YAML (still recognisable by its key): failed, not silently ignored.
  writeText(root / "broken/yaml/dataset.yaml", "spherecal_dataset: 1\nsetup: [eye-to-hand\n");
  e["broken/yaml/dataset.yaml"] = {"failed", "dataset.yaml"};
  // Unknown key.
  fs::path m = addDataset(root / "broken/unknown_key");
  std::ofstream(m, std::ios::app) << "colour: blue\n";
  e["broken/unknown_key/dataset.yaml"] = {"failed", "colour"};
  // Missing poses CSV.
  m = addDataset(root / "broken/missing_poses");
  fs::remove(m.parent_path() / "poses.csv");
  e["broken/missing_poses/dataset.yaml"] = {"failed", "poses.csv"};
  // A PCD that is not one.
  m = addDataset(root / "broken/bad_pcd");
  writeText(m.parent_path() / "scans/000.pcd", "this is not a point cloud\n");
  e["broken/bad_pcd/dataset.yaml"] = {"failed", "000.pcd"};
  // A missing scan.
  m = addDataset(root / "broken/missing_scan");
  fs::remove(m.parent_path() / "scans/001.pcd");
  e["broken/missing_scan/dataset.yaml"] = {"failed", "001.pcd"};
  // A bad CSV row.
  m = addDataset(root / "broken/bad_row");
  {
    std::string text = readText(m.parent_path() / "poses.csv");
    const auto second_line = text.find('\n') + 1;
    const auto comma = text.find(',', second_line);
    text.insert(comma + 1, "x");  // the x column becomes "x<number>"
    writeText(m.parent_path() / "poses.csv", text);
  }
  e["broken/bad_row/dataset.yaml"] = {"failed", "poses.csv:2"};
  // Degenerate poses: one rotation for all samples, sphere centre unknown.
  m = addDataset(root / "broken/degenerate");
  sameRotation(m.parent_path() / "poses.csv");
  e["broken/degenerate/dataset.yaml"] = {"failed", "dataset.yaml"};

  // Not datasets: other YAML files are ignored.
  writeText(root / "notes/other.yaml", "foo: 1\n");
  writeText(root / "notes/readme.txt", "spherecal_dataset: 1\n");
  return e;
}

std::size_t column(const SummaryTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.header.size(); ++i)
    if (t.header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

/// dataset -> row, without the timing column.
std::map<std::string, std::vector<std::string>> rowsByDataset(const SummaryTable& t) {
  const std::size_t elapsed = column(t, "elapsed_s");
  std::map<std::string, std::vector<std::string>> out;
  for (auto row : t.rows) {
    row.erase(row.begin() + static_cast<long>(elapsed));
    out[row[0]] = row;
  }
  return out;
}

std::vector<fs::path> filesUnder(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(e.path());
  }
  return out;
}

std::vector<fs::path> temporariesUnder(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path());
  return out;
}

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
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper --no-loo");
  EXPECT_NE(run.out.find("2 ok, 1 failed, 0 skipped"), std::string::npos) << run.out;

  // The broken dataset fixed: exit 0.
  fs::copy_file(root / "a/poses.csv", root / "c/poses.csv");
  run = runCli("batch " + q(root) + " -o " + q(out) + " --quiet --method paper --no-loo");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("1 ok, 0 failed, 2 skipped"), std::string::npos) << run.out;
}

std::map<std::string, Expect> makeGoodTree(const fs::path& root, int n) {
  std::map<std::string, Expect> e;
  for (int i = 0; i < n; ++i) {
    const std::string rel = "site" + std::to_string(i % 3) + "/run" + std::to_string(i);
    addDataset(root / rel, "dataset.yaml", i % 4 == 3 ? "eye-in-hand" : "clean", 1 + i % 3);
    e[rel + "/dataset.yaml"] = {"ok", ""};
  }
  return e;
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

TEST(CliBatch, RemovesStaleTemporariesOfItsOwnFilesOnly) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out";
  addDataset(root / "a");
  // Leftovers of a SIGKILLed run (hidden temporaries of atomic writes), and files that are
  // not ours to remove.
  writeText(out / "a/.dataset.result.yaml.tmp.999999.0", "spherecal_calibration: 1\nsetu");
  writeText(out / ".summary.csv.tmp.999999.3", "dataset,sta");
  writeText(out / "a/.other.yaml.tmp.1.0", "keep");
  writeText(out / "a/notes.tmp.txt", "keep");
  const CliRun run = runCli("batch " + q(root) + " -o " + q(out) + " --no-loo");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("removed 2 stale temporary"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out / "a/.dataset.result.yaml.tmp.999999.0"));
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
pid_t spawnCli(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(SPHERECAL_BIN));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(SPHERECAL_BIN, argv.data());
    ::_exit(127);
  }
  return pid;
}

int waitExit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Waits until at least `n` results exist under `out` (or the process ended).
std::size_t waitForResults(const fs::path& out, std::size_t n, pid_t pid) {
  for (int i = 0; i < 120000; ++i) {
    std::size_t count = 0;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.size() > 12 && name.compare(name.size() - 12, 12, ".result.yaml") == 0) ++count;
    }
    if (count >= n) return count;
    int status;
    if (::waitpid(pid, &status, WNOHANG) == pid) return count;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return 0;
}

constexpr int kKillTreeSize = 30;

TEST(CliBatch, SigkillMidRunThenRerunLosesNothingAndLeavesNoPartialFile) {
  TempDir dir;
  const fs::path root = dir / "archive", out = dir / "out", ref = dir / "ref";
  makeGoodTree(root, kKillTreeSize);
  ASSERT_EQ(runCli("batch " + q(root) + " -o " + q(ref) + " --quiet").exit_code, 0);

  for (std::size_t kill_after : {1u, 5u}) {
    SCOPED_TRACE("kill after " + std::to_string(kill_after) + " results");
    fs::remove_all(out);
    const pid_t pid = spawnCli({"batch", root.string(), "-o", out.string(), "--jobs", "2"}, dir / "log");
    const std::size_t at_kill = waitForResults(out, kill_after, pid);
    ::kill(pid, SIGKILL);
    EXPECT_EQ(waitExit(pid), 128 + SIGKILL) << "the batch ended before it could be killed";
    EXPECT_LT(at_kill, static_cast<std::size_t>(kKillTreeSize));
    // Every file with a final name parses: no partial result.
    const std::size_t finished = filesUnder(out, ".result.yaml").size();
    for (const fs::path& r : filesUnder(out, ".result.yaml")) {
      SCOPED_TRACE(r.string());
      EXPECT_NO_THROW(spherecal::readResult(r));
      EXPECT_EQ(readText(r), readText(ref / r.lexically_relative(out)));
    }
    if (fs::exists(out / "summary.csv")) {
      EXPECT_NO_THROW(spherecal::readSummary(out / "summary.csv"));
    }

    const CliRun rerun = runCli("batch " + q(root) + " -o " + q(out) + " --jobs 2 --quiet");
    EXPECT_EQ(rerun.exit_code, 0) << rerun.err;
    const auto results = filesUnder(out, ".result.yaml");
    EXPECT_EQ(results.size(), static_cast<std::size_t>(kKillTreeSize));
    for (const fs::path& r : results)
      EXPECT_EQ(readText(r), readText(ref / r.lexically_relative(out))) << r;
    EXPECT_TRUE(temporariesUnder(out).empty());
    const SummaryTable t = spherecal::readSummary(out / "summary.csv");
    EXPECT_EQ(t.rows.size(), static_cast<std::size_t>(kKillTreeSize));
    // What finished before the kill is not redone.
    std::size_t skipped = 0;
    for (const auto& row : t.rows) skipped += row[1] == "skipped";
    EXPECT_EQ(skipped, finished);
    EXPECT_GE(finished, at_kill);
  }
}

TEST(CliBatch, SigintAndSigtermFinishInFlightAndWriteTheSummary) {
  TempDir dir;
  const fs::path root = dir / "archive";
  makeGoodTree(root, kKillTreeSize);
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig == SIGINT ? "SIGINT" : "SIGTERM");
    const fs::path out = dir / ("out" + std::to_string(sig));
    const pid_t pid = spawnCli({"batch", root.string(), "-o", out.string(), "--jobs", "2", "--quiet"},
                               dir / "log");
    waitForResults(out, 2, pid);
    ::kill(pid, sig);
    const int code = waitExit(pid);
    EXPECT_EQ(code, sig == SIGINT ? 130 : 143) << readText(dir / "log");
    const std::string log = readText(dir / "log");
    EXPECT_NE(log.find(sig == SIGINT ? "interrupted by SIGINT" : "interrupted by SIGTERM"), std::string::npos) << log;
    const SummaryTable t = spherecal::readSummary(out / "summary.csv");
    EXPECT_GE(t.rows.size(), 2u);
    EXPECT_LT(t.rows.size(), static_cast<std::size_t>(kKillTreeSize));
    // Every listed dataset finished (in flight ones included) and has its result.
    for (const auto& row : t.rows) {
      EXPECT_EQ(row[1], "ok") << row[0];
      EXPECT_NO_THROW(spherecal::readResult(out / row[column(t, "result")])) << row[0];
    }
    EXPECT_EQ(filesUnder(out, ".result.yaml").size(), t.rows.size());
  }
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
