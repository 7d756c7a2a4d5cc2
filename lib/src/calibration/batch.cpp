// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/batch.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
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

namespace spherecal {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDegPerRad = 57.295779513082320876798;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

bool hasYamlExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".yaml" || ext == ".yml";
}

/// `p` without a trailing separator, so lexically_relative works on "archive/".
fs::path withoutTrailingSeparator(const fs::path& p) {
  return p.has_filename() || !p.has_parent_path() ? p : p.parent_path();
}

/// A summary figure: 9 significant digits, "nan" (never "-nan"), "inf", "-inf".
std::string summaryNumber(double v) { return std::isnan(v) ? "nan" : formatSignificant(v, 9); }

void fillFromResult(BatchRow& row, const CalibrationResult& result) {
  row.calibrate = result.calibrate;
  row.verify = result.verify;
  const Eigen::Isometry3d rigid = rigidPart(result.matrix);
  row.translation = rigid.translation();
  const Eigen::AngleAxisd aa(rigid.linear());
  row.rotation_deg = aa.axis() * (aa.angle() * kDegPerRad);
  row.method = result.method;
}

}  // namespace

std::uint64_t fnv1a64(std::string_view text) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

bool BatchShard::contains(const std::string& relative_path) const {
  return count <= 1 || fnv1a64(relative_path) % count == index - 1;
}

BatchShard parseShard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&](const std::string& why) {
    return InvalidInput("--shard " + text + ": " + why + " (expected K/N with 1 <= K <= N, e.g. 2/8)");
  };
  if (slash == std::string::npos) throw bad("no '/'");
  auto parse = [&](const std::string& s) -> unsigned {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
      throw bad(quoteInput(s) + " is not a positive integer");
    return static_cast<unsigned>(std::stoul(s));
  };
  BatchShard shard;
  shard.index = parse(text.substr(0, slash));
  shard.count = parse(text.substr(slash + 1));
  if (shard.count == 0) throw bad("N must be at least 1");
  if (shard.index < 1 || shard.index > shard.count) throw bad("K out of range");
  return shard;
}

bool looksLikeDatasetManifest(const fs::path& path) {
  if (isDatasetManifest(path)) return true;
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string line;
  std::size_t bytes = 0;
  while (bytes < 65536 && std::getline(in, line)) {
    bytes += line.size() + 1;
    if (line.rfind("spherecal_dataset", 0) != 0) continue;
    const auto colon = line.find_first_not_of(" \t", 17);
    if (colon != std::string::npos && line[colon] == ':') return true;
  }
  return false;
}

std::vector<BatchDataset> discoverDatasets(const fs::path& root, const fs::path& out,
                                           const BatchShard& shard) {
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    throw IoError(root.string() + ": not a directory (batch ROOT)");
  const fs::path base = withoutTrailingSeparator(root);
  const bool out_exists = fs::exists(out, ec);

  std::vector<BatchDataset> found;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
  if (ec) throw IoError(root.string() + ": cannot list: " + ec.message());
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) throw IoError(root.string() + ": cannot list: " + ec.message());
    const fs::directory_entry& entry = *it;
    std::error_code e2;
    if (entry.is_directory(e2) && !entry.is_symlink(e2)) {
      if (out_exists && fs::equivalent(entry.path(), out, e2)) it.disable_recursion_pending();
      continue;
    }
    if (!hasYamlExtension(entry.path()) || !entry.is_regular_file(e2)) continue;
    const std::string rel = entry.path().lexically_relative(base).generic_string();
    if (!shard.contains(rel)) continue;
    if (!looksLikeDatasetManifest(entry.path())) continue;
    BatchDataset d;
    d.relative = rel;
    d.manifest = entry.path();
    const fs::path rel_path(rel);
    d.result = out / rel_path.parent_path() / (rel_path.stem().string() + ".result.yaml");
    found.push_back(std::move(d));
  }
  std::sort(found.begin(), found.end(),
            [](const BatchDataset& a, const BatchDataset& b) { return a.relative < b.relative; });
  std::map<fs::path, std::string> owner;
  for (BatchDataset& d : found) {
    auto [pos, inserted] = owner.emplace(d.result, d.relative);
    if (!inserted)
      d.collision = "result path " + d.result.string() + " is also the result of " + pos->second +
                    " (rename one manifest)";
  }
  return found;
}

bool isResultUpToDate(const Dataset& dataset, const fs::path& result) {
  std::error_code ec;
  const fs::file_time_type t_result = fs::last_write_time(result, ec);
  if (ec) return false;
  auto older = [&](const fs::path& input) {
    std::error_code e;
    const fs::file_time_type t = fs::last_write_time(input, e);
    return !e && t < t_result;
  };
  if (!older(dataset.manifest_path) || !older(dataset.poses_path)) return false;
  for (const DatasetSample& s : dataset.samples)
    if (!older(s.scan_path)) return false;
  return true;
}

