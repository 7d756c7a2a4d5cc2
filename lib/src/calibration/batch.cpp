// SPDX-License-Identifier: BSD-3-Clause
// Batch: calibrating the datasets in parallel (discovery: batch_discovery.cpp, summary CSV:
// batch_summary.cpp).
#include "spherecal/calibration/batch.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <Eigen/Geometry>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/text.h"
#include "spherecal/registration/detail/fold_threads.h"

namespace spherecal {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDegPerRad = 57.295779513082320876798;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
void fillFromResult(BatchRow& row, const CalibrationResult& result) {
  row.calibrate = result.calibrate;
  row.verify = result.verify;
  const Eigen::Isometry3d rigid = result.transform.rigidPart();
  row.translation = rigid.translation();
  const Eigen::AngleAxisd aa(rigid.linear());
  row.rotation_deg = aa.axis() * (aa.angle() * kDegPerRad);
  row.method = result.method;
}

/// `row` as failed with `message` (its dataset, profiles and time kept). A result left from an
/// earlier run no longer matches this dataset: the summary and OUT must agree, so a failed
/// dataset has no result file.
void failRow(BatchRow& row, const std::string& message, const BatchDataset& dataset) {
  BatchRow failed;
  failed.dataset = row.dataset;
  failed.status = BatchStatus::Failed;
  failed.message = message;
  failed.profiles = row.profiles;
  failed.elapsed_s = row.elapsed_s;
  row = std::move(failed);
  if (dataset.collision.empty()) {
    std::error_code ignored;
    fs::remove(dataset.result, ignored);
  }
}

}  // namespace
std::string toString(BatchStatus status) {
  switch (status) {
    case BatchStatus::Ok: return "ok";
    case BatchStatus::Skipped: return "skipped";
    case BatchStatus::Failed: break;
  }
  return "failed";
}

namespace {

/// A dataset calibrated but not yet written: its row (ok, failed or skipped) and, for ok, the
/// result's YAML. Splitting the two lets runBatch write on its own thread.
struct Computed {
  BatchRow row;
  std::string yaml;  ///< the result to write (ok rows only)
};

/// Whether `existing` is what this run would compute for `ds`, as far as its inputs' times do
/// not tell: made from this manifest (not another dataset's result at the same path: a
/// restored or swapped archive, a manifest renamed in a stem clash), for its setup, by this
/// method, with leave-one-out figures exactly when this run computes them.
bool sameRun(const CalibrationResult& existing, const Dataset& ds, const std::string& method, bool leave_one_out) {
  auto where = [](const fs::path& p) {
    std::error_code ec;
    const fs::path a = fs::absolute(p, ec);
    return (ec ? p : a).lexically_normal();
  };
  return existing.method == method && existing.setup == ds.setup &&
         where(existing.dataset) == where(ds.manifest_path) && existing.loo_mean.has_value() == leave_one_out;
}

Computed computeDataset(const BatchDataset& dataset, const fs::path& out, const BatchOptions& options) {
  const Clock::time_point t0 = Clock::now();
  Computed c;
  BatchRow& row = c.row;
  row.dataset = dataset.relative;
  row.status = BatchStatus::Failed;
  const std::string result_rel = dataset.result.lexically_relative(out).generic_string();
  try {
    if (!dataset.collision.empty()) throw InvalidInput(dataset.manifest.string() + ": " + dataset.collision);
    const Dataset ds = loadDataset(dataset.manifest);
    row.profiles = ds.samples.size();
    const std::string method = toString(options.method);
    if (!options.force && isResultUpToDate(ds, dataset.result)) {
      std::optional<CalibrationResult> existing;
      try {
        existing = readResult(dataset.result);
      } catch (const Error&) {
        // An unreadable result is recomputed.
      }
      if (existing && sameRun(*existing, ds, method, options.leave_one_out)) {
        fillFromResult(row, *existing);
        row.status = BatchStatus::Skipped;
        row.message = "up to date";
        row.result = result_rel;
        row.elapsed_s = secondsSince(t0);
        return c;
      }
    }
    CalibrationOptions calibration_options;
    calibration_options.method = options.method;
    calibration_options.leave_one_out = options.leave_one_out;
    const CalibrationResult result = calibrate(ds, calibration_options);
    c.yaml = resultToYaml(result);
    fillFromResult(row, result);
    row.status = BatchStatus::Ok;
    row.result = result_rel;
  } catch (const std::exception& e) {
    failRow(row, e.what(), dataset);
  }
  row.elapsed_s = secondsSince(t0);
  return c;
}

/// Write an ok row's result (atomically: temporary, fsync, rename); a failure to write makes
/// the row failed. Adds the time taken to the row's elapsed_s.
void commitDataset(const BatchDataset& dataset, Computed& c) {
  if (c.row.status != BatchStatus::Ok) return;
  const Clock::time_point t0 = Clock::now();
  try {
    std::error_code ec;
    fs::create_directories(dataset.result.parent_path(), ec);
    if (ec)
      throw IoError(dataset.result.parent_path().string() + ": cannot create directory: " + ec.message());
    writeFileAtomic(dataset.result, c.yaml);
  } catch (const std::exception& e) {
    failRow(c.row, e.what(), dataset);
  }
  c.row.elapsed_s += secondsSince(t0);
}

}  // namespace

