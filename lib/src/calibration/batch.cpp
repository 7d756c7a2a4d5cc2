// SPDX-License-Identifier: BSD-3-Clause
// Batch: calibrating the datasets in parallel (discovery: batch_discovery.cpp, summary CSV:
// batch_summary.cpp).
#include "spherecal/calibration/batch.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Geometry>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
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

/// A result's leave-one-out as the row record writes it: none (`--no-loo`), every fold cold
/// (the default), or the models' folds from the full solutions (`--fast-loo`).
enum class LooKind : char { None = '0', Cold = '1', FromFull = '2' };

/// What makes a result this run's: its method, setup, manifest (absolute: another archive's
/// result at the same relative path, or a manifest renamed in a stem clash, is not) and
/// its leave-one-out (a --no-loo or a --fast-loo result is not a default run's).
struct RunKey {
  std::string method, setup, manifest;
  LooKind leave_one_out = LooKind::None;
  bool operator==(const RunKey& o) const {
    return method == o.method && setup == o.setup && manifest == o.manifest && leave_one_out == o.leave_one_out;
  }
};

fs::path absoluteNormal(const fs::path& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return (ec ? p : a).lexically_normal();
}

// The row record: a result's summary row and run key in one line, beside the result as
// .NAME.row, with the result's stamp (size, mtime, ctime, inode) when it was made. A re-run
// over an archive already done took longer than calibrating it without leave-one-out (2,000
// datasets: 6.0-6.5 s against 5.2 s), 93 % of it yaml-cpp parsing each 14.5 KB result to
// rebuild its row (callgrind, 36 M instructions a result). The record is only a cache: any
// mismatch (no record, another stamp, another key, a malformed line, a result that cannot
// be read) and the result is read as before. The key holds the result's `dataset` as the
// result has it and is resolved as the result's is (relative to the working directory), so
// both ways agree; a path the result's YAML cannot hold byte for byte (not UTF-8, a tab or
// line break) gets no record. Numbers are written by std::to_chars (shortest round trip, no
// locale), as the result's YAML writes them, so the row is the one reading the result gives
// (test CliBatch.RowRecordsGiveTheResultsRowsAndAreBelievedOnlyForTheirResult).
constexpr const char* kRowRecordTag = "spherecal-batch-row 2";

fs::path rowRecordPath(const fs::path& result) {
  return result.parent_path() / ("." + result.filename().string() + ".row");
}

/// What identifies one version of a file: a rewrite, rename into place, copy or chmod changes
/// its ctime or inode even where it keeps size and mtime (touch -r, a coarse-mtime file system).
struct FileStamp {
  long long size = 0, mtime = 0, ctime = 0, inode = 0, device = 0;
  bool operator==(const FileStamp& o) const {
    return size == o.size && mtime == o.mtime && ctime == o.ctime && inode == o.inode && device == o.device;
  }
  std::string text() const {
    return std::to_string(size) + " " + std::to_string(mtime) + " " + std::to_string(ctime) + " " +
           std::to_string(inode) + " " + std::to_string(device);
  }
};

