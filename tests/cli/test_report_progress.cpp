// SPDX-License-Identifier: BSD-3-Clause
// Progress of calibrate / apply: on a terminal one updating line with count,
// rate and ETA; no per-profile lines unless --verbose; --quiet silences it. The terminal
// is a pseudo-terminal from util-linux `script`.
#include <gtest/gtest.h>

#include <cstdlib>

#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::test::CliRun;
using spherecal::test::lineCount;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

const std::string kSampleDir = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand";
constexpr int kProfiles = 30;  // the sample's poses.csv rows

using spherecal::test::q;

/// Run spherecal with stdout and stderr on a pseudo-terminal; returns what it printed.
std::string onTerminal(const TempDir& dir, const std::string& args) {
  const fs::path out = dir / "tty.out";
  const std::string inner = std::string("'") + SPHERECAL_BIN + "' " + args;
  // `script` takes the command as one argument: the inner quotes are escaped for it.
  std::string quoted;
  for (char c : inner) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  const std::string cmd = "timeout 60 script -qfec '" + quoted + "' /dev/null >" + q(out.string()) + " 2>&1 </dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return readText(out);
}

bool haveScript() { return std::system("command -v script >/dev/null 2>&1") == 0; }

TEST(ReportProgress, NoPerProfileLinesOffATerminalUnlessVerbose) {
  TempDir dir;
  const std::string base = "calibrate " + q(kSampleDir + "/dataset.yaml") + " -o " + q((dir / "r.yaml").string()) + " --no-loo";
  CliRun run = runCli(base);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << run.err;
  run = runCli(base + " --verbose");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(lineCount(run.err), kProfiles) << run.err;
  EXPECT_NE(run.err.find("[1/30] fit scans/000.pcd\n"), std::string::npos) << run.err;
  run = runCli(base + " --verbose --quiet");
  EXPECT_TRUE(run.err.empty()) << run.err;
}

TEST(ReportProgress, OneUpdatingLineWithRateAndEtaOnATerminal) {
  if (!haveScript()) GTEST_SKIP() << "util-linux script not installed";
  TempDir dir;
  const std::string calibrate =
      "calibrate " + q(kSampleDir + "/dataset.yaml") + " -o " + q((dir / "r.yaml").string()) + " --no-loo";
  std::string tty = onTerminal(dir, calibrate);
  EXPECT_NE(tty.find("\r\033[Kfit 1/30 profiles"), std::string::npos) << tty;
  EXPECT_NE(tty.find("profiles/s, ETA "), std::string::npos) << tty;
  EXPECT_EQ(tty.find("[1/30]"), std::string::npos) << tty;        // no per-profile lines
  EXPECT_NE(tty.find("result written to"), std::string::npos);  // the result still printed
  tty = onTerminal(dir, calibrate + " --quiet");
  EXPECT_EQ(tty.find("profiles/s"), std::string::npos) << tty;
  tty = onTerminal(dir, "apply " + q((dir / "r.yaml").string()) + " " + q(kSampleDir + "/dataset.yaml") + " -o " +
                            q((dir / "c.pcd").string()));
  EXPECT_NE(tty.find("\r\033[Kapply 1/30 profiles"), std::string::npos) << tty;
  EXPECT_NE(tty.find("ETA "), std::string::npos) << tty;
}

}  // namespace
