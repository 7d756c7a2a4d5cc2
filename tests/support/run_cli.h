// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Runs the real spherecal executable for CLI tests: exit code, stdout and stderr.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "support/temp_dir.h"

namespace spherecal::test {

struct CliRun {
  int exit_code = -1;
  std::string out, err;
};



/// `p` quoted for the shell (single quotes; a ' inside is closed, escaped and reopened), for
/// the argument strings runCli pastes.
inline std::string q(const std::filesystem::path& p) {
  std::string s = "'";
  for (char c : p.string()) s += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return s + "'";
}

/// Runs `SPHERECAL_BIN args` through the shell (args are pasted as given: quote them).
inline CliRun runCli(const std::string& args) {
  static int counter = 0;
  const auto base = std::filesystem::temp_directory_path() /
                    ("spherecal-cli-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  const std::string out = base.string() + ".out", err = base.string() + ".err";
  const std::string cmd = std::string("'") + SPHERECAL_BIN + "' " + args + " >'" + out + "' 2>'" + err + "' </dev/null";
  const int status = std::system(cmd.c_str());
  CliRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  run.out = readText(out);
  run.err = readText(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return run;
}

/// Number of lines of a text (a last line without newline counts).
inline int lineCount(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  if (!text.empty() && text.back() != '\n') ++n;
  return n;
}

}  // namespace spherecal::test
