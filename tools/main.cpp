// SPDX-License-Identifier: BSD-3-Clause
// The spherecal executable: one binary, subcommands registered by tools/*.cpp.
#include <unistd.h>

#include <algorithm>
#include <iostream>
#include <memory>

#include <pcl/console/print.h>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/types.h"

namespace spherecal::cli {

std::vector<CommandSpec>& commandRegistry() {
  static std::vector<CommandSpec> registry;
  return registry;
}

StepReporter::StepReporter(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1) {}

void StepReporter::step(std::size_t index, std::size_t total, const std::string& what) {
  if (quiet_) return;
  std::string line = "[" + std::to_string(index) + "/" + std::to_string(total) + "] " + what;
  if (tty_) {
    std::cerr << "\r\033[K" << line << std::flush;
    open_line_ = true;
  } else {
    std::cerr << line << '\n';
  }
}

void StepReporter::done() {
  if (open_line_) std::cerr << "\r\033[K" << std::flush;
  open_line_ = false;
}

/// The one stderr line of an error: control characters escaped, and capped. Messages quote
/// input through quoteInput already (80 characters); this is the backstop for paths and
/// anything else that reached a message whole.
std::string oneLine(const std::string& message) {
  constexpr std::size_t kMaxMessageChars = 2000;
  std::string out;
  for (const char c : message) {
    if (out.size() >= kMaxMessageChars) return out + "...";
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else out += c;
  }
  return out;
}

}  // namespace spherecal::cli

int main(int argc, char** argv) {
  using namespace spherecal::cli;
  // PCL's own console messages would add lines to our one-line errors (we report failures
  // ourselves, with file and reason).
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  CLI::App app{"spherecal: calibrate a line laser profile scanner against a robot with a "
               "precision sphere.\n"
               "Exit codes: 0 success, 2 usage error or invalid input, 1 internal failure\n"
               "(batch: also 3 when a dataset failed, 130/143 after SIGINT/SIGTERM).",
               "spherecal"};
  app.set_version_flag("--version", std::string("spherecal ") + spherecal::version());
  app.require_subcommand(1);
  app.allow_extras(false);

  auto& registry = commandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const CommandSpec& a, const CommandSpec& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, RunFn>> commands;
  for (const CommandSpec& spec : registry) {
    CLI::App* sub = app.add_subcommand(spec.name, spec.description);
    commands.emplace_back(sub, spec.setup(*sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help / --version print to stdout and exit 0; usage errors are one line, exit 2.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "spherecal: usage error: " << oneLine(e.what()) << " (see --help)\n";
    return 2;
  }
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) return run();
  } catch (const spherecal::Error& e) {
    std::cerr << "spherecal: error: " << oneLine(e.what()) << '\n';
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "spherecal: error: " << oneLine(e.what()) << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "spherecal: internal error: " << oneLine(e.what()) << '\n';
    return 1;
  }
  return 1;
}
