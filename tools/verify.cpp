// SPDX-License-Identifier: BSD-3-Clause
// `spherecal verify CALIBRATION MANIFEST [-o REPORT.yaml]`
#include <iostream>
#include <memory>

#include "command.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "summary.h"

namespace spherecal::cli {
namespace {

struct VerifyArgs {
  std::string calibration, manifest, output;
  bool quiet = false, verbose = false;
};

int runVerify(const VerifyArgs& args) {
  const CalibrationResult calibration = readResult(args.calibration);
  requireUsableCalibration(calibration, args.calibration);
  const Dataset dataset = loadDataset(args.manifest);
  requireSameFrames(calibration, dataset, args.calibration, args.manifest);
  NamedInputs inputs = datasetInputs(dataset);
  inputs.emplace_back("the calibration", args.calibration);
  refuseInputAsOutput("-o", args.output, inputs);
  CalibrationOptions options;
  options.jobs = 0;  // the scans on every core, as calibrate
  StepReporter reporter(args.quiet, args.verbose);
  options.progress = [&](std::size_t i, std::size_t n, const std::string& scan) {
    reporter.step(i + 1, n, "fit " + scan);
  };
  CalibrationResult result = verifyCalibration(calibration, dataset, options);
  reporter.done();
  result.dataset = args.manifest;
  if (!args.output.empty()) writeResult(result, args.output);
  std::cout << "calibration " << args.calibration << " on " << args.manifest;
  if (!calibration.pose_tool.empty() || !calibration.pose_frame.empty())
    std::cout << " (scanner -> " << transformParentName(calibration) << ", sphere centre in "
              << sphereCenterFrameName(calibration) << ")";
  std::cout << ":\n";
  const ResidualStats& s = *result.verify;
  if (s.count == 0)
    std::cout << "  0 samples evaluated: none gave a centre (no rms, mean or max)\n";
  else
    std::cout << "  " << s.count << " samples evaluated, rms " << s.rms << "  mean " << s.mean << "  max " << s.max
              << " mm\n";
  for (const SampleResult& r : result.samples)
    if (!r.reason.empty()) std::cout << "  " << r.scan << " not evaluated: " << r.reason << '\n';
  return 0;
}

const CommandRegistrar kVerifyCommand{
    "verify", "Residuals of an existing calibration on another dataset (all its samples).", 30,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<VerifyArgs>();
      app.footer(
          "Every sample of MANIFEST (whatever its role) is fitted and its residual e_i\n"
          "(formats.md) computed with the given calibration. The sphere centre is the\n"
          "manifest's sphere.center when given, else the calibration's. Lengths in mm.\n"
          "A calibration relative to a TCP / user frame (pose_tool / pose_frame) needs a manifest\n"
          "whose poses are in the same (poses.tool / poses.frame).\n"
          "Example: spherecal verify cell.result.yaml week2/dataset.yaml");
      app.add_option("calibration", args->calibration, "calibration result YAML")
          ->required();
      app.add_option("manifest", args->manifest, "dataset manifest")->required();
      app.add_option("-o,--output", args->output, "write the per-sample residuals as a result YAML")->check(nonEmptyPath());
      app.add_flag("-q,--quiet", args->quiet, "no progress on stderr");
      app.add_flag("-v,--verbose", args->verbose,
                   "one progress line per profile (default: one updating line on a terminal, "
                   "none otherwise)");
      return [args] { return runVerify(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
