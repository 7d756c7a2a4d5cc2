// SPDX-License-Identifier: BSD-3-Clause
// `spherecal batch ROOT -o OUT [--jobs N] [--shard K/N] [--method NAME] [--force] [--quiet]`
// `spherecal batch --merge SUMMARY... -o OUT`
#include <fcntl.h>
#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <atomic>
#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <thread>

#include "command.h"
#include "spherecal/calibration/batch.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"

namespace spherecal::cli {
namespace {

namespace fs = std::filesystem;

constexpr int kExitFailedDatasets = 3;
constexpr int kExitSigint = 130;
constexpr int kExitSigterm = 143;

std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_signal = 0;

extern "C" void onStopSignal(int sig) {
  if (g_stop.load()) _exit(sig == SIGTERM ? kExitSigterm : kExitSigint);  // second signal
  g_signal = sig;
  g_stop.store(true);
  static const char msg[] =
      "\nspherecal batch: stopping: finishing the datasets in flight (signal again to abort)\n";
  ssize_t ignored = ::write(STDERR_FILENO, msg, sizeof msg - 1);
  (void)ignored;
}

void installStopHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

struct BatchArgs {
  std::string root, out, shard, method = "best", summary, report;
  std::vector<std::string> merge;
  unsigned jobs = 0;
  bool force = false, quiet = false, no_loo = false, fast_loo = false;
};

/// Progress on stderr: a redrawn bar on a TTY, otherwise a plain line every few seconds.
class BatchProgressPrinter {
public:
  explicit BatchProgressPrinter(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1) {}

  void operator()(const BatchProgress& p) {
    if (quiet_) return;
    if (p.last && p.last->status == BatchStatus::Failed) {
      clearLine();
      std::cerr << "failed: " << printable(p.last->dataset) << ": " << printable(p.last->message) << '\n';
    }
    const bool finished = p.done == p.total;
    if (tty_) {
      if (!finished && p.elapsed_s - last_draw_ < 0.1) return;
      last_draw_ = p.elapsed_s;
      draw(p);
    } else {
      if (!finished && p.elapsed_s - last_draw_ < kPlainInterval) return;
      last_draw_ = p.elapsed_s;
      std::cerr << "batch: " << status(p) << '\n';
    }
  }

  void done() { clearLine(); }

private:
  static constexpr double kPlainInterval = 5.0;  // seconds between plain lines

  static std::string status(const BatchProgress& p) {
    const double rate = p.elapsed_s > 0 ? p.done / p.elapsed_s : 0;
    const double prate = p.elapsed_s > 0 ? p.profiles / p.elapsed_s : 0;
    const double eta = rate > 0 ? (p.total - p.done) / rate : -1;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%zu/%zu datasets (%.0f%%), %.1f datasets/s, %.0f profiles/s, ETA %s "
                  "[ok %zu, failed %zu, skipped %zu]",
                  p.done, p.total, p.total ? 100.0 * p.done / p.total : 100.0, rate, prate,
                  formatDuration(eta).c_str(), p.ok, p.failed, p.skipped);
    return buf;
  }

  void draw(const BatchProgress& p) {
    constexpr int kWidth = 24;
    const int filled = p.total ? static_cast<int>(kWidth * p.done / p.total) : kWidth;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::cerr << "\r\033[K[" << bar << "] " << status(p) << std::flush;
    open_line_ = true;
  }

  void clearLine() {
    if (open_line_) std::cerr << "\r\033[K" << std::flush;
    open_line_ = false;
  }

