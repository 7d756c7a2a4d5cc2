// SPDX-License-Identifier: BSD-3-Clause
// The batch index: one row per dataset of a batch summary, links to each dataset's report,
// and the drift of the transform against the acquisition date.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/parallel.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "report_internal.h"
#include "specs.h"

namespace spherecal {
namespace fs = std::filesystem;
namespace {

using detail::axis;
using detail::fmtNum;
using detail::jnum;
using detail::json;
using detail::linearScale;
using detail::specText;
using detail::topLegend;
using detail::vegaSpec;

using detail::kRadToDeg;

/// Percent-encoding of a relative path for an href (RFC 3986 unreserved characters and '/'
/// stay), so a dataset named `a#b` or `<x>` links to its file and cannot break the markup.
std::string urlPath(const std::string& path) {
  static const char* const kHex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

/// A date as the plots' UTC scale reads it: a date-time without a zone (the manifest's
/// `acquired: 2024-05-01T10:00`, the scans' UTC time) gets `Z`, else a browser parses it as
/// its own local time and the point moves with the viewer's time zone. Dates alone are UTC
/// already (ECMAScript), and a stated zone is kept.
std::string utcDate(const std::string& date) {
  const std::size_t t = date.find('T');
  if (t == std::string::npos) return date;
  const std::string time = date.substr(t + 1);
  if (time.find_first_of("Zz+-") != std::string::npos) return date;
  return date + "Z";
}

/// Newest modification time of the dataset's scans (of its poses CSV for a centres-only
/// one, which holds the measurements), as an ISO date-time (UTC).
std::optional<std::string> scansDate(const Dataset& ds) {
  std::optional<fs::file_time_type> newest;
  std::vector<fs::path> inputs;
  if (ds.centres_only) inputs.push_back(ds.poses_path);
  for (const DatasetSample& s : ds.samples)
    if (!ds.centres_only) inputs.push_back(s.scan_path);
  for (const fs::path& input : inputs) {
    std::error_code ec;
    const fs::file_time_type t = fs::last_write_time(input, ec);
    if (!ec && (!newest || t > *newest)) newest = t;
  }
  if (!newest) return std::nullopt;
  // file_time_type's clock is not system_clock in C++17: shift by the two clocks' now().
  const auto sys = std::chrono::time_point_cast<std::chrono::system_clock::duration>(
      *newest - fs::file_time_type::clock::now() + std::chrono::system_clock::now());
  const std::time_t tt = std::chrono::system_clock::to_time_t(sys);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return std::string(buf);
}

struct Entry {
  std::string dataset, status, message, result_rel, report_rel;
  std::optional<CalibrationResult> result;
  std::optional<std::string> date;
  std::string date_source;  ///< "manifest" | "scans" | ""
  std::string report_error;
};

std::string column(const SummaryTable& t, const std::vector<std::string>& row, const std::string& name) {
  for (std::size_t i = 0; i < t.header.size() && i < row.size(); ++i)
    if (t.header[i] == name) return row[i];
  return {};
}

json driftSpec(const std::vector<const Entry*>& dated, const Entry& ref, bool rotation) {
  const Eigen::Isometry3d T_ref = ref.result->transform.rigidPart();
  json rows = json::array();
  for (const Entry* e : dated) {
    const Eigen::Isometry3d T = e->result->transform.rigidPart();
    if (rotation) {
      const double angle = Eigen::AngleAxisd(T.linear() * T_ref.linear().transpose()).angle() * kRadToDeg;
      const double sigma = e->result->sigma_rotation_deg ? e->result->sigma_rotation_deg->maxCoeff() : NAN;
      rows.push_back({{"date", utcDate(*e->date)}, {"dataset", e->dataset}, {"series", "angle"}, {"value", angle},
                      {"lo", jnum(angle - sigma)}, {"hi", jnum(angle + sigma)}});
    } else {
      static const char* const kSeries[] = {"dx", "dy", "dz"};
      const Eigen::Vector3d d = T.translation() - T_ref.translation();
      for (int k = 0; k < 3; ++k) {
        const double sigma = e->result->sigma_translation_mm ? (*e->result->sigma_translation_mm)[k] : NAN;
        rows.push_back({{"date", utcDate(*e->date)}, {"dataset", e->dataset}, {"series", kSeries[k]}, {"value", d[k]},
                        {"lo", jnum(d[k] - sigma)}, {"hi", jnum(d[k] + sigma)}});
      }
    }
  }
  const std::string tag = rotation ? "drift-r" : "drift-t";
  json spec = vegaSpec(1000, 230);
  spec["data"] = {{{"name", "drift"}, {"values", rows}, {"format", {{"parse", {{"date", "date"}}}}}},
                  {{"name", "bars"}, {"source", "drift"}, {"transform", {{{"type", "filter"}, {"expr", "datum.lo !== null"}}}}}};
  spec["scales"] = {{{"name", "x"}, {"type", "utc"}, {"domain", {{"data", "drift"}, {"field", "date"}}}, {"range", "width"},
                     {"nice", true}, {"padding", 12}},
                    linearScale("y", json{{"data", "drift"}, {"fields", {"value", "lo", "hi"}}}, "height", true),
                    {{"name", "series"}, {"type", "ordinal"}, {"domain", rotation ? json{"angle"} : json{"dx", "dy", "dz"}},
                     {"range", rotation ? json{"#5f3dc4"} : json{"#e8590c", "#1971c2", "#2f9e44"}}}};
  spec["axes"] = {axis("bottom", "x", "acquisition date (manifest `acquired`, else the scans' modification time)"),
                  axis("left", "y", rotation ? "rotation angle from the reference (deg)" : "translation minus reference (mm)", true)};
  spec["legends"] = {topLegend("stroke", "series", rotation ? "rotation" : "component")};
  const std::string tooltip =
      "{title: datum.dataset, 'date': utcFormat(datum.date, '%Y-%m-%d %H:%M'), 'series': datum.series, 'value': "
      "format(datum.value, '.4f'), '1 sigma': datum.lo === null ? 'none' : format((datum.hi - datum.lo) / 2, '.4f')}";
  spec["marks"] = {
      {{"type", "group"},
       {"from", {{"facet", {{"name", "line"}, {"data", "drift"}, {"groupby", "series"}}}}},
       {"marks",
        {{{"type", "line"}, {"from", {{"data", "line"}}},
          {"encode", {{"enter", {{"x", {{"scale", "x"}, {"field", "date"}}}, {"y", {{"scale", "y"}, {"field", "value"}}},
                                 {"stroke", {{"scale", "series"}, {"field", "series"}}}, {"strokeOpacity", {{"value", 0.5}}}}}}}}}}},
      {{"type", "rule"}, {"name", tag + "-sigma"}, {"from", {{"data", "bars"}}},
       {"encode", {{"enter", {{"x", {{"scale", "x"}, {"field", "date"}}}, {"y", {{"scale", "y"}, {"field", "lo"}}},
                              {"y2", {{"scale", "y"}, {"field", "hi"}}}, {"stroke", {{"scale", "series"}, {"field", "series"}}},
                              {"strokeWidth", {{"value", 1.5}}}}}}}},
      {{"type", "symbol"}, {"name", tag}, {"from", {{"data", "drift"}}},
       {"encode", {{"enter", {{"x", {{"scale", "x"}, {"field", "date"}}}, {"y", {{"scale", "y"}, {"field", "value"}}},
                              {"fill", {{"scale", "series"}, {"field", "series"}}}, {"size", {{"value", 50}}},
                              {"tooltip", {{"signal", tooltip}}}}}}}}};
  return spec;
}

json rmsSpec(const std::vector<const Entry*>& dated) {
  json rows = json::array();
  for (const Entry* e : dated) {
    rows.push_back({{"date", utcDate(*e->date)}, {"dataset", e->dataset}, {"series", "calibrate rms"}, {"value", e->result->calibrate.rms}});
    if (e->result->verify && e->result->verify->count > 0)
      rows.push_back({{"date", utcDate(*e->date)}, {"dataset", e->dataset}, {"series", "verify rms"}, {"value", e->result->verify->rms}});
  }
  json spec = vegaSpec(1000, 180);
  spec["data"] = {{{"name", "rms"}, {"values", rows}, {"format", {{"parse", {{"date", "date"}}}}}}};
  spec["scales"] = {{{"name", "x"}, {"type", "utc"}, {"domain", {{"data", "rms"}, {"field", "date"}}}, {"range", "width"},
                     {"nice", true}, {"padding", 12}},
                    linearScale("y", json{{"data", "rms"}, {"field", "value"}}, "height", true),
                    {{"name", "series"}, {"type", "ordinal"}, {"domain", {"calibrate rms", "verify rms"}},
                     {"range", {"#1f5fa8", "#2f9e44"}}}};
  spec["axes"] = {axis("bottom", "x", "acquisition date"), axis("left", "y", "residual rms (mm)", true)};
  spec["legends"] = {topLegend("fill", "series", "residuals")};
  spec["marks"] = {{{"type", "symbol"}, {"name", "drift-rms"}, {"from", {{"data", "rms"}}},
                    {"encode", {{"enter", {{"x", {{"scale", "x"}, {"field", "date"}}}, {"y", {{"scale", "y"}, {"field", "value"}}},
                                           {"fill", {{"scale", "series"}, {"field", "series"}}}, {"size", {{"value", 50}}},
                                           {"tooltip", {{"signal", "{title: datum.dataset, 'series': datum.series, 'rms (mm)': format(datum.value, '.4f')}"}}}}}}}}};
  return spec;
}

InvalidInput referenceNotFound(const fs::path& summary_csv, const std::string& reference) {
  return InvalidInput(summary_csv.string() + ": reference dataset " + quoteInput(reference) +
                      " is not in the summary with a result");
}

/// The error of a --reference that is not a dataset of the summary with a readable result,
/// thrown before any page is written (the drift section checks it again once the pages are).
void requireReference(const SummaryTable& table, const fs::path& base, const fs::path& summary_csv,
                      const std::string& reference) {
  for (const auto& row : table.rows) {
    if (column(table, row, "dataset") != reference) continue;
    const std::string result = column(table, row, "result");
    if (result.empty() || column(table, row, "status") == "failed") break;
    readResult(base / result);  // its own error names the file
    return;
  }
  throw referenceNotFound(summary_csv, reference);
}

/// The plotting library the batch report's pages share, in the report folder.
constexpr const char* kSharedVega = "vega.js";

/// A dataset's report inside the report folder: its path relative to ROOT with .html for the
/// manifest's extension; `index.html` is the index, so a ROOT/index.yaml is index.dataset.html.
/// A summary row that is not such a path (absolute, or with a `..`: an edited summary) would
/// write outside the folder and is refused.
fs::path datasetReportPath(const std::string& dataset) {
  const fs::path p(dataset);
  bool up = false;
  for (const fs::path& part : p) up |= part == "..";
  if (p.empty() || p.has_root_path() || up)
    throw InvalidInput("the summary's dataset " + quoteInput(dataset) +
                       " is not a path inside ROOT, so its report would be written outside the report folder: not written");
  fs::path rel = fs::path(p).replace_extension(".html");
  if (rel == "index.html") rel = "index.dataset.html";
  return rel;
}

}  // namespace

void makeReportFolder(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir))
    throw IoError(dir.string() + ": cannot create the report folder" + (ec ? ": " + ec.message() : std::string()));
}

