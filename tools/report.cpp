// SPDX-License-Identifier: BSD-3-Clause
// `spherecal report RESULT.yaml [--dataset MANIFEST] -o report.html`
// `spherecal report --summary OUT/summary.csv -o DIR [--root ROOT] [--reference DATASET]`
#include <iostream>
#include <memory>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/report/report.h"

namespace spherecal::cli {
namespace {

struct ReportArgs {
  std::string result, dataset, output, summary, root, reference, results;
  bool no_dataset_reports = false, quiet = false;
  unsigned jobs = 0;
};

int runReport(const ReportArgs& args) {
  if (!args.summary.empty()) {
    if (!args.result.empty())
      throw InvalidInput("report --summary takes no RESULT (" + quoteInput(args.result) +
                         "): spherecal report --summary OUT/summary.csv -o DIR");
    if (!args.dataset.empty())
      throw InvalidInput("report --summary takes no --dataset (each row's manifest is found from its result, or "
                         "under --root)");
    BatchReportOptions options;
    options.root = args.root;
    options.results = args.results;
    options.reference = args.reference;
    options.dataset_reports = !args.no_dataset_reports;
    options.jobs = args.jobs;
    const BatchReportSummary s = writeBatchReport(args.summary, args.output, options);
    if (!args.quiet)
      for (const std::string& w : s.warnings) std::cerr << "report: " << w << '\n';
    std::cout << "report: index of " << s.datasets << " datasets and " << s.reports
              << " dataset reports written to " << args.output << "/index.html\n";
    return 0;
  }
  if (args.result.empty()) throw UsageError("report: RESULT is required (or --summary SUMMARY.csv)");
  if (!args.root.empty() || !args.results.empty() || !args.reference.empty() || args.no_dataset_reports || args.jobs)
    throw UsageError("report: --root, --results, --reference, --no-dataset-reports and --jobs go with --summary");
  const CalibrationResult result = readResult(args.result);
  // A transform with a NaN was drawn as an identity rotation, without a warning.
  requireFiniteSolution(result, args.result);
  std::optional<Dataset> dataset;
  if (!args.dataset.empty()) dataset = loadDataset(args.dataset);
  NamedInputs inputs = dataset ? datasetInputs(*dataset) : NamedInputs{};
  inputs.emplace_back("the calibration", args.result);
  refuseInputAsOutput("-o", args.output, inputs);
  ReportOptions options;
  options.dataset_hint = kReportDatasetHint;
  writeCalibrationReport(result, dataset ? &*dataset : nullptr, args.output, options);
  std::cout << "report written to " << args.output << '\n';
  return 0;
}

const CommandRegistrar kReportCommand{
    "report", "Write a calibration report (one self-contained HTML file), or a batch index.", 35,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<ReportArgs>();
      app.footer(
          "One HTML file that opens in any browser without network: summary and warnings, the\n"
          "transform (matrix, quaternion, the robot's angle convention), residuals per sample\n"
          "(with rejection reasons and thresholds) and split in scanner x, y, z, section radius\n"
          "r/R against the best band, pose coverage, and with --dataset every profile with its\n"
          "fitted circle (click to enlarge). Plots by Vega 5, inlined from Debian's libjs-vega\n"
          "(/usr/share/javascript/vega; SPHERECAL_VEGA_DIR overrides). Lengths in mm.\n"
          "--summary: an index over a batch (status, residuals, links to one report per dataset\n"
          "written beside it as DIR/a/b/NAME.html for ROOT/a/b/NAME.yaml, drift of the transform against the\n"
          "manifests' `acquired` date, else the scans' modification time).\n"
          "Files are written atomically. Exit codes: 0 ok, 2 usage error or invalid input.\n"
          "Examples:\n"
          "  spherecal report cell.result.yaml --dataset cell/dataset.yaml -o cell.html\n"
          "  spherecal report --summary out/summary.csv --root archive -o out/report");
      app.add_option("result", args->result, "calibration result YAML");
      app.add_option("-d,--dataset", args->dataset,
                     "the dataset manifest: adds the profiles and the pose orientations");
      app.add_option("-o,--output", args->output, "HTML file to write (with --summary: a folder)")->required()->check(nonEmptyPath());
      app.add_option("--summary", args->summary, "a batch summary CSV: write DIR/index.html instead");
      app.add_option("--root", args->root,
                     "with --summary: the batch ROOT (finds the manifests; default: each result's "
                     "`dataset` path)");
      app.add_option("--results", args->results,
                     "with --summary: the batch OUT its result paths are relative to (default: the "
                     "summary's folder; give it for a summary written with batch --summary FILE)");
      app.add_option("--reference", args->reference,
                     "with --summary: dataset (as in the summary) the drift is measured from "
                     "(default: the earliest)");
      app.add_flag("--no-dataset-reports", args->no_dataset_reports,
                   "with --summary: only the index, no per-dataset reports");
      app.add_option("-j,--jobs", args->jobs, "with --summary: threads writing the dataset reports (default: number of cores)")
          ->check(CLI::Range(1u, 1024u));
      app.add_flag("-q,--quiet", args->quiet, "no warnings on stderr");
      return [args] { return runReport(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