  bool quiet_, tty_;
  bool open_line_ = false;
  double last_draw_ = -1e9;
};

int runMerge(const BatchArgs& args) {
  if (!args.root.empty())
    throw InvalidInput("batch --merge takes summaries, not a ROOT ('" + args.root +
                       "'): spherecal batch --merge S1.csv S2.csv ... -o OUT");
  std::vector<fs::path> inputs(args.merge.begin(), args.merge.end());
  const SummaryTable merged = mergeSummaries(inputs, "--merge");
  fs::path target = args.out;
  if (target.extension() != ".csv") target = target / "summary.csv";
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  writeFileAtomic(target, summaryTableToCsv(merged));
  std::size_t ok = 0, failed = 0, skipped = 0;
  for (const auto& row : merged.rows) {
    const std::string& s = row.size() > 1 ? row[1] : std::string();
    ok += s == "ok";
    failed += s == "failed";
    skipped += s == "skipped";
  }
  std::cout << "batch merge: " << inputs.size() << " summaries, " << merged.rows.size()
            << " datasets: " << ok << " ok, " << failed << " failed, " << skipped
            << " skipped; summary: " << target.string() << '\n';
  return failed > 0 ? kExitFailedDatasets : 0;
}

int runBatchCommand(const BatchArgs& args) {
  if (!args.merge.empty()) return runMerge(args);
  if (args.root.empty()) throw UsageError("batch: ROOT is required (or --merge SUMMARY...)");
  const BatchShard shard = args.shard.empty() ? BatchShard{} : parseShard(args.shard, "--shard");
  const fs::path out = args.out;
  fs::path summary = args.summary;
  if (summary.empty())
    summary = shard.count > 1 ? out / ("summary.shard-" + std::to_string(shard.index) + "-of-" +
                                       std::to_string(shard.count) + ".csv")
                              : out / "summary.csv";

  // Many datasets in one process: keep freed heap for the next solve. glibc's default returns
  // the heap's top to the system once 128 KiB of it is free, which the solver's 3m x 3m
  // temporaries free after every full solve; a 20 x 30 batch then took 4,600 page faults
  // instead of 620 and ~10 % more CPU (bench/README.md, "Batch: where the instructions go").
  // Peak memory is unchanged: what is kept is reused. Blocks up to 32 MiB come from the heap,
  // not from mmap: with --jobs 2 glibc mmapped and unmapped every 3m x 3m temporary of a
  // 100-sample solve (1.6 M page faults and 40 % of the CPU on 300 datasets of 100 profiles;
  // bench/README.md, "Batch: page faults of large datasets").
#ifdef __GLIBC__
  mallopt(M_TRIM_THRESHOLD, 32 << 20);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
#endif
  BatchOptions options;
  options.jobs = args.jobs;
  options.method = parseHandEyeMethod(args.method);
  options.leave_one_out = !args.no_loo;
  options.fast_leave_one_out = args.fast_loo;
  if (args.fast_loo && options.method != HandEyeMethod::Best)  // before any dataset runs, not one failed row each
    throw UsageError("--fast-loo needs method best (method " + toString(options.method) +
                       "'s leave-one-out solves every fold from scratch)");
  options.force = args.force;
  options.stop = &g_stop;
  BatchProgressPrinter printer(args.quiet);
  options.progress = [&printer](const BatchProgress& p) { printer(p); };

  requireSummaryTarget(summary);  // before the long part, and before anything is written
  if (!args.report.empty()) {
    vegaScripts(defaultVegaDir());  // fail before the long part, as its folder does
    makeReportFolder(args.report);
  }
  const std::vector<BatchDataset> datasets = discoverDatasets(args.root, out, shard);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw IoError(out.string() + ": cannot create output directory: " + ec.message());
  {
    // A folder batch cannot write in was found only after every dataset was calibrated (each
    // row failed, then no summary: a hostile-input review). A temporary of the summary's name
    // is made and removed first; the stale-temporary cleanup knows its prefix.
    const fs::path probe = temporaryBeside(out / "summary.csv");
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) throw IoError(out.string() + ": cannot write in the output folder: " + std::strerror(errno));
    ::close(fd);
    ::unlink(probe.c_str());
  }
  const std::size_t stale = removeStaleTemporaries(datasets, summary);
  if (!args.quiet) {
    if (stale > 0)
      std::cerr << "batch: removed " << stale << " stale temporary file(s) of an interrupted run\n";
    if (datasets.empty())
      std::cerr << "batch: no dataset manifest under " << args.root
                << (shard.count > 1 ? " in this shard" : "") << '\n';
  }

  installStopHandlers();
  const BatchReport report = runBatch(datasets, out, options);
  printer.done();
  writeSummaryKeeping(report.rows, report.not_started_datasets, summary);

