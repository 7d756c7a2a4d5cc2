// SPDX-License-Identifier: BSD-3-Clause
// Batch: the summary CSV (columns, writing, reading back, merging shards).
#include "spherecal/calibration/batch.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/text.h"

namespace spherecal {
namespace fs = std::filesystem;

namespace {

/// A summary figure: 9 significant digits, "nan" (never "-nan"), "inf", "-inf".
std::string summaryNumber(double v) { return std::isnan(v) ? "nan" : formatSignificant(v, 9); }
}  // namespace

const std::vector<std::string>& summaryColumns() {
  static const std::vector<std::string> columns = {
      "dataset", "status", "message", "rms",  "max",     "mean",     "count",
      "verify_rms", "verify_max", "verify_count", "tx", "ty", "tz", "rx", "ry", "rz",
      "method", "profiles", "result", "elapsed_s"};
  return columns;
}

namespace {

/// The summary's table of `rows`, sorted by dataset.
SummaryTable summaryTableOf(std::vector<BatchRow> rows) {
  std::sort(rows.begin(), rows.end(),
            [](const BatchRow& a, const BatchRow& b) { return a.dataset < b.dataset; });
  SummaryTable t;
  t.header = summaryColumns();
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
    t.rows.push_back(std::move(f));
  }
  return t;
}

}  // namespace

std::string summaryToCsv(std::vector<BatchRow> rows) { return summaryTableToCsv(summaryTableOf(std::move(rows))); }

void writeSummary(const std::vector<BatchRow>& rows, const fs::path& path) {
  if (path.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  writeFileAtomic(path, summaryToCsv(rows));
}

void writeSummaryKeeping(const std::vector<BatchRow>& rows, const std::vector<std::string>& not_started,
                         const fs::path& path) {
  SummaryTable table = summaryTableOf(rows);
  std::error_code ec;
  if (!not_started.empty() && fs::exists(path, ec)) {
    try {
      const SummaryTable previous = readSummary(path);
      if (previous.header == table.header) {
        const std::set<std::string> wanted(not_started.begin(), not_started.end());
        for (const auto& row : previous.rows)
          if (wanted.count(row[0])) table.rows.push_back(row);
        std::sort(table.rows.begin(), table.rows.end(),
                  [](const std::vector<std::string>& a, const std::vector<std::string>& b) { return a[0] < b[0]; });
      }
    } catch (const Error&) {
      // An unreadable previous summary keeps nothing; the next full run rewrites it.
    }
  }
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  writeFileAtomic(path, summaryTableToCsv(table));
}

void requireSummaryTarget(const fs::path& path) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(path, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_regular_file(fs::status(path, ec)))
    throw InvalidInput(path.string() + ": --summary: not a regular file (a folder, FIFO or device): not replaced");
  if (fs::file_size(path, ec) == 0 && !ec) return;  // an empty file holds nothing to lose
  const std::vector<std::string>& columns = summaryColumns();  // the header's first three, as written
  const std::string header = columns[0] + "," + columns[1] + "," + columns[2] + ",";
  std::ifstream in(path, std::ios::binary);
  std::string first(header.size(), '\0');
  in.read(first.data(), static_cast<std::streamsize>(first.size()));  // the header's length only
  if (in.gcount() != static_cast<std::streamsize>(header.size()) || first != header)
    throw InvalidInput(path.string() + ": --summary: exists and is not a batch summary (its first line is not the "
                       "summary's header; a dataset's poses CSV or manifest?): not replaced");
}

SummaryTable readSummary(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open summary");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();

  // One record per line, or over several where a quoted field holds a line break.
  std::vector<std::vector<std::string>> records;
  std::vector<int> record_line;
  std::istringstream lines(text);
  std::string line, record;
  std::vector<std::string> fields;
  bool open = false;
  int line_no = 0, start_line = 1;
  while (std::getline(lines, line)) {
    ++line_no;
    record = open ? record + "\n" + line : line;
    if (!open) start_line = line_no;
    open = !splitCsvLine(record, fields);
    if (open || (fields.size() == 1 && fields[0].empty())) continue;  // an open quote, or a blank line
    records.push_back(fields);
    record_line.push_back(start_line);
  }
  if (open) throw InvalidInput(path.string() + ":" + std::to_string(start_line) + ": unterminated quoted field");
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

SummaryTable mergeSummaries(const std::vector<fs::path>& paths, const std::string& what) {
  if (paths.empty()) throw InvalidInput(what + ": no summary given");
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
    const auto status = std::find(t.header.begin(), t.header.end(), "status");
    if (status == t.header.end()) throw InvalidInput(paths[i].string() + ":1: no column 'status'");
    const std::size_t sc = static_cast<std::size_t>(status - t.header.begin());
    for (auto& row : t.rows) {
      // The merged counts are of these three: a row of any other status is no batch's.
      if (row[sc] != "ok" && row[sc] != "failed" && row[sc] != "skipped")
        throw InvalidInput(paths[i].string() + ": dataset " + row[0] + ": status " + quoteInput(row[sc]) +
                           ", expected ok, failed or skipped");
      auto [pos, inserted] = seen.emplace(row[0], paths[i].string());
      if (!inserted)
        throw InvalidInput(what + ": dataset " + row[0] + " is in both " + pos->second + " and " +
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