BatchRow processDataset(const BatchDataset& dataset, const fs::path& out,
                        const BatchOptions& options) {
  Computed c = computeDataset(dataset, out, options);
  commitDataset(dataset, c);
  return std::move(c.row);
}

BatchReport runBatch(const std::vector<BatchDataset>& datasets, const fs::path& out,
                     const BatchOptions& options) {
  const Clock::time_point t0 = Clock::now();
  const std::size_t n = datasets.size();
  unsigned jobs = options.jobs ? options.jobs : std::thread::hardware_concurrency();
  if (jobs == 0) jobs = 1;
  // Fewer datasets than workers: the spare ones run the leave-one-out folds of each dataset
  // (same figures: detail/fold_threads.h); restored on return.
  struct FoldThreads {
    unsigned saved = detail::foldThreads();
    ~FoldThreads() { detail::setFoldThreads(saved); }
  } fold_threads_guard;
  if (n > 0 && jobs > n) detail::setFoldThreads(static_cast<unsigned>(jobs / n));
  if (jobs > n) jobs = static_cast<unsigned>(std::max<std::size_t>(n, 1));

  std::vector<std::optional<BatchRow>> rows(n);
  std::atomic<std::size_t> next{0};
  BatchProgress progress;
  progress.total = n;
  std::exception_ptr callback_error;

  // The workers calibrate; one writer thread writes the results, records the rows and reports
  // progress. A result's fsync waits on the disk, not the CPU: on the workers it left ~9 % of
  // the cores idle (bench/README.md, "Writing results off the workers"). At most `jobs`
  // results wait to be written, so memory stays flat however slow the disk.
  std::mutex mutex;
  std::condition_variable ready, room;
  std::deque<std::pair<std::size_t, Computed>> queue;
  unsigned running = jobs;
  auto record = [&](std::size_t i, BatchRow row) {
    rows[i] = std::move(row);
    const BatchRow& r = *rows[i];
    ++progress.done;
    if (r.status == BatchStatus::Ok) ++progress.ok;
    if (r.status == BatchStatus::Failed) ++progress.failed;
    if (r.status == BatchStatus::Skipped) ++progress.skipped;
    else progress.profiles += r.profiles;
    progress.elapsed_s = secondsSince(t0);
    progress.last = &r;
    if (options.progress && !callback_error) {
      try {
        options.progress(progress);
      } catch (...) {
        callback_error = std::current_exception();
      }
    }
  };
  auto writer = [&] {
    for (;;) {
      std::unique_lock<std::mutex> lock(mutex);
      ready.wait(lock, [&] { return !queue.empty() || running == 0; });
      if (queue.empty()) return;
      std::pair<std::size_t, Computed> item = std::move(queue.front());
      queue.pop_front();
      room.notify_one();
      lock.unlock();
      commitDataset(datasets[item.first], item.second);
      lock.lock();
      record(item.first, std::move(item.second.row));
    }
  };
  auto worker = [&] {
    for (;;) {
      if (options.stop && options.stop->load()) break;
      const std::size_t i = next.fetch_add(1);
      if (i >= n) break;
      Computed c = computeDataset(datasets[i], out, options);
      std::unique_lock<std::mutex> lock(mutex);
      room.wait(lock, [&] { return queue.size() < jobs; });
      queue.emplace_back(i, std::move(c));
      ready.notify_one();
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (--running == 0) ready.notify_one();
  };
  {
    std::thread writing(writer);
    std::vector<std::thread> threads;
    threads.reserve(jobs);
    for (unsigned j = 0; j < jobs; ++j) threads.emplace_back(worker);
    for (std::thread& t : threads) t.join();
    writing.join();
  }
  if (callback_error) std::rethrow_exception(callback_error);

  BatchReport report;
  report.rows.reserve(n);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i]) {
      ++report.not_started;
      report.not_started_datasets.push_back(datasets[i].relative);
      continue;
    }
    report.rows.push_back(std::move(*rows[i]));
  }
  report.ok = progress.ok;
  report.failed = progress.failed;
  report.skipped = progress.skipped;
  report.profiles = progress.profiles;
  report.elapsed_s = secondsSince(t0);
  return report;
}
}  // namespace spherecal
