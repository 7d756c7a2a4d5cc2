// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Batch calibration of an archive of datasets (the `batch` command), as a library:
/// discovery, sharding, the up-to-date check, the parallel runner with a stop flag, and the
/// summary CSV (write, read, merge). See docs/batch.md.
///
/// \code
///   spherecal::BatchOptions options;
///   options.jobs = 4;
///   std::atomic<bool> stop{false};        // set from a signal handler or another thread
///   options.stop = &stop;
///   auto datasets = spherecal::discoverDatasets("archive", "out", {});
///   spherecal::BatchReport report = spherecal::runBatch(datasets, options);
///   spherecal::writeSummary(report.rows, "out/summary.csv");
/// \endcode
///
/// Thread safety: runBatch calls calibrate() concurrently on different datasets; the
/// progress callback is called under a lock, one call at a time.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/text.h"

namespace spherecal {

// fnv1a64 (spherecal/text.h): --shard hashes the UTF-8 relative manifest path with '/'
// separators.

/// Shard K of N (1-based K). Dataset `rel` belongs to it iff fnv1a64(rel) % N == K - 1.
struct BatchShard {
  unsigned index = 1;  ///< K, 1..count
  unsigned count = 1;  ///< N >= 1
  bool contains(const std::string& relative_path) const;
};
/// Parse "K/N" (1 <= K <= N). \throws InvalidInput naming `what` and `text` ("shard 3/2: K
/// out of range ..."; the CLI passes its option's name).
BatchShard parseShard(const std::string& text, const std::string& what = "shard");

/// One dataset of a batch.
struct BatchDataset {
  std::string relative;                ///< manifest path relative to ROOT, '/' separators
  std::filesystem::path manifest;      ///< ROOT / relative
  std::filesystem::path result;        ///< OUT / rel dir / NAME.result.yaml
  std::string collision;               ///< non-empty: another manifest maps to the same result
  /// Non-empty: a folder under ROOT that cannot be listed (`relative` ends in '/'; no result):
  /// its row fails with this, so that the datasets it may hold do not vanish from the summary.
  std::string unreadable;
};

/// True for a file that is a dataset manifest by isDatasetManifest(), or that looks like one
/// (a line starting with `spherecal_dataset:`) but does not parse: such a broken manifest
/// must appear as a failed row, not vanish from the summary. Never throws.
bool looksLikeDatasetManifest(const std::filesystem::path& path);

/// Every manifest (*.yaml / *.yml accepted by looksLikeDatasetManifest) under `root`,
/// recursively, in the order of `relative` (byte-wise), restricted to `shard`. `out` and
/// everything below it is skipped when it lies inside `root`. Symlinked files are followed,
/// symlinked directories are not (no loops). A folder that cannot be listed is a row of its
/// own (BatchDataset::unreadable), and a *.yaml that cannot be read is listed as a dataset
/// (its row fails with the reason): neither vanishes. \throws IoError when root is not a
/// directory.
std::vector<BatchDataset> discoverDatasets(const std::filesystem::path& root,
                                           const std::filesystem::path& out,
                                           const BatchShard& shard = {});

/// True when `result` exists and its mtime is strictly newer than the manifest, the poses
/// CSV and every scan of `dataset`. A missing input counts as newer (not up to date).
bool isResultUpToDate(const Dataset& dataset, const std::filesystem::path& result);

/// Remove leftover temporaries of atomic writes (`.NAME.tmp.*` beside each dataset's result
/// and beside `summary`) from a killed run. Only the names this batch could have written are
/// touched, so concurrent shards sharing OUT are safe. Returns the number removed.
std::size_t removeStaleTemporaries(const std::vector<BatchDataset>& datasets,
                                   const std::filesystem::path& summary);

enum class BatchStatus { Ok, Failed, Skipped };
std::string toString(BatchStatus status);  ///< "ok" | "failed" | "skipped"

/// One summary row.
struct BatchRow {
  std::string dataset;  ///< relative manifest path
  BatchStatus status = BatchStatus::Failed;
  std::string message;  ///< error for failed, "up to date" for skipped, empty for ok
  std::optional<ResidualStats> calibrate, verify;
  /// Rigid part of the result: translation (mm) and rotation vector (axis * angle, degrees).
  std::optional<Eigen::Vector3d> translation, rotation_deg;
  std::string method;
  std::string result;   ///< result path relative to OUT (empty when failed)
  std::size_t profiles = 0;  ///< samples in the dataset (0 when it could not be loaded)
  double elapsed_s = 0;      ///< wall time spent on this dataset in this run
};

struct BatchProgress {
  std::size_t done = 0, total = 0, ok = 0, failed = 0, skipped = 0;
  std::size_t profiles = 0;  ///< profiles of the datasets calibrated so far (not skipped)
  double elapsed_s = 0;
  const BatchRow* last = nullptr;  ///< the row just finished
};

struct BatchOptions {
  unsigned jobs = 0;  ///< worker threads; 0 = std::thread::hardware_concurrency()
  HandEyeMethod method = HandEyeMethod::Best;
  bool leave_one_out = true;
  bool fast_leave_one_out = false;  ///< HandEyeOptions::fast_leave_one_out
  bool force = false;  ///< recalibrate even when the result is up to date
  /// Checked before each dataset is started: once true, no new dataset starts; datasets in
  /// flight finish. May be null. Async-signal-safe to set (lock-free atomic).
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const BatchProgress&)> progress;  ///< after each dataset; may be empty
};