std::size_t removeStaleTemporaries(const std::vector<BatchDataset>& datasets,
                                   const fs::path& summary) {
  std::map<fs::path, std::set<std::string>> prefixes;  // dir -> ".NAME.tmp."
  for (const BatchDataset& d : datasets)
    prefixes[d.result.parent_path()].insert("." + d.result.filename().string() + ".tmp.");
  prefixes[summary.parent_path()].insert("." + summary.filename().string() + ".tmp.");
  std::size_t removed = 0;
  for (const auto& [dir, names] : prefixes) {
    std::error_code ec;
    fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec);
    if (ec) continue;  // not created yet: nothing stale
    for (; it != fs::directory_iterator(); it.increment(ec)) {
      if (ec) break;
      const std::string name = it->path().filename().string();
      if (name.empty() || name[0] != '.') continue;
      const auto tmp = name.find(".tmp.");
      if (tmp == std::string::npos) continue;
      if (!names.count(name.substr(0, tmp + 5))) continue;
      std::error_code e2;
      if (fs::remove(it->path(), e2)) ++removed;
    }
  }
  return removed;
}

std::string toString(BatchStatus status) {
  switch (status) {
    case BatchStatus::Ok: return "ok";
    case BatchStatus::Skipped: return "skipped";
    case BatchStatus::Failed: break;
  }
  return "failed";
}

BatchRow processDataset(const BatchDataset& dataset, const fs::path& out,
                        const BatchOptions& options) {
  const Clock::time_point t0 = Clock::now();
  BatchRow row;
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
      if (existing && existing->method == method) {
        fillFromResult(row, *existing);
        row.status = BatchStatus::Skipped;
        row.message = "up to date";
        row.result = result_rel;
        row.elapsed_s = secondsSince(t0);
        return row;
      }
    }
    CalibrationOptions calibration_options;
    calibration_options.method = options.method;
    calibration_options.leave_one_out = options.leave_one_out;
    const CalibrationResult result = calibrate(ds, calibration_options);
    std::error_code ec;
    fs::create_directories(dataset.result.parent_path(), ec);
    if (ec)
      throw IoError(dataset.result.parent_path().string() + ": cannot create directory: " + ec.message());
    writeResult(result, dataset.result);
    fillFromResult(row, result);
    row.status = BatchStatus::Ok;
    row.result = result_rel;
  } catch (const std::exception& e) {
    BatchRow failed;
    failed.dataset = row.dataset;
    failed.status = BatchStatus::Failed;
    failed.message = e.what();
    failed.profiles = row.profiles;
    row = std::move(failed);
    // A result left from an earlier run no longer matches this dataset: the summary and
    // OUT must agree, so a failed dataset has no result file.
    if (dataset.collision.empty()) {
      std::error_code ignored;
      fs::remove(dataset.result, ignored);
    }
  }
  row.elapsed_s = secondsSince(t0);
  return row;
}

BatchReport runBatch(const std::vector<BatchDataset>& datasets, const fs::path& out,
                     const BatchOptions& options) {
  const Clock::time_point t0 = Clock::now();
  const std::size_t n = datasets.size();
  unsigned jobs = options.jobs ? options.jobs : std::thread::hardware_concurrency();
  if (jobs == 0) jobs = 1;
  if (jobs > n) jobs = static_cast<unsigned>(std::max<std::size_t>(n, 1));

  std::vector<std::optional<BatchRow>> rows(n);
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  BatchProgress progress;
  progress.total = n;
  std::exception_ptr callback_error;

  auto worker = [&] {
    for (;;) {
      if (options.stop && options.stop->load()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= n) return;
      BatchRow row = processDataset(datasets[i], out, options);
      std::lock_guard<std::mutex> lock(mutex);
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
    }
  };
  if (jobs <= 1) {
    worker();
  } else {
    std::vector<std::thread> threads;
    threads.reserve(jobs);
    for (unsigned j = 0; j < jobs; ++j) threads.emplace_back(worker);
    for (std::thread& t : threads) t.join();
  }
  if (callback_error) std::rethrow_exception(callback_error);

  BatchReport report;
  report.rows.reserve(n);
  for (auto& r : rows) {
    if (!r) {
      ++report.not_started;
      continue;
    }
    report.rows.push_back(std::move(*r));
  }
  report.ok = progress.ok;
  report.failed = progress.failed;
  report.skipped = progress.skipped;
  report.profiles = progress.profiles;
  report.elapsed_s = secondsSince(t0);
  return report;
}

const std::vector<std::string>& summaryColumns() {
  static const std::vector<std::string> columns = {
      "dataset", "status", "message", "rms",  "max",     "mean",     "count",
      "verify_rms", "verify_max", "verify_count", "tx", "ty", "tz", "rx", "ry", "rz",
      "method", "profiles", "result", "elapsed_s"};
  return columns;
}