  char rates[128];
  std::snprintf(rates, sizeof rates, "%.1f s (%.1f datasets/s, %.0f profiles/s)", report.elapsed_s,
                report.elapsed_s > 0 ? report.rows.size() / report.elapsed_s : 0.0,
                report.elapsed_s > 0 ? report.profiles / report.elapsed_s : 0.0);
  std::cout << "batch: " << datasets.size() << " datasets: " << report.ok << " ok, "
            << report.failed << " failed, " << report.skipped << " skipped";
  if (report.interrupted())
    std::cout << ", " << report.not_started << " not started (interrupted by "
              << (g_signal == SIGTERM ? "SIGTERM" : "SIGINT") << ")";
  std::cout << "; " << report.profiles << " profiles in " << rates << "; summary: "
            << summary.string() << '\n';
  if (!args.report.empty() && !g_stop.load()) {
    BatchReportOptions report_options;
    report_options.root = args.root;
    report_options.results = out;  // the summary's result paths are relative to OUT wherever it is
    report_options.jobs = args.jobs;
    const BatchReportSummary written = writeBatchReport(summary, args.report, report_options);
    if (!args.quiet)
      for (const std::string& w : written.warnings) std::cerr << "batch: report: " << w << '\n';
    std::cout << "batch: report: " << (fs::path(args.report) / "index.html").string() << " and "
              << written.reports << " dataset reports\n";
  }
  if (g_stop.load()) return g_signal == SIGTERM ? kExitSigterm : kExitSigint;
  return report.failed > 0 ? kExitFailedDatasets : 0;
}

const CommandRegistrar kBatchCommand{
    "batch", "Calibrate every dataset under a folder, in parallel, resumable, shardable.", 60,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<BatchArgs>();
      app.footer(
          "Finds every dataset manifest (*.yaml/*.yml with a top-level spherecal_dataset key)\n"
          "under ROOT, recursively, calibrates each and writes ROOT/a/b/NAME.yaml's result to\n"
          "OUT/a/b/NAME.result.yaml and one row per dataset to OUT/summary.csv (sorted by\n"
          "dataset; columns dataset,status,message,rms,max,mean,count,verify_rms,verify_max,\n"
          "verify_count,tx,ty,tz,rx,ry,rz,method,profiles,result,elapsed_s; mm; rx,ry,rz is\n"
          "the rotation vector axis*angle in degrees). status: ok, failed (message says why;\n"
          "no result file) or skipped (result newer than manifest, poses and every scan, and\n"
          "made with the same method; its figures are read back from it).\n"
          "All files are written atomically; a killed run loses no finished result and the\n"
          "next run resumes. SIGINT/SIGTERM: datasets in flight finish, no new one starts, the\n"
          "summary (of the finished ones) is written; a second signal exits at once.\n"
          "--shard K/N (1 <= K <= N) takes the datasets whose FNV-1a-64 hash of the relative\n"
          "manifest path (UTF-8, '/' separators) modulo N is K-1; its summary is\n"
          "OUT/summary.shard-K-of-N.csv. Join shards with --merge (see docs/batch.md).\n"
          "Exit codes: 0 every dataset ok or skipped; 3 at least one dataset failed (summary\n"
          "written); 2 usage error or invalid input (ROOT missing, bad --shard, bad summary);\n"
          "1 internal failure; 130 stopped by SIGINT; 143 stopped by SIGTERM.\n"
          "stdout: one final line with the counts; stderr: progress (a bar on a TTY, a line\n"
          "every 5 s otherwise) and failed datasets.\n"
          "Examples:\n"
          "  spherecal batch archive -o out --jobs 2\n"
          "  spherecal batch archive -o out --shard 3/8\n"
          "  spherecal batch --merge out/summary.shard-*.csv -o out\n"
          "  spherecal batch archive -o out --report out/report   (index.html + one report each)");
      app.add_option("root", args->root, "folder searched recursively for dataset manifests");
      app.add_option("-o,--output", args->out,
                     "output folder (results + summary.csv); with --merge: folder or .csv file")
          ->required()
          ->check(nonEmptyPath());
      app.add_option("-j,--jobs", args->jobs, "worker threads (default: number of cores)")
          ->check(CLI::Range(1u, 1024u));
      app.add_option("--shard", args->shard, "K/N: process only shard K of N (1-based)");
      app.add_option("-m,--method", args->method, "best | paper | paper-baseline")
          ->capture_default_str()
          ->check(CLI::IsMember({"best", "paper", "paper-baseline"}));
      app.add_option("--summary", args->summary,
                     "summary CSV path (default OUT/summary.csv, OUT/summary.shard-K-of-N.csv)");
      app.add_option("--report", args->report,
                     "also write DIR/index.html (status, residuals, drift against the acquisition "
                     "date) and one HTML report per dataset (see spherecal report --help)");
      app.add_flag("--force", args->force, "recalibrate datasets whose result is up to date");
      addLeaveOneOutFlags(app, args->no_loo, args->fast_loo);
      app.add_flag("-q,--quiet", args->quiet, "no progress on stderr");
      app.add_option("--merge", args->merge,
                     "join these shard summaries into one sorted OUT/summary.csv and exit")
          ->expected(1, -1);
      return [args] { return runBatchCommand(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
