// SPDX-License-Identifier: BSD-3-Clause
// docs/batch.md's GNU parallel recipe, run as written: the shell block under "### GNU
// parallel" is taken from the doc itself (so the doc cannot drift from what works), run with
// Debian's `parallel` over an archive of simulated datasets, and its merged summary and
// results must equal a single unsharded run's.
#include <cstdlib>
#include <map>
#include <regex>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/calibration/batch.h"
#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

using spherecal::test::q;

/// The first ```sh block after `heading` in `markdown`.
std::string shellBlockAfter(const std::string& markdown, const std::string& heading) {
  const auto at = markdown.find(heading);
  if (at == std::string::npos) return "";
  const auto open = markdown.find("```sh\n", at);
  if (open == std::string::npos) return "";
  const auto close = markdown.find("```", open + 6);
  return markdown.substr(open + 6, close - open - 6);
}

/// Summary rows keyed by dataset, without the elapsed_s column (the one that may differ).
std::map<std::string, std::vector<std::string>> rows(const fs::path& summary) {
  const spherecal::SummaryTable t = spherecal::readSummary(summary);
  std::size_t elapsed = t.header.size();
  for (std::size_t i = 0; i < t.header.size(); ++i)
    if (t.header[i] == "elapsed_s") elapsed = i;
  std::map<std::string, std::vector<std::string>> out;
  for (std::vector<std::string> row : t.rows) {
    if (elapsed < row.size()) row.erase(row.begin() + static_cast<long>(elapsed));
    out[row[0]] = row;
  }
  return out;
}

std::set<std::string> resultFiles(const fs::path& out) {
  std::set<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(out))
    if (e.path().string().size() > 12 && e.path().string().rfind(".result.yaml") == e.path().string().size() - 12)
      files.insert(e.path().lexically_relative(out).string());
  return files;
}

TEST(CliBatchParallel, DocumentedGnuParallelRecipeEqualsOneRun) {
  if (std::system("command -v parallel >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "GNU parallel is not installed (scripts/install-deps installs it)";
  const std::string recipe =
      shellBlockAfter(readText(fs::path(SPHERECAL_SOURCE_DIR) / "docs/batch.md"), "### GNU parallel");
  ASSERT_THAT(recipe, ::testing::HasSubstr("parallel"));
  ASSERT_THAT(recipe, ::testing::HasSubstr("--merge"));

  TempDir dir;
  const fs::path archive = dir / "archive";
  int n = 0;
  for (const char* preset : {"paper", "clean", "hard", "eye-in-hand"})
    for (int seed : {1, 2}) {
      const fs::path d = archive / preset / ("seed" + std::to_string(seed));
      const auto sim = runCli("simulate --preset " + std::string(preset) + " --seed " + std::to_string(seed) +
                              " --calibrate 12 --verify 3 --quiet -o " + q(d));
      ASSERT_EQ(sim.exit_code, 0) << sim.err;
      ++n;
    }

  // The recipe as documented, with the build's `spherecal` first on PATH.
  const fs::path bin_dir = fs::path(SPHERECAL_BIN).parent_path();
  const std::string cmd = "cd " + q(dir.path()) + " && PATH=" + q(bin_dir) + ":\"$PATH\" sh -e -c " +
                          q(recipe) + " >" + q(dir / "recipe.log") + " 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_EQ(status, 0) << readText(dir / "recipe.log");

  // One unsharded run from the same folder (results record the manifest path as given).
  const std::string one = "cd " + q(dir.path()) + " && " + q(SPHERECAL_BIN) +
                          " batch archive -o single --jobs 1 --quiet >/dev/null 2>&1";
  ASSERT_EQ(std::system(one.c_str()), 0);
  const auto merged = rows(dir / "out/summary.csv");
  EXPECT_EQ(merged.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(merged, rows(dir / "single/summary.csv"));
  // Each shard wrote its own summary, and together the shards did every dataset once.
  std::size_t shard_rows = 0, shards = 0;
  for (const auto& e : fs::directory_iterator(dir / "out"))
    if (std::regex_match(e.path().filename().string(), std::regex(R"(summary\.shard-\d+-of-\d+\.csv)"))) {
      ++shards;
      shard_rows += rows(e.path()).size();
    }
  EXPECT_EQ(shards, 3u);
  EXPECT_EQ(shard_rows, static_cast<std::size_t>(n));
  const std::set<std::string> files = resultFiles(dir / "out");
  EXPECT_EQ(files, resultFiles(dir / "single"));
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    EXPECT_TRUE(readText(dir / "out" / f) == readText(dir / "single" / f));
  }
}

}  // namespace