BatchReportSummary writeBatchReport(const fs::path& summary_csv, const fs::path& dir, const BatchReportOptions& options) {
  const SummaryTable table = readSummary(summary_csv);
  const fs::path vega_dir = options.report.vega_dir.empty() ? defaultVegaDir() : options.report.vega_dir;
  const std::string vega_library = vegaLibrary(vega_dir);  // fail before writing anything
  for (const auto& [option, folder] : {std::pair{"--results", options.results}, std::pair{"--root", options.root}})
    if (!folder.empty() && !fs::is_directory(folder))
      throw InvalidInput(std::string(option) + " " + quoteInput(folder.string()) + ": not a folder");
  const fs::path base = options.results.empty() ? summary_csv.parent_path() : options.results;
  // A summary written elsewhere (batch --summary FILE) names its results relative to OUT: with
  // none of them beside it, the index would have no page at all (a review: exit 0, an index of
  // 4 datasets and 0 reports). Refused before anything is written, saying what to give.
  {
    std::size_t listed = 0, present = 0;
    std::string first;
    for (const std::vector<std::string>& row : table.rows) {
      const std::string rel = column(table, row, "result");
      if (rel.empty() || column(table, row, "status") == "failed") continue;
      ++listed;
      std::error_code ec;
      if (fs::exists(base / rel, ec)) ++present;
      if (first.empty()) first = rel;
    }
    if (listed > 0 && present == 0)
      throw InvalidInput(summary_csv.string() + ": none of the " + std::to_string(listed) + " results it lists is in " +
                         quoteInput(base.string()) + " (the first: " + quoteInput(first) + ")" +
                         (options.results.empty() ? ": give --results OUT, the batch's output folder, for a summary "
                                                    "written elsewhere (batch --summary)"
                                                  : ""));
  }
  if (!options.reference.empty()) requireReference(table, base, summary_csv, options.reference);
  makeReportFolder(dir);
  // One copy of the plotting library for the index and every page (each inlined 450 kB of it:
  // 200 datasets wrote 196 MB).
  writeFileAtomic(dir / kSharedVega, vega_library);
  BatchReportSummary summary;
  summary.datasets = table.rows.size();

  // One entry per row: its result, date and page. The pages (a refit of every profile) are
  // most of the time and independent of each other: they are written on `jobs` threads, each
  // taking the next row; entries, warnings and counts are then read in row order.
  // Two rows whose pages would be one file (ROOT/index.yaml and ROOT/index.dataset.yaml) would
  // be written at once on two threads: the later row gets no page, and says whose it is.
  std::vector<std::string> clash(table.rows.size());
  if (options.dataset_reports) {
    std::map<fs::path, std::string> pages;
    for (std::size_t i = 0; i < table.rows.size(); ++i) {
      const std::string dataset = column(table, table.rows[i], "dataset");
      fs::path page;
      try {
        page = datasetReportPath(dataset);
      } catch (const Error&) {
        continue;  // refused again, with its reason, when the row is built
      }
      const auto [it, fresh] = pages.emplace(page, dataset);
      if (!fresh) clash[i] = "its page " + page.generic_string() + " would be the page of " + it->second + ": not written";
    }
  }
  auto build = [&](std::size_t i) {
    const std::vector<std::string>& row = table.rows[i];
    Entry e;
    e.dataset = column(table, row, "dataset");
    e.status = column(table, row, "status");
    e.message = column(table, row, "message");
    e.result_rel = column(table, row, "result");
    std::optional<Dataset> ds;
    if (e.result_rel.empty() || e.status == "failed") return e;
    try {
      e.result = readResult(base / e.result_rel);
      requireFiniteSolution(*e.result, (base / e.result_rel).string());
      const fs::path manifest = !options.root.empty() ? options.root / e.dataset : fs::path(e.result->dataset);
      if (!manifest.empty()) {
        try {
          ds = loadDataset(manifest);
        } catch (const Error& err) {
          e.report_error = std::string("dataset not loaded (no profiles or orientations): ") + err.what();
        }
      }
      if (e.result->acquired) {
        e.date = e.result->acquired, e.date_source = "manifest";
      } else if (ds && ds->acquired) {
        e.date = ds->acquired, e.date_source = "manifest";
      } else if (ds) {
        e.date = scansDate(*ds);
        if (e.date) e.date_source = "scans";
      }
      if (!clash[i].empty()) {
        e.report_error = clash[i];
      } else if (options.dataset_reports) {
        fs::path rel = datasetReportPath(e.dataset);
        const fs::path out = dir / rel;
        ReportOptions ro = options.report;
        ro.vega_dir = vega_dir;
        std::string up;
        for (std::size_t depth = std::distance(rel.begin(), rel.end()); depth > 1; --depth) up += "../";
        ro.back_link = up + "index.html";
        ro.vega_src = up + kSharedVega;
        ro.jobs = 1;  // the pages are what runs in parallel here
        ro.title = "Calibration report: " + e.dataset;
        std::error_code ec;
        fs::create_directories(out.parent_path(), ec);
        writeCalibrationReport(*e.result, ds ? &*ds : nullptr, out, ro);
        e.report_rel = rel.generic_string();
      }
    } catch (const Error& err) {
      e.report_error = err.what();
    }
    return e;
  };
  std::vector<Entry> entries(table.rows.size());
  parallelFor(table.rows.size(), parallelThreads(options.jobs, table.rows.size()),
              [&](std::size_t i) { entries[i] = build(i); });
  for (const Entry& e : entries) {
    if (!e.report_rel.empty()) ++summary.reports;
    if (!e.report_error.empty()) summary.warnings.push_back(e.dataset + ": " + e.report_error);
  }

  // Drift: the datasets with a result and a date, in date order, against the reference.
  std::vector<const Entry*> dated;
  for (const Entry& e : entries)
    if (e.result && e.date) dated.push_back(&e);
  std::stable_sort(dated.begin(), dated.end(), [](const Entry* a, const Entry* b) { return *a->date < *b->date; });
  const Entry* ref = nullptr;
  if (!options.reference.empty()) {
    for (const Entry& e : entries)
      if (e.dataset == options.reference) ref = &e;
    if (!ref || !ref->result) throw referenceNotFound(summary_csv, options.reference);
  } else {
    for (const Entry* e : dated)
      if (e->status != "failed") {
        ref = e;
        break;
      }
  }

  HtmlPage page("Batch calibration index: " + summary_csv.string());
  std::string& b = page.body;
  std::size_t ok = 0, failed = 0, skipped = 0;
  for (const Entry& e : entries) ok += e.status == "ok", failed += e.status == "failed", skipped += e.status == "skipped";
  b += "<h1>Batch calibration index</h1>\n<p class=\"sub\">" + htmlEscape(summary_csv.string()) + ": " +
       std::to_string(entries.size()) + " datasets, " + std::to_string(ok) + " ok, " + std::to_string(failed) + " failed, " +
       std::to_string(skipped) + " skipped (up to date). Lengths in mm.</p>\n";
  b += "<h2 id=\"drift\">Drift of the transform</h2>\n";
  if (ref && dated.size() >= 1) {
    b += "<p>Reference: <b>" + htmlEscape(ref->dataset) + "</b>" + (ref->date ? " (" + htmlEscape(*ref->date) + ")" : "") +
         ". A jump that exceeds its error bars marks when the cell moved.</p>\n";
    b += page.plot("plot-drift-t", specText(driftSpec(dated, *ref, false)),
                   "Translation of each calibration minus the reference's, per component (mm), against the acquisition "
                   "date; bars: one standard deviation of that calibration.");
    b += page.plot("plot-drift-r", specText(driftSpec(dated, *ref, true)),
                   "Rotation angle between each calibration and the reference (deg) against the date; bars: the largest "
                   "of that calibration's rotation standard deviations (about x, y, z).");
    b += page.plot("plot-drift-rms", specText(rmsSpec(dated)),
                   "Residual rms of each calibration (calibrate and verify samples, mm) against the date.");
  } else {
    b += "<p class=\"note\">No dataset has both a result and a date: nothing to plot.</p>\n";
  }
  const std::size_t undated = std::count_if(entries.begin(), entries.end(), [](const Entry& e) { return e.result && !e.date; });
  if (undated > 0)
    b += "<p class=\"warn\">" + std::to_string(undated) + " dataset(s) with a result have no date (no `acquired` key, scans "
         "not found) and are left out of the drift plots.</p>\n";

  b += "<h2 id=\"datasets\">Datasets</h2>\n<table><tr><th>dataset</th><th>status</th><th>date</th><th>calibrate rms / max "
       "(mm)</th><th>verify rms / max (mm)</th><th>|&Delta;t| (mm)</th><th>&Delta;angle (deg)</th><th>message</th></tr>\n";
  for (const Entry& e : entries) {
    std::string name = htmlEscape(e.dataset);
    if (!e.report_rel.empty()) name = "<a href=\"" + htmlEscape(urlPath(e.report_rel)) + "\">" + name + "</a>";
    std::string cal = "\u2013", ver = "\u2013", dt = "\u2013", da = "\u2013";
    if (e.result) {
      cal = fmtNum(e.result->calibrate.rms) + " / " + fmtNum(e.result->calibrate.max);
      if (e.result->verify) ver = fmtNum(e.result->verify->rms) + " / " + fmtNum(e.result->verify->max);
      if (ref && ref->result) {
        const Eigen::Isometry3d T = e.result->transform.rigidPart(), R = ref->result->transform.rigidPart();
        dt = fmtNum((T.translation() - R.translation()).norm());
        da = fmtNum(Eigen::AngleAxisd(T.linear() * R.linear().transpose()).angle() * kRadToDeg, "%.5f");
      }
    }
    std::string message = e.message;
    if (!e.report_error.empty()) message += (message.empty() ? "" : "; ") + std::string("report: ") + e.report_error;
    b += "<tr><td class=\"mono\">" + name + "</td><td class=\"status-" + htmlEscape(e.status) + "\">" + htmlEscape(e.status) +
         "</td><td>" + (e.date ? htmlEscape(*e.date) + (e.date_source == "scans" ? " (scans)" : "") : "\u2013") +
         "</td><td class=\"num\">" + cal + "</td><td class=\"num\">" + ver + "</td><td class=\"num\">" + dt +
         "</td><td class=\"num\">" + da + "</td><td>" + htmlEscape(message) + "</td></tr>\n";
  }
  b += "</table>\n<p class=\"note\">Generated by spherecal " + htmlEscape(version()) +
       ". Plots drawn by Vega 5 (from " + std::string(kSharedVega) + " in this folder); the folder needs no network.</p>\n";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create the report folder: " + ec.message());
  page.vega_src = kSharedVega;
  writeFileAtomic(dir / "index.html", page.render(vega_dir));
  return summary;
}

}  // namespace spherecal