std::string summaryToCsv(std::vector<BatchRow> rows) {
  std::sort(rows.begin(), rows.end(),
            [](const BatchRow& a, const BatchRow& b) { return a.dataset < b.dataset; });
  std::string out;
  appendCsvRow(out, summaryColumns());
  for (const BatchRow& r : rows) {
    std::vector<std::string> f;
    f.reserve(summaryColumns().size());
    f.push_back(r.dataset);
    f.push_back(toString(r.status));
    f.push_back(r.message);
    const bool c = r.calibrate.has_value();
    f.push_back(c ? summaryNumber(r.calibrate->rms) : "");
    f.push_back(c ? summaryNumber(r.calibrate->max) : "");
    f.push_back(c ? summaryNumber(r.calibrate->mean) : "");
    f.push_back(c ? std::to_string(r.calibrate->count) : "");
    const bool v = r.verify.has_value();
    f.push_back(v ? summaryNumber(r.verify->rms) : "");
    f.push_back(v ? summaryNumber(r.verify->max) : "");
    f.push_back(v ? std::to_string(r.verify->count) : "");
    for (int k = 0; k < 3; ++k) f.push_back(r.translation ? summaryNumber((*r.translation)[k]) : "");
    for (int k = 0; k < 3; ++k) f.push_back(r.rotation_deg ? summaryNumber((*r.rotation_deg)[k]) : "");
    f.push_back(r.method);
    f.push_back(std::to_string(r.profiles));
    f.push_back(r.result);
    f.push_back(formatFixed(r.elapsed_s, 3));
    appendCsvRow(out, f);
  }
  return out;
}

void writeSummary(const std::vector<BatchRow>& rows, const fs::path& path) {
  if (path.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  writeFileAtomic(path, summaryToCsv(rows));
}

SummaryTable readSummary(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open summary");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();

  std::vector<std::vector<std::string>> records;
  std::vector<int> record_line;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false, field_started = false;
  int line = 1, start_line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"' && field.empty() && !field_started) {
      quoted = true;
      field_started = true;
    } else if (c == ',') {
      record.push_back(std::move(field));
      field.clear();
      field_started = false;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      record.push_back(std::move(field));
      field.clear();
      field_started = false;
      if (!(record.size() == 1 && record[0].empty())) {
        records.push_back(std::move(record));
        record_line.push_back(start_line);
      }
      record.clear();
      ++line;
      start_line = line;
    } else {
      field += c;
      field_started = true;
    }
  }
  if (quoted) throw InvalidInput(path.string() + ":" + std::to_string(start_line) + ": unterminated quoted field");
  if (field_started || !record.empty()) {
    record.push_back(std::move(field));
    records.push_back(std::move(record));
    record_line.push_back(start_line);
  }
  if (records.empty()) throw InvalidInput(path.string() + ": empty summary (no header row)");
  SummaryTable table;
  table.header = std::move(records[0]);
  if (table.header.empty() || table.header[0] != "dataset")
    throw InvalidInput(path.string() + ":1: first column is " +
                       quoteInput(table.header.empty() ? std::string() : table.header[0]) +
                       ", expected 'dataset' (not a spherecal batch summary)");
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (records[r].size() != table.header.size())
      throw InvalidInput(path.string() + ":" + std::to_string(record_line[r]) + ": " +
                         std::to_string(records[r].size()) + " fields, expected " +
                         std::to_string(table.header.size()) + " (as in the header)");
    table.rows.push_back(std::move(records[r]));
  }
  return table;
}

SummaryTable mergeSummaries(const std::vector<fs::path>& paths) {
  if (paths.empty()) throw InvalidInput("--merge: no summary given");
  SummaryTable merged;
  std::map<std::string, std::string> seen;  // dataset -> summary path
  for (std::size_t i = 0; i < paths.size(); ++i) {
    SummaryTable t = readSummary(paths[i]);
    if (i == 0) {
      merged.header = t.header;
    } else if (t.header != merged.header) {
      throw InvalidInput(paths[i].string() + ":1: header differs from " + paths[0].string() +
                         "'s (summaries from different spherecal versions?)");
    }
    for (auto& row : t.rows) {
      auto [pos, inserted] = seen.emplace(row[0], paths[i].string());
      if (!inserted)
        throw InvalidInput("--merge: dataset " + row[0] + " is in both " + pos->second + " and " +
                           paths[i].string() + " (overlapping shards?)");
      merged.rows.push_back(std::move(row));
    }
  }
  std::sort(merged.rows.begin(), merged.rows.end(),
            [](const std::vector<std::string>& a, const std::vector<std::string>& b) {
              return a[0] < b[0];
            });
  return merged;
}

std::string summaryTableToCsv(const SummaryTable& table) {
  std::string out;
  appendCsvRow(out, table.header);
  for (const auto& row : table.rows) appendCsvRow(out, row);
  return out;
}

}  // namespace spherecal
