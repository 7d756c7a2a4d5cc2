// SPDX-License-Identifier: BSD-3-Clause
// `spherecal apply CALIBRATION MANIFEST -o cloud.pcd [--role all|calibrate|verify]`
#include <iostream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "command.h"
#include "spherecal/calibration/apply.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "summary.h"

namespace spherecal::cli {
namespace {

struct ApplyArgs {
  std::string calibration, manifest, output, role = "all";
  bool quiet = false, verbose = false;
};

int runApply(const ApplyArgs& args) {
  const CalibrationResult calibration = readResult(args.calibration);
  requireUsableCalibration(calibration, args.calibration);
  const Dataset dataset = loadDataset(args.manifest);
  requireSameFrames(calibration, dataset, args.calibration, args.manifest);
  NamedInputs inputs = datasetInputs(dataset);
  inputs.emplace_back("the calibration", args.calibration);
  refuseInputAsOutput("-o", args.output, inputs);
  ApplyOptions options;
  if (args.role != "all") options.role = parseRole(args.role, "--role");
  StepReporter reporter(args.quiet, args.verbose);
  options.progress = [&](std::size_t i, std::size_t n, const std::string& scan) {
    reporter.step(i + 1, n, "apply " + scan);
  };
  const pcl::PointCloud<PointXYZIS> cloud = applyCalibration(calibration, dataset, options);
  reporter.done();
  writeAppliedCloud(cloud, args.output);
  std::set<std::uint32_t> samples;
  for (const PointXYZIS& p : cloud.points) samples.insert(p.sample);
  std::cout << cloud.size() << " points from " << samples.size()
            << (dataset.centres_only                 ? " measured centres (one point each), "
                : dataset.sensor == SensorKind::Cloud ? " clouds, "
                                                      : " profiles, ")
            << (dataset.pose_tool.empty() && dataset.pose_frame.empty()
                    ? applyTargetFrame(dataset.setup)
                    : dataset.setup == Setup::EyeToHand ? poseToolName(dataset.pose_tool)
                                                        : poseFrameName(dataset.pose_frame))
            << " frame, mm, written to " << args.output << '\n';
  // A selected scan that gave no point is named (a scan of NaN points only: the sphere not
  // seen), never dropped without a word.
  std::vector<std::string> empty;
  for (std::size_t i = 0; i < dataset.samples.size(); ++i)
    if ((!options.role || dataset.samples[i].role == *options.role) && !samples.count(static_cast<std::uint32_t>(i)))
      empty.push_back(dataset.samples[i].scan);
  if (!empty.empty()) {
    std::cout << empty.size() << (empty.size() == 1 ? " scan" : " scans") << " without a finite point, so nothing of "
              << (empty.size() == 1 ? "it" : "them") << " in the cloud:";
    for (const std::string& scan : empty) std::cout << ' ' << scan;
    std::cout << '\n';
  }
  return 0;
}

const CommandRegistrar kApplyCommand{
    "apply", "Bring a dataset's profiles into the flange (TCP) or base (user) frame with a calibration.", 40,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<ApplyArgs>();
      app.footer(
          "Every profile of MANIFEST is mapped with its robot pose and the calibration into one\n"
          "cloud: the flange (workpiece) frame for eye-to-hand, p_E = T_BE^-1 T_BC p, the base\n"
          "frame for eye-in-hand, p_B = T_BE T_EC p. Coordinates in mm whatever the dataset's\n"
          "units. Fields: x y z intensity (0 when the scans have none) sample (0-based row of the\n"
          "profile in the poses CSV). Only finite points. Binary PCD, written atomically.\n"
          "Poses of a TCP in a user frame (the manifest's poses.tool / poses.frame): the cloud is\n"
          "in that TCP's frame (eye-to-hand) or that user frame (eye-in-hand), and the calibration\n"
          "must be relative to the same tool and frame (its pose_tool / pose_frame).\n"
          "A centres-only dataset (docs/formats.md, \"Measured centres\") has no profiles: each\n"
          "measured centre becomes one point, so the cloud is the centres in the target frame.\n"
          "Exit codes: 0 ok, 2 usage error or invalid input, 1 internal failure.\n"
          "Example: spherecal apply cell.result.yaml session/dataset.yaml -o session.pcd");
      app.add_option("calibration", args->calibration, "calibration result YAML")->required();
      app.add_option("manifest", args->manifest, "dataset manifest (YAML, formats.md)")->required();
      app.add_option("-o,--output", args->output, "PCD file to write")->required()->check(nonEmptyPath());
      app.add_option("--role", args->role, "which samples: all | calibrate | verify")
          ->capture_default_str()
          ->check(CLI::IsMember({"all", "calibrate", "verify"}));
      app.add_flag("-q,--quiet", args->quiet, "no progress on stderr");
      app.add_flag("-v,--verbose", args->verbose,
                   "one progress line per profile (default: one updating line on a terminal, "
                   "none otherwise)");
      return [args] { return runApply(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
