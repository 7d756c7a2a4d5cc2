// SPDX-License-Identifier: BSD-3-Clause
// `spherecal batch` interrupted: SIGKILL mid-run then a rerun loses nothing and leaves no
// partial file; SIGINT / SIGTERM finish the datasets in flight and write the summary.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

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

}  // namespace
