// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Subcommand registry: each tools/<name>.cpp registers itself with a static
/// CommandRegistrar, so adding a subcommand touches no other file.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace spherecal::cli {

/// Runs a parsed subcommand; returns the exit code (0 ok, 2 invalid input, 1 internal).
using RunFn = std::function<int()>;
/// Adds the options to `app` (the subcommand) and returns its runner. Option storage must
/// outlive the call: keep it in a std::shared_ptr captured by the runner.
using SetupFn = std::function<RunFn(CLI::App& app)>;

struct CommandSpec {
  std::string name, description;
  int order;  ///< position in --help
  SetupFn setup;
};

std::vector<CommandSpec>& commandRegistry();

struct CommandRegistrar {
  CommandRegistrar(std::string name, std::string description, int order, SetupFn setup) {
    commandRegistry().push_back({std::move(name), std::move(description), order, std::move(setup)});
  }
};

/// Progress lines on stderr (`[7/30] fit scans/007.pcd`): redrawn in place on a TTY, one
/// line each otherwise, nothing with quiet.
class StepReporter {
public:
  explicit StepReporter(bool quiet);
  ~StepReporter() { done(); }  ///< also on an exception: the error line starts clean
  StepReporter(const StepReporter&) = delete;
  StepReporter& operator=(const StepReporter&) = delete;
  void step(std::size_t index, std::size_t total, const std::string& what);
  void done();

private:
  bool quiet_ = false;
  bool tty_ = false;
  bool open_line_ = false;
};

}  // namespace spherecal::cli
