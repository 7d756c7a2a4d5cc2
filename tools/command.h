// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Subcommand registry: each tools/<name>.cpp registers itself with a static
/// CommandRegistrar, so adding a subcommand touches no other file.
#include <chrono>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"

namespace spherecal::cli {

/// A combination of options the parser cannot judge alone (a missing option that another one
/// makes required, two that exclude each other): main prints it as CLI11's own usage errors,
/// `spherecal: usage error: WHAT (see --help)`, exit 2.
class UsageError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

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

/// How the report pages ask for the dataset (ReportOptions::dataset_hint): the spelling of
/// `spherecal report`'s option, for every command that writes a report.
inline constexpr const char* kReportDatasetHint = "--dataset MANIFEST";

struct CommandRegistrar {
  CommandRegistrar(std::string name, std::string description, int order, SetupFn setup) {
    commandRegistry().push_back({std::move(name), std::move(description), order, std::move(setup)});
  }
};

/// Progress of a per-profile job on stderr. On a TTY one line redrawn in place (at most
/// 10 times a second) with the count, the rate and the ETA:
/// `fit 7/30 profiles, 412 profiles/s, ETA 0:00  scans/007.pcd`; nothing when stderr is
/// not a TTY (logs stay clean). `verbose`: one line per step instead (`[7/30] fit
/// scans/007.pcd`), TTY or not. `quiet`: nothing.
class StepReporter {
public:
  explicit StepReporter(bool quiet, bool verbose = false, std::string unit = "profiles");
  ~StepReporter() { done(); }  ///< also on an exception: the error line starts clean
  StepReporter(const StepReporter&) = delete;
  StepReporter& operator=(const StepReporter&) = delete;
  /// Step `index` (1-based) of `total` starts; `what` is e.g. "fit scans/007.pcd".
  void step(std::size_t index, std::size_t total, const std::string& what);
  void done();

private:
  bool quiet_ = false, verbose_ = false, tty_ = false;
  bool open_line_ = false;
  std::string unit_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  double last_draw_ = -1;
};

/// CLI11's PositiveNumber / NonNegativeNumber, with a message that says the bound and the
/// value ("must be > 0, got '0'") instead of their range to the largest double.
inline CLI::Validator numberAbove(double bound, bool inclusive) {
  const std::string rule = std::string(inclusive ? ">= " : "> ") + (bound == 0 ? "0" : std::to_string(bound));
  return CLI::Validator(
      [bound, inclusive, rule](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v)) return "'" + text + "' is not a number";
        if (!(inclusive ? v >= bound : v > bound)) return "must be " + rule + ", got '" + text + "'";
        return std::string();
      },
      "NUMBER " + rule);
}

/// calibrate's and batch's --no-loo and --fast-loo, which exclude each other.
inline void addLeaveOneOutFlags(CLI::App& app, bool& no_loo, bool& fast_loo) {
  CLI::Option* const skip = app.add_flag("--no-loo", no_loo, "skip the leave-one-out error (faster)");
  app.add_flag("--fast-loo", fast_loo,
               "models' leave-one-out folds from the full solutions (faster; within 1e-6 of the "
               "default's on the presets and real sets, up to 88 % off on sets of 6-20 samples: "
               "bench/README.md \"Folds from the full solution\")")
      ->excludes(skip);
}

/// A random seed: a whole number in [0, 2^64 - 1] (CLI11 saturated larger ones to 2^64 - 1 and
/// wrapped -1 to it: another seed than the one typed, recorded as if it were).
inline CLI::Validator seedValue() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        // Leading zeros dropped: CLI11 reads "010" as octal 8.
        std::string digits = text;
        while (digits.size() > 1 && digits[0] == '0') digits.erase(0, 1);
        const bool whole = !digits.empty() && digits.size() <= 20 &&
                           digits.find_first_not_of("0123456789") == std::string::npos;
        if (!whole || (digits.size() == 20 && digits > "18446744073709551615"))
          return "must be a whole number in [0, 18446744073709551615], got '" + text + "'";
        text = digits;
        return std::string();
      },
      "UINT64");
}

/// A path option that may not be given empty (`-o ''`: calibrate and verify exited 0 and wrote
/// nothing, apply and report failed only at the rename).
inline CLI::Validator nonEmptyPath() {
  return CLI::Validator([](std::string& text) { return text.empty() ? std::string("an empty path") : std::string(); },
                        "PATH");
}

/// "m:ss" or "h:mm:ss"; "?" for a negative or absurd value (an ETA before any rate).
std::string formatDuration(double seconds);

/// `text` with control characters (terminal escapes in a crafted scan name) shown as '?'.
std::string printable(const std::string& text);
/// The one stderr line of an error message (control characters escaped, capped: main.cpp).
std::string oneLine(const std::string& message);

}  // namespace spherecal::cli