std::optional<FileStamp> stampOf(const fs::path& p) {
  struct stat st;
  if (::stat(p.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
  FileStamp s;
  s.size = static_cast<long long>(st.st_size);
  s.mtime = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
  s.ctime = static_cast<long long>(st.st_ctim.tv_sec) * 1000000000LL + st.st_ctim.tv_nsec;
  s.inode = static_cast<long long>(st.st_ino);
  s.device = static_cast<long long>(st.st_dev);
  return s;
}

std::string exactNumber(double v) {
  char buf[40];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string statsField(const std::optional<ResidualStats>& s) {
  if (!s) return "-";
  return std::to_string(s->count) + " " + exactNumber(s->rms) + " " + exactNumber(s->mean) + " " + exactNumber(s->max);
}

std::string vectorField(const std::optional<Eigen::Vector3d>& v) {
  if (!v) return "-";
  return exactNumber(v->x()) + " " + exactNumber(v->y()) + " " + exactNumber(v->z());
}

/// The space-separated words of `text`, each read by std::from_chars as T (no locale).
template <typename T>
bool readWords(const std::string& text, std::initializer_list<T*> out) {
  const char* p = text.data();
  const char* const end = p + text.size();
  for (T* v : out) {
    if (p != text.data()) {
      if (p == end || *p != ' ') return false;
      ++p;
    }
    const std::from_chars_result r = std::from_chars(p, end, *v);
    if (r.ec != std::errc() || r.ptr == p) return false;
    p = r.ptr;
  }
  return p == end;
}

/// The result's `dataset` with the rest of its run key, as the record keeps them.
struct RecordKey {
  std::string method, setup, dataset;  ///< dataset: as the result has it
  LooKind leave_one_out = LooKind::None;
  /// The run key it stands for: `dataset` resolved as a result's is (absolute, normal).
  RunKey resolved() const { return RunKey{method, setup, absoluteNormal(dataset).string(), leave_one_out}; }
};

/// Writes the row record for `row` of the result at `result` whose stamp is `stamp`, made
/// under `key`. A record that cannot be written is left out: the next run reads the result.
void writeRowRecord(const fs::path& result, const FileStamp& stamp, const BatchRow& row, const RecordKey& key) {
  if (key.dataset.find_first_of("\t\n\r") != std::string::npos || !isWellFormedUtf8(key.dataset)) return;
  const std::string line = std::string(kRowRecordTag) + "\t" + stamp.text() + "\t" + key.method + "\t" + key.setup +
                           "\t" + std::string(1, static_cast<char>(key.leave_one_out)) + "\t" + statsField(row.calibrate) + "\t" +
                           statsField(row.verify) + "\t" + vectorField(row.translation) + "\t" +
                           vectorField(row.rotation_deg) + "\t" + key.dataset + "\n";
  // Renamed into place, not synced: a record lost or cut short by a crash only makes the next
  // run read the result (the stamp check catches any record that is not the result's), and
  // an fsync per dataset cost 4 % of a batch (2,000 x 30, --jobs 2: 8.67 -> 9.1 s).
  const fs::path path = rowRecordPath(result);
  const fs::path tmp = temporaryBeside(path);
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << line;
    if (!f.flush()) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
      return;
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fs::remove(tmp, ec);
}

bool parseStats(const std::string& text, std::optional<ResidualStats>& out) {
  if (text == "-") return out.reset(), true;
  ResidualStats s;
  const std::size_t sp = text.find(' ');
  if (sp == std::string::npos || !readWords<std::size_t>(text.substr(0, sp), {&s.count}) ||
      !readWords<double>(text.substr(sp + 1), {&s.rms, &s.mean, &s.max}))
    return false;
  out = s;
  return true;
}

bool parseVector(const std::string& text, std::optional<Eigen::Vector3d>& out) {
  if (text == "-") return out.reset(), true;
  Eigen::Vector3d v;
  if (!readWords<double>(text, {&v.x(), &v.y(), &v.z()})) return false;
  out = v;
  return true;
}

/// The row of `result` from its record when the record is the result's as it is now (same
/// stamp, still readable) and was made under `key`; else false (`row` untouched).
bool rowFromRecord(const fs::path& result, const RunKey& key, BatchRow& row) {
  std::ifstream in(rowRecordPath(result), std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  std::vector<std::string> f;
  for (std::size_t start = 0;;) {
    const std::size_t tab = line.find('\t', start);
    f.push_back(line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
    if (tab == std::string::npos) break;
    start = tab + 1;
  }
  if (f.size() != 10 || f[0] != kRowRecordTag || f[4].size() != 1 ||
      (f[4] != "0" && f[4] != "1" && f[4] != "2"))
    return false;
  const std::optional<FileStamp> now = stampOf(result);
  if (!now || now->text() != f[1]) return false;
  if (!(RecordKey{f[2], f[3], f[9], static_cast<LooKind>(f[4][0])}.resolved() == key)) return false;
  if (!std::ifstream(result, std::ios::binary)) return false;  // unreadable now: recomputed, as before
  BatchRow r = row;
  if (!parseStats(f[5], r.calibrate) || !parseStats(f[6], r.verify) || !parseVector(f[7], r.translation) ||
      !parseVector(f[8], r.rotation_deg))
    return false;
  r.method = key.method;
  row = std::move(r);
  return true;
}

void removeRowRecord(const fs::path& result) {
  std::error_code ignored;
  fs::remove(rowRecordPath(result), ignored);
}

/// Whether `path` is a regular file whose first line is writeResult's (`spherecal_calibration:`):
/// the one kind of file batch replaces or removes at a result path. Anything else there (a
/// dataset's poses CSV or manifest named like a result when OUT is ROOT, a FIFO, a folder) is
/// an input or not ours.
bool holdsCalibrationResult(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  char head[22] = {};
  in.read(head, sizeof head);
  return in.gcount() == static_cast<std::streamsize>(sizeof head) &&
         std::string(head, sizeof head) == "spherecal_calibration:";
}

/// `row` as failed with `message` (its dataset, profiles and time kept). A result left from an
/// earlier run no longer matches this dataset: the summary and OUT must agree, so a failed
/// dataset has no result file (only a result is removed: holdsCalibrationResult).
void failRow(BatchRow& row, const std::string& message, const BatchDataset& dataset) {
  BatchRow failed;
  failed.dataset = row.dataset;
  failed.status = BatchStatus::Failed;
  failed.message = message;
  failed.profiles = row.profiles;
  failed.elapsed_s = row.elapsed_s;
  row = std::move(failed);
  if (dataset.collision.empty() && dataset.unreadable.empty() && holdsCalibrationResult(dataset.result)) {
    std::error_code ignored;
    fs::remove(dataset.result, ignored);
    removeRowRecord(dataset.result);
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
  RecordKey key;     ///< ok rows: what the result was made under, for its row record
};

/// Whether `existing` is what this run would compute for `ds`, as far as its inputs' times do
/// not tell: made from this manifest (not another dataset's result at the same path: a
/// restored or swapped archive, a manifest renamed in a stem clash), for its setup, by this
/// method, with leave-one-out figures exactly when this run computes them.
RecordKey recordKeyOf(const CalibrationResult& r) {
  const LooKind loo = !r.loo_mean ? LooKind::None : r.loo_folds_from_full ? LooKind::FromFull : LooKind::Cold;
  return RecordKey{r.method, toString(r.setup), r.dataset, loo};
}
RunKey keyOf(const Dataset& ds, const BatchOptions& options) {
  // --fast-loo changes only method best's folds (calibrate.cpp: loo_folds_from_full).
  const LooKind loo = !options.leave_one_out ? LooKind::None
                      : options.fast_leave_one_out && options.method == HandEyeMethod::Best ? LooKind::FromFull
                                                                                            : LooKind::Cold;
  return RunKey{toString(options.method), toString(ds.setup), absoluteNormal(ds.manifest_path).string(), loo};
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
    if (!dataset.unreadable.empty()) throw IoError(dataset.manifest.string() + ": " + dataset.unreadable);
    const Dataset ds = loadDataset(dataset.manifest);
    row.profiles = ds.samples.size();
    // OUT = ROOT can put a result path on an input (x.yaml's result x.result.yaml is another
    // manifest; a poses CSV named dataset.result.yaml): only a result is replaced (no input
    // is one), so such a path fails the row before anything is written.
    std::error_code e_exists;
    if (fs::exists(fs::symlink_status(dataset.result, e_exists)) && !holdsCalibrationResult(dataset.result))
      throw InvalidInput(dataset.result.string() + ": exists and is not a calibration result (another dataset's "
                         "manifest or poses, or not a file): not replaced; move it, or give batch another OUT");
    if (!options.force && isResultUpToDate(ds, dataset.result)) {
      const RunKey key = keyOf(ds, options);
      bool same = rowFromRecord(dataset.result, key, row);
      if (!same) {
        // The stamp before and after the read: a record describes the file that was read.
        const std::optional<FileStamp> before = stampOf(dataset.result);
        std::optional<CalibrationResult> existing;
        try {
          existing = readResult(dataset.result);
        } catch (const Error&) {
          // An unreadable result is recomputed.
        }
        same = existing && recordKeyOf(*existing).resolved() == key;
        if (same) {
          fillFromResult(row, *existing);
          if (before && stampOf(dataset.result) == before)
            writeRowRecord(dataset.result, *before, row, recordKeyOf(*existing));  // the next run reads it
        }
      }
      if (same) {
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
    calibration_options.fast_leave_one_out = options.fast_leave_one_out;
    const CalibrationResult result = calibrate(ds, calibration_options);
    c.yaml = resultToYaml(result);
    c.key = recordKeyOf(result);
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
    removeRowRecord(dataset.result);  // an old record must never describe the new result
    writeFileAtomic(dataset.result, c.yaml);
    // The record describes the file only if it is still ours (no other writer replaced it
    // since the rename): its bytes are the YAML written, before and after the stamp.
    if (const std::optional<FileStamp> stamp = stampOf(dataset.result)) {
      std::ifstream in(dataset.result, std::ios::binary);
      std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (bytes == c.yaml && stampOf(dataset.result) == stamp) writeRowRecord(dataset.result, *stamp, c.row, c.key);
    }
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
