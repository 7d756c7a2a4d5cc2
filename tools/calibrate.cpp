// SPDX-License-Identifier: BSD-3-Clause
// `spherecal calibrate MANIFEST -o RESULT.yaml [--method NAME] [--truth TRUTH.yaml] [--report R.html]`
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "command.h"
#include "spherecal/calibration/option_flags.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "spherecal/sim/simulator.h"
#include "summary.h"

namespace spherecal::cli {
namespace {

struct CalibrateArgs {
  std::string manifest, output, method = "best", model, truth, report;
  bool quiet = false, verbose = false, no_loo = false, fast_loo = false, robot_rotation = false;
  std::optional<double> robot_sigma, outlier_gate, max_robot_sigma;
};

/// Exit code of a calibration refused as implausible (README, "Exit codes").
constexpr int kExitImplausible = 5;

/// Where a refused calibration's result goes: RESULT's name with ".failed" before its
/// extension (cell.result.yaml -> cell.result.failed.yaml), so that RESULT itself is never a
/// refused solve and a good one there from an earlier run is kept (formats.md, exit 5).
std::filesystem::path failedPath(const std::filesystem::path& output) {
  std::filesystem::path p = output;
  p.replace_filename(output.stem().string() + ".failed" + output.extension().string());
  return p;
}

/// An output whose directory is missing (or not a directory) fails before the calibration,
/// and so before any other output is written: a run that exits 2 leaves no file behind.
void requireOutputDirectory(const std::string& output) {
  if (output.empty()) return;
  const std::filesystem::path dir = std::filesystem::absolute(output).parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw IoError(output + ": cannot create file: directory " + dir.string() + " does not exist");
  // Checked before the report is written: a RESULT that cannot be created after it left the
  // report behind with exit 2.
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw IoError(output + ": cannot create file: " + std::strerror(errno) + " (directory " + dir.string() + ")");
  requireReplaceableFile(output);
}

int runCalibrate(const CalibrateArgs& args) {
  const Dataset dataset = loadDataset(args.manifest);
  CalibrationOptions options;
  options.method = parseHandEyeMethod(args.method);
  options.leave_one_out = !args.no_loo;
  options.fast_leave_one_out = args.fast_loo;
  if (!args.model.empty()) {
    try {
      options.model = parseHandEyeModel(args.model);
    } catch (const InvalidInput& e) {
      throw InvalidInput(std::string("--model: ") + e.what());
    }
  }
  if (args.robot_sigma) {  // an override: the dataset's own estimate is not used
    options.hand_eye.robot_sigma = *args.robot_sigma;
    options.hand_eye.estimate_robot_sigma = false;
  }
  if (args.max_robot_sigma) options.hand_eye.max_robot_sigma = *args.max_robot_sigma;
  options.hand_eye.estimate_robot_rotation = args.robot_rotation;
  if (args.outlier_gate) options.hand_eye.outlier_gate = *args.outlier_gate;
  try {
    if (args.outlier_gate) requireMethodBest(options.method, "outlier_gate", "a gate");
    validateCalibrationOptions(options);
  } catch (const InvalidOption& e) {  // name the option as this command spells it
    const std::string& f = e.field();
    const char* flag = calibrateOptionFlag(f);
    if (!flag) throw;
    throw InvalidInput(std::string(flag) + ": " + e.what());
  }
  StepReporter reporter(args.quiet, args.verbose);
  options.jobs = 0;  // the scans on every core (a depth camera's clouds take seconds each)
  options.progress = [&](std::size_t i, std::size_t n, const std::string& scan) {
    reporter.step(i + 1, n, (dataset.centres_only ? "centre " : "fit ") + scan);
  };
  std::optional<SimTruth> truth;
  if (!args.truth.empty()) truth = readTruth(args.truth);  // fail before the long part
  if (!args.report.empty()) vegaScripts(defaultVegaDir());  // the plotting library too
  requireOutputDirectory(args.output);                      // and the outputs' folders
  requireOutputDirectory(args.report);
  NamedInputs inputs = datasetInputs(dataset);
  if (!args.truth.empty()) inputs.emplace_back("the truth file", args.truth);
  refuseInputAsOutput("-o", args.output, inputs);
  refuseInputAsOutput("--report", args.report, inputs);
  if (!args.output.empty()) requireReplaceableFile(failedPath(args.output));
  // The two outputs, which need not exist yet (fs::equivalent needs both to).
  std::error_code e1, e2;
  if (!args.output.empty() && !args.report.empty() &&
      std::filesystem::weakly_canonical(std::filesystem::absolute(args.output), e1) ==
          std::filesystem::weakly_canonical(std::filesystem::absolute(args.report), e2) &&
      !e1 && !e2)
    throw InvalidInput("--report " + args.report + ": is RESULT (" + args.output +
                       "), an output of this command: give another path (nothing was written)");

  CalibrationResult result;
  std::string refused;  // an implausible calibration: exit 5, its result beside RESULT
  try {
    result = calibrate(dataset, options);
  } catch (const ImplausibleCalibration& e) {
    result = e.result();
    refused = e.what();
  }
  reporter.done();
  result.dataset = args.manifest;
  // The report first and RESULT last: a RESULT on disk means that every output was written.
  if (!args.report.empty()) {
    ReportOptions report_options;
    report_options.dataset_hint = kReportDatasetHint;
    writeCalibrationReport(result, &dataset, args.report, report_options);
  }
  if (!refused.empty()) {
    std::string where;
    if (!args.output.empty()) {
      const std::filesystem::path failed = failedPath(args.output);
      writeResult(result, failed);
      where = " (" + args.output + " not written; the refused result, marked failed, is in " + failed.string() + ")";
    }
    std::cerr << "spherecal: error: " << oneLine(refused) << where << '\n';
    return kExitImplausible;
  }
  if (!args.output.empty()) {
    writeResult(result, args.output);
    // A refused result of an earlier run for this RESULT is out of date now.
    std::error_code ec;
    std::filesystem::remove(failedPath(args.output), ec);
  }

  printSummary(std::cout, result);
  if (truth) printTruthComparison(std::cout, result, *truth);
  if (!args.output.empty()) std::cout << "result written to " << args.output << '\n';
  if (!args.report.empty()) std::cout << "report written to " << args.report << '\n';
  return 0;
}

const CommandRegistrar kCalibrateCommand{
    "calibrate",
    "Solve the scanner-to-robot transform from a dataset (the main job).", 10,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<CalibrateArgs>();
      app.footer(
          "Methods: best (default; robust circle + covariance-weighted robust rigid solve with\n"
          "joint sphere centre), paper (Tukey circle + reweighted affine LS, Liu 2021),\n"
          "paper-baseline (least-squares circle + affine LS). Lengths in mm.\n"
          "Models (method best): rigid, rigid+radius (effective sphere radius), rigid+scale\n"
          "(scanner x/z scale), affine (the paper's eq. 9-13); each one's honest leave-one-out\n"
          "goes in the result's `models:`, and the lowest wins unless --model fixes one (a\n"
          "model with more unknowns must beat the simpler by a margin; docs/formats.md).\n"
          "A centres-only manifest (poses CSV with cx,cy,cz and no scans, docs/formats.md\n"
          "\"Measured centres\") skips the circle fits; rigid+radius needs sections and is refused.\n"
          "The result is written atomically: an interrupted run leaves no partial file.\n"
          "--report writes the HTML report of `spherecal report` (with the profiles) as well.\n"
          "Example: spherecal calibrate samples/paper-eye-to-hand/dataset.yaml -o cell.result.yaml\n"
          "           --report cell.html");
      app.add_option("manifest", args->manifest, "dataset manifest (YAML, formats.md)")
          ->required();
      app.add_option("-o,--output", args->output,
                     "result YAML to write (omitted: print the summary only)")
          ->check(nonEmptyPath());
      app.add_option("-m,--method", args->method, "best | paper | paper-baseline")
          ->capture_default_str()
          ->check(CLI::IsMember({"best", "paper", "paper-baseline"}));
      app.add_option("--model", args->model,
                     "method best: rigid | rigid+radius | rigid+scale | affine (default: chosen by "
                     "leave-one-out)");
      app.add_option("--truth", args->truth,
                     "truth.yaml of a simulated dataset: also print the error versus truth");
      app.add_option("--report", args->report,
                     "also write the HTML calibration report (see spherecal report --help)");
      app.add_option("--robot-sigma", args->robot_sigma,
                     "method best: robot position noise, mm (one standard deviation per axis), added "
                     "to every centre's covariance; default: estimated from the dataset's residuals");
      app.add_option("--max-robot-sigma", args->max_robot_sigma,
                     "largest plausible robot position error, mm per axis (default 1): residuals that "
                     "need more are refused as an implausible calibration (exit 5)");
      app.add_flag("--estimate-robot-rotation", args->robot_rotation,
                   "method best: also estimate the robot's orientation noise (deg) where the poses "
                   "separate it from position noise; off by default (bench/README.md, \"Orientation noise\")");
      app.add_option("--gate", args->outlier_gate,
                     "method best: reject a sample whose whitened residual exceeds this times the "
                     "robust scale (default 4.03, the 99.9 % chi-square quantile for 3 dof)");
      addLeaveOneOutFlags(app, args->no_loo, args->fast_loo);
      app.add_flag("-q,--quiet", args->quiet, "no progress on stderr");
      app.add_flag("-v,--verbose", args->verbose,
                   "one progress line per profile (default: one updating line on a terminal, "
                   "none otherwise)");
      return [args] { return runCalibrate(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