struct BatchReport {
  std::vector<BatchRow> rows;  ///< finished datasets, in the order of the input list
  std::size_t ok = 0, failed = 0, skipped = 0;
  std::size_t not_started = 0;  ///< left out because `stop` was set
  std::vector<std::string> not_started_datasets;  ///< their relative paths, in input order
  std::size_t profiles = 0;     ///< profiles of calibrated (ok or failed) datasets
  double elapsed_s = 0;
  bool interrupted() const { return not_started > 0; }
};

/// Calibrate one dataset (or skip it when up to date); never throws for a dataset's fault:
/// any exception becomes a failed row with its message. `out` is the batch's OUT (for the
/// row's relative result path).
BatchRow processDataset(const BatchDataset& dataset, const std::filesystem::path& out,
                        const BatchOptions& options);

/// Run `processDataset` over `datasets` on `options.jobs` threads, the results written by one
/// more thread (a result's fsync then overlaps the next calibration). Rows are in input order
/// whatever the scheduling, so the output does not depend on `jobs`.
BatchReport runBatch(const std::vector<BatchDataset>& datasets, const std::filesystem::path& out,
                     const BatchOptions& options);

/// The summary columns, in order. formats.md requires the first five.
const std::vector<std::string>& summaryColumns();
/// CSV text (RFC 4180 quoting, '\n' line ends) of rows sorted by `dataset`.
std::string summaryToCsv(std::vector<BatchRow> rows);
/// Write atomically. \throws IoError.
void writeSummary(const std::vector<BatchRow>& rows, const std::filesystem::path& path);
/// writeSummary of an interrupted run: the datasets it did not start (`not_started`) keep
/// their rows of the summary already at `path` (their result files were not touched), so
/// that an interruption does not drop what earlier runs did from the summary. A previous
/// summary that cannot be read, or of other columns, keeps nothing. \throws IoError.
void writeSummaryKeeping(const std::vector<BatchRow>& rows, const std::vector<std::string>& not_started,
                         const std::filesystem::path& path);

/// A summary as text fields (what --merge needs: values are copied, not re-formatted).
struct SummaryTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
/// Parse a summary CSV. \throws IoError, InvalidInput naming `path:line`.
SummaryTable readSummary(const std::filesystem::path& path);
/// Before a batch run: `path` may be written as the summary only when it does not exist or is
/// a regular file whose first line starts with the summary's header (`dataset,status,message,`):
/// --summary naming a dataset's poses CSV or manifest replaced it, and a folder was refused
/// only after every dataset had been calibrated. \throws InvalidInput naming the path.
void requireSummaryTarget(const std::filesystem::path& path);
/// Join shard summaries: same header required, rows sorted by dataset; a dataset present in
/// two inputs throws InvalidInput naming both. \throws IoError, InvalidInput.
SummaryTable mergeSummaries(const std::vector<std::filesystem::path>& paths,
                            const std::string& what = "merging summaries");
std::string summaryTableToCsv(const SummaryTable& table);

}  // namespace spherecal
