// SPDX-License-Identifier: BSD-3-Clause
// `spherecal plan CELL.yaml -o DIR`: design a feasible pose set with the lowest predicted error.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/planning/plan.h"

namespace spherecal::cli {
namespace {

struct PlanArgs {
  std::string cell, output;
  std::uint64_t seed = 1;
  int poses = 0;
  bool force = false;
  PlanOptions options;
};

int runPlan(const PlanArgs& args) {
  CellDescription cell = loadCell(args.cell);
  if (args.poses > 0) {
    cell.poses = args.poses;
    validateCell(cell, "--poses");
  }
  const PosePlan plan = planPoses(cell, args.seed, args.options);
  // The library refuses a non-empty folder in its own words; the CLI names its option.
  std::error_code ec;
  if (!args.force && std::filesystem::is_directory(args.output, ec) && !std::filesystem::is_empty(args.output, ec))
    throw InvalidInput(args.output + ": folder not empty (use --force to replace it)");
  writePlan(cell, plan, args.output, args.force);
  const AccuracyPrediction& p = plan.prediction;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "planned %zu poses (%s, seed %llu; %d feasible of %d candidates drawn) into %s\n"
                "  predicted error at the working volume: %.3g mm RMS; condition number %.3g\n"
                "  predicted sigma rotation (scanner x y z): %.3g %.3g %.3g deg; translation: %.3g %.3g %.3g mm\n",
                plan.poses.size(), toString(cell.setup).c_str(), static_cast<unsigned long long>(args.seed),
                plan.candidates_feasible, plan.candidates_drawn, printable(args.output).c_str(),
                p.working_volume_rms_mm, p.condition_number, p.sigma_rotation_scanner_deg.x(),
                p.sigma_rotation_scanner_deg.y(), p.sigma_rotation_scanner_deg.z(), p.sigma_translation_mm.x(),
                p.sigma_translation_mm.y(), p.sigma_translation_mm.z());
  std::cout << buf;
  if (!plan.random_rms_mm.empty()) {
    const double med = sortedQuantile(plan.random_rms_mm, 0.5);
    std::snprintf(buf, sizeof buf,
                  "  random feasible sets of %zu poses (%zu drawn under the same rules): predicted %.3g mm median, "
                  "10-90 %% %.3g-%.3g mm; the plan's is %.2fx the median\n",
                  plan.poses.size(), plan.random_rms_mm.size(), med, sortedQuantile(plan.random_rms_mm, 0.1),
                  sortedQuantile(plan.random_rms_mm, 0.9), p.working_volume_rms_mm / med);
    std::cout << buf;
  }
  if (cell.program != "none" && (!cell.tool_name.empty() || !cell.frame_name.empty())) {
    std::cout << "  program: the moves are the " << (cell.tool_name.empty() ? "flange" : "TCP of " + cell.tool_name)
              << " in " << (cell.frame_name.empty() ? "the base" : cell.frame_name)
              << " (the cell's tool / user_frame; poses.csv and dataset.yaml stay flange in base)\n";
  }
  if (cell.scanner.receiver) {
    const Eigen::Vector3d& q = *cell.scanner.receiver;
    std::snprintf(buf, sizeof buf,
                  "  receiver visibility: checked (receiver at %.4g %.4g %.4g mm in the scanner frame; every planned "
                  "pose's lit arc at least %.0f %% seen)\n",
                  q.x(), q.y(), q.z(), 100 * cell.scanner.min_visible);
    std::cout << buf;
  } else {
    std::cout << "  receiver visibility: not checked (the cell gives no scanner.receiver; min_visible is not applied): poses in the "
                 "triangulation shadow are possible\n";
  }
  return 0;
}

const CommandRegistrar kPlanCommand{
    "plan", "Design the calibration poses from a cell description (before the robot moves).", 44,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<PlanArgs>();
      app.footer(
          "Draws feasible poses (sphere in the field of view with the nominal transform's margin,\n"
          "section radius in the band, incidence, tilt and reach within limits) and selects the\n"
          "set with the lowest predicted working-volume error (docs/planning.md). Writes into DIR\n"
          "(whole, via a temporary folder): poses.csv in the cell's convention, dataset.yaml ready\n"
          "for `calibrate` once scans/NNN.pcd exist, the robot program (plan.ls, Plan.mod or\n"
          "plan.src + plan_poses.dat) and prediction.yaml. Deterministic for a seed.\n"
          "With the cell's `tool` / `user_frame` the program's moves are the TCP of that tool in\n"
          "that frame (its comments say so; import reads them back to the flange poses).\n"
          "Example: spherecal plan cell.yaml -o plan-1 --seed 1 --poses 20");
      app.add_option("cell", args->cell, "cell file (docs/planning.md)")->required();
      app.add_option("-o,--output", args->output, "output folder (must not exist or be empty)")->required()->check(nonEmptyPath());
      app.add_option("--seed", args->seed, "random seed of the candidate draw")
          ->capture_default_str()
          ->transform(seedValue());
      app.add_option("--poses", args->poses, "number of poses (default: the cell's `poses`)")
          ->check(CLI::Range(4, 999));
      app.add_option("--candidates", args->options.candidates, "feasible candidates drawn")
          ->capture_default_str()
          ->check(CLI::Range(10, 100000));
      app.add_flag("--force", args->force, "replace a non-empty output folder");
      return [args] { return runPlan(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
