// SPDX-License-Identifier: BSD-3-Clause
// The spherecal executable: one binary, subcommands registered by tools/*.cpp.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <vector>

#include <pcl/console/print.h>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/types.h"

namespace spherecal::cli {

std::vector<CommandSpec>& commandRegistry() {
  static std::vector<CommandSpec> registry;
  return registry;
}

StepReporter::StepReporter(bool quiet, bool verbose, std::string unit)
    : quiet_(quiet), verbose_(verbose), tty_(::isatty(STDERR_FILENO) == 1), unit_(std::move(unit)) {}

void StepReporter::step(std::size_t index, std::size_t total, const std::string& what) {
  if (quiet_) return;
  if (verbose_) {
    done();
    std::cerr << "[" << index << "/" << total << "] " << printable(what) << '\n';
    return;
  }
  if (!tty_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (index > 1 && index < total && elapsed - last_draw_ < 0.1) return;
  last_draw_ = elapsed;
  const std::size_t finished = index > 0 ? index - 1 : 0;
  const double rate = elapsed > 0 && finished > 0 ? finished / elapsed : 0;
  const double eta = rate > 0 ? double(total - finished) / rate : -1;
  const std::string verb = what.substr(0, what.find(' '));
  std::string item = what.size() > verb.size() ? what.substr(verb.size() + 1) : std::string();
  if (item.size() > 40) item = "..." + item.substr(item.size() - 37);
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s %zu/%zu %s, %.0f %s/s, ETA %s  ", verb.c_str(), index, total,
                unit_.c_str(), rate, unit_.c_str(), formatDuration(eta).c_str());
  std::cerr << "\r\033[K" << buf << printable(item) << std::flush;
  open_line_ = true;
}

void StepReporter::done() {
  if (open_line_) std::cerr << "\r\033[K" << std::flush;
  open_line_ = false;
}

std::string formatDuration(double seconds) {
  if (!(seconds >= 0) || seconds > 1e8) return "?";
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

std::string printable(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return out;
}

/// The one stderr line of an error: control characters escaped, and capped. Messages quote
/// input through quoteInput already (80 characters); this is the backstop for paths and
/// anything else that reached a message whole.
std::string oneLine(const std::string& message) {
  constexpr std::size_t kMaxMessageChars = 2000;
  std::string out;
  for (const char c : message) {
    if (out.size() >= kMaxMessageChars) return out + "...";
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (u < 0x20 || u == 0x7f) {  // a terminal escape in a stray word CLI11 quotes
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", u);
      out += hex;
    } else {
      out += c;
    }
  }
  return out;
}

/// Edit distance of two option names (insertions, deletions, substitutions).
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// For CLI11's "arguments were not expected": the first word of `argv` that looks like an
/// option (`-x`, `-xyz`, `--name[=value]`) and is none of `sub`'s, named, with the nearest of
/// its long options when one is within a quarter of the name (at least 2 edits). Words after
/// `--` and the values of options that take one are not options; a cluster `-qv` is one when
/// each letter is a flag (or its first takes the rest as value). Empty when every such word is
/// an option (the extra is a value, which CLI11's message names).
std::string unknownOption(const CLI::App& sub, int argc, char** argv) {
  // A flag expects no value (CLI11 keeps its type size 1: expected_max is what says it).
  const auto takesValue = [](const CLI::Option* opt) { return opt->get_expected_max() > 0; };
  for (int k = 1; k < argc; ++k) {
    const std::string word = argv[k];
    if (word == "--") break;
    char* end = nullptr;
    std::strtod(word.c_str(), &end);
    if (word.size() < 2 || word[0] != '-' || (end != nullptr && *end == '\0'))
      continue;  // a value, a negative number (-5, -.5, -inf, -nan)
    const bool long_form = word[1] == '-';
    const std::string name = long_form ? word.substr(0, word.find('=')) : word.substr(0, 2);
    if (name == "--") return "";  // "--=x": CLI11's message names it whole
    if (name == "-h" || name == "--help") continue;
    if (const CLI::Option* opt = sub.get_option_no_throw(name)) {
      if (!long_form && word.size() > 2 && !takesValue(opt)) {  // a cluster of flags, -qv
        bool all_flags = true;
        for (std::size_t c = 2; c < word.size() && all_flags; ++c) {
          const CLI::Option* o = sub.get_option_no_throw(std::string("-") + word[c]);
          all_flags = o != nullptr && !takesValue(o);
        }
        if (!all_flags) return "";  // unclear: CLI11's message
      }
      const bool value_attached = long_form ? word.find('=') != std::string::npos : word.size() > 2;
      if (takesValue(opt) && !value_attached) ++k;  // its value, whatever it looks like
      continue;
    }
    std::string nearest;
    std::size_t best = std::max<std::size_t>(2, name.size() / 4) + 1;
    for (const CLI::Option* opt : sub.get_options())
      for (const std::string& l : opt->get_lnames()) {
        const std::size_t d = editDistance(name, "--" + l);
        if (d < best) best = d, nearest = "--" + l;
      }
    return "unknown option " + quoteInput(long_form ? name : word) +
           (nearest.empty() ? "" : " (did you mean " + nearest + "?)");
  }
  return "";
}

/// CLI11's "arguments were not expected" (`cli11`) for `sub`, told better: the unknown option
/// (unknownOption: "--methd paper" names --methd, not "paper"), else the stray words, quoted,
/// in the order given and without the `--` separator CLI11 lists among them.
std::string extrasMessage(const CLI::App& sub, int argc, char** argv, const std::string& cli11) {
  const std::string unknown = unknownOption(sub, argc, argv);
  if (!unknown.empty()) return unknown;
  std::string extras;
  std::size_t count = 0;
  // Words after `--` that the subcommand has no place for are the parent's extras.
  std::vector<std::string> words = sub.remaining();
  if (words.empty() && sub.get_parent() != nullptr) words = sub.get_parent()->remaining();
  for (const std::string& word : words)
    if (word != "--") extras += (count++ ? " " : "") + quoteInput(word);
  if (count == 0) return cli11;
  return std::string(count > 1 ? "the following arguments were not expected: "
                               : "the following argument was not expected: ") + extras;
}

}  // namespace spherecal::cli

int main(int argc, char** argv) {
  using namespace spherecal::cli;
  // PCL's own console messages would add lines to our one-line errors (we report failures
  // ourselves, with file and reason).
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  // `spherecal --version` alone (how scripts probe the tool) is answered before every
  // subcommand's options are built and without CLI11's exception path; the same line CLI11
  // prints for it below.
  if (argc == 2 && std::strcmp(argv[1], "--version") == 0) {
    std::cout << "spherecal " << spherecal::version() << '\n';
    return 0;
  }
  CLI::App app{"spherecal: calibrate a line laser profile scanner against a robot with a "
               "precision sphere.\n"
               "Exit codes: 0 success, 2 usage error or invalid input, 1 internal failure\n"
               "(batch: also 3 when a dataset failed, 130/143 after SIGINT/SIGTERM; check: also\n"
               "4 usable but weak; calibrate: also 5 implausible calibration, its result in STEM.failed.yaml).",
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

  // A first word that is neither an option nor a command: say so (CLI11 would report "A
  // subcommand is required", as if none had been given).
  if (argc >= 2 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CommandSpec& spec : registry) {
      known |= spec.name == argv[1];
      names += (names.empty() ? "" : ", ") + spec.name;
    }
    if (!known) {
      std::cerr << "spherecal: usage error: unknown command " << printable(spherecal::quoteInput(argv[1])) << " (commands: " << names
                << "; see --help)\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help / --version print to stdout and exit 0; usage errors are one line, exit 2.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::string what = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr)
      for (auto& [sub, run] : commands)
        if (sub->parsed()) what = extrasMessage(*sub, argc, argv, what);
    std::cerr << "spherecal: usage error: " << oneLine(what) << " (see --help)\n";
    return 2;
  }
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) return run();
  } catch (const spherecal::cli::UsageError& e) {
    std::cerr << "spherecal: usage error: " << oneLine(e.what()) << " (see --help)\n";
    return 2;
  } catch (const spherecal::Error& e) {
    std::cerr << "spherecal: error: " << oneLine(e.what()) << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "spherecal: internal error: " << oneLine(e.what()) << '\n';
    return 1;
  }
  return 1;
}
