// SPDX-License-Identifier: BSD-3-Clause
// `spherecal check MANIFEST [--cell CELL.yaml]`: judge a pose set before (or after) scanning.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/planning/check.h"
#include "summary.h"

namespace spherecal::cli {
namespace {

struct CheckArgs {
  std::string manifest, cell, calibration;
  CheckOptions options;
  bool quiet = false;
};

std::string f3(const Eigen::Vector3d& v, const char* fmt = "%.3g") {
  return formatNumber(v.x(), fmt) + " " + formatNumber(v.y(), fmt) + " " + formatNumber(v.z(), fmt);
}

/// The verdict and findings on stdout; the exit code (0 good, 4 weak, 2 degenerate with the
/// first finding on stderr).
int verdictExit(CheckVerdict v, const std::vector<CheckFinding>& findings, const std::string& manifest,
                const char* label) {
  const char* verdict = v == CheckVerdict::Good   ? "good"
                        : v == CheckVerdict::Weak ? "usable but weak"
                                                  : "degenerate: calibrate would refuse it";
  std::cout << label << verdict << '\n';
  for (const CheckFinding& f : findings)
    std::cout << "  " << (f.severity == CheckVerdict::Degenerate ? "refused" : "weak") << ": " << f.message << '\n';
  if (v == CheckVerdict::Degenerate) {
    std::cerr << "spherecal: error: " << printable(manifest) << ": " << findings.front().message << '\n';
    return 2;
  }
  return v == CheckVerdict::Weak ? 4 : 0;
}

/// `check MANIFEST` with no cell: what the poses alone determine.
int runPosesAlone(const CheckArgs& args) {
  if (!args.calibration.empty()) throw UsageError("--calibration needs --cell (it replaces the cell's nominal)");
  const Dataset dataset = loadDataset(args.manifest);
  const PoseOnlyCheck c = checkPosesAlone(dataset, args.options);
  const std::string frame =
      dataset.setup == Setup::EyeToHand ? poseToolName(dataset.pose_tool) : poseFrameName(dataset.pose_frame);
  std::cout << "pose set " << printable(args.manifest) << " (" << toString(dataset.setup) << ", " << c.poses
            << " calibrate poses, sphere centre " << (c.estimate_center ? "estimated" : "given")
            << "), poses alone (no cell):\n";
  std::cout << "  rotation spread (RMS) about the axes perpendicular to each principal axis of the " << frame
            << " frame: " << f3(c.rotation_spread_deg) << " deg\n";
  for (int k = 0; k < 3; ++k)
    std::cout << "    axis " << k + 1 << ": [" << f3(c.rotation_axes.col(k), "%.3f") << "]\n";
  if (!dataset.pose_tool.empty() || !dataset.pose_frame.empty())
    std::cout << "  poses: the " << poseToolName(dataset.pose_tool) << " in the " << poseFrameName(dataset.pose_frame)
              << " (the manifest's poses.tool / poses.frame)\n";
  std::cout << "  " << (dataset.pose_tool.empty() ? std::string("flange") : poseToolName(dataset.pose_tool))
            << " position spread (principal standard deviations): " << f3(c.position_spread_mm) << " mm\n";
  if (dataset.centres_only || dataset.sensor == SensorKind::Cloud)
    std::cout << "  a cell file (--cell, docs/planning.md) models a line scanner: its field of view, section band and "
                 "predicted accuracy are a line scanner's, not those of this dataset's "
              << (dataset.centres_only ? "measured centres" : "3D clouds") << "\n";
  else
    std::cout << "  a cell file (--cell, docs/planning.md) would add: the sphere in the field of view at each pose, "
                 "the section radii against the band, receiver visibility, and the predicted accuracy in mm\n";
  return verdictExit(c.verdict, c.findings, args.manifest, "verdict (poses alone): ");
}

int runCheck(const CheckArgs& args) {
  if (args.cell.empty()) return runPosesAlone(args);
  CellDescription cell = loadCell(args.cell);
  Dataset dataset = loadDataset(args.manifest);
  // The cell's sphere sets the sections and the view: a certified radius that is not the cell's
  // means one of the two files is another cell's (every pose read out of view, radii "0-0 mm").
  if (!dataset.sphere_radius_estimate &&
      std::abs(dataset.sphere_radius - cell.sphere_radius) > 1e-3 * cell.sphere_radius)
    throw InvalidInput(args.manifest + ": sphere radius " + formatSignificant(dataset.sphere_radius, 6) + " mm, but " +
                       args.cell + "'s is " + formatSignificant(cell.sphere_radius, 6) +
                       " mm: give the dataset and the cell of the same sphere");
  // The cell's geometry is the flange in the base: poses of a TCP in a user frame are converted
  // with the cell's tool and user_frame when they name the manifest's (as plan writes them).
  if (!dataset.pose_tool.empty() || !dataset.pose_frame.empty()) {
    if (dataset.pose_tool != cell.tool_name || dataset.pose_frame != cell.frame_name)
      throw InvalidInput(args.manifest + ": the poses are the " + poseToolName(dataset.pose_tool) + " in the " +
                         poseFrameName(dataset.pose_frame) + " (poses.tool / poses.frame), but " + args.cell +
                         " names " + (cell.tool_name.empty() ? std::string("no tool") : "tool " + cell.tool_name) +
                         " and " + (cell.frame_name.empty() ? std::string("no user_frame") : "user_frame " + cell.frame_name) +
                         ": give the cell the same tool and user_frame (with their values) to check these poses");
    for (DatasetSample& s : dataset.samples) s.T_BE = cell.T_frame * s.T_BE * cell.T_tool.inverse();
    dataset.pose_tool.clear();
    dataset.pose_frame.clear();
  }
  if (!args.calibration.empty()) {
    // A previous calibration is a better nominal than the cell's.
    const CalibrationResult previous = readResult(args.calibration);
    if (previous.status == "failed")  // formats.md: do not use a refused calibration's transform
      throw InvalidInput(args.calibration + ": the calibration was refused (status: failed); give an accepted one, "
                         "or none to use the cell's nominal");
    if (previous.setup != cell.setup)
      throw InvalidInput(args.calibration + ": setup " + toString(previous.setup) + " differs from the cell's " +
                         toString(cell.setup));
    cell.T_nominal = previous.transform.rigidPart();
    cell.sphere_center = previous.sphere_center;
    // A calibration relative to a TCP / user frame becomes the flange's / base's with the
    // cell's values of the same tool and frame.
    if (!previous.pose_tool.empty() || !previous.pose_frame.empty()) {
      if (previous.pose_tool != cell.tool_name || previous.pose_frame != cell.frame_name)
        throw InvalidInput(args.calibration + ": the calibration is relative to the " + poseToolName(previous.pose_tool) +
                           " in the " + poseFrameName(previous.pose_frame) + " (pose_tool / pose_frame), but " +
                           args.cell + " names " +
                           (cell.tool_name.empty() ? std::string("no tool") : "tool " + cell.tool_name) + " and " +
                           (cell.frame_name.empty() ? std::string("no user_frame") : "user_frame " + cell.frame_name));
      if (cell.setup == Setup::EyeToHand) {
        cell.T_nominal = cell.T_frame * cell.T_nominal;
        cell.sphere_center = cell.T_tool * cell.sphere_center;
      } else {
        cell.T_nominal = cell.T_tool * cell.T_nominal;
        cell.sphere_center = cell.T_frame * cell.sphere_center;
      }
    }
  }
  const PoseSetCheck c = checkPoseSet(cell, dataset, args.options);
  const double R = dataset.sphere_radius;
  std::cout << "pose set " << printable(args.manifest) << " (" << toString(dataset.setup) << ", "
            << c.poses.size() << " calibrate poses, sphere centre "
            << (c.estimate_center ? "estimated" : "given") << "), cell " << printable(args.cell)
            << (args.calibration.empty() ? std::string() : ", nominal transform from " + printable(args.calibration)) << ":\n";
  if (!cell.tool_name.empty() || !cell.frame_name.empty())
    std::cout << "  poses: converted to the flange in the base with the cell's "
              << (cell.tool_name.empty() ? std::string("") : "tool " + cell.tool_name)
              << (cell.tool_name.empty() || cell.frame_name.empty() ? "" : " and ")
              << (cell.frame_name.empty() ? std::string("") : "user_frame " + cell.frame_name) << '\n';
  // In view: the sphere's section inside the field of view; a pose in the receiver's shadow is
  // in view (its margin >= 0) but not usable, and the visibility line counts it.
  std::size_t in_view = 0;
  for (const PoseGeometry& q : c.poses) in_view += q.plane_hits && q.view_margin >= 0 ? 1 : 0;
  std::cout << "  in view: " << in_view << " of " << c.poses.size() << " poses";
  if (static_cast<std::size_t>(c.usable) != in_view) std::cout << " (" << c.usable << " usable)";
  std::cout << '\n';
  if (c.visibility_checked)
    std::cout << "  receiver visibility: " << c.shadowed << " of " << c.poses.size()
              << " poses in the receiver's shadow (less than " << formatNumber(100 * cell.scanner.min_visible, "%.3g")
              << " % of the lit arc seen)\n";
  else
    std::cout << "  receiver visibility: not checked (the cell gives no scanner.receiver; min_visible is not applied)\n";
  std::cout << "  section radii: " << formatNumber(c.section_min, "%.3g") << "-" << formatNumber(c.section_max, "%.3g") << " mm, "
            << c.band_quarters << " of 4 quarters of the band " << formatNumber(cell.band_min * R, "%.3g") << "-"
            << formatNumber(cell.band_max * R, "%.3g") << " mm\n";
  const AccuracyPrediction& p = c.prediction;
  if (p.valid) {
    const char* parent = dataset.setup == Setup::EyeToHand ? "base" : "flange";
    std::cout << "  condition number: " << formatNumber(p.condition_number, "%.3g") << '\n'
              << "  predicted sigma, rotation about the scanner's x y z: " << f3(p.sigma_rotation_scanner_deg)
              << " deg\n"
              << "  predicted sigma, translation along the " << parent << "'s x y z: "
              << f3(p.sigma_translation_mm) << " mm\n";
    if (c.estimate_center)
      std::cout << "  predicted sigma, sphere centre x y z: " << f3(p.sigma_sphere_center_mm) << " mm\n";
    std::cout << "  predicted error at the working volume (RMS over the field of view): "
              << formatNumber(p.working_volume_rms_mm, "%.3g") << " mm\n";
  }
  if (!args.quiet)
    for (std::size_t i = 0; i < c.poses.size(); ++i) {
      const PoseGeometry& q = c.poses[i];
      std::cout << "    " << printable(c.scans[i]) << ": section " << formatNumber(q.section_radius, "%.3g") << " mm, centre "
                << f3(q.center_scanner, "%.2f") << " mm, "
                << (q.in_view ? "in view" : q.plane_hits && q.view_margin >= 0 ? "in view, too little seen" : "OUT OF VIEW")
                << ", margin " << formatNumber(q.view_margin, "%.3g") << " mm, incidence " << formatNumber(q.incidence_deg, "%.0f") << " deg"
                << (c.visibility_checked ? ", " + formatNumber(100 * q.visible_fraction, "%.0f") + " % seen" +
                                               (q.shadowed ? " (SHADOW)" : "")
                                         : std::string())
                << '\n';
    }
  return verdictExit(c.verdict, c.findings, args.manifest, "verdict: ");
}

const CommandRegistrar kCheckCommand{
    "check", "Judge a pose set before scanning: observability, coverage, predicted accuracy.", 45,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<CheckArgs>();
      app.footer(
          "Reads the manifest's calibrate poses (the scans need not exist) and predicts the\n"
          "calibration with the cell's nominal transform, field of view and noise figures\n"
          "(docs/planning.md). Reports the sphere in view at each pose, the section radii\n"
          "against the band, the condition number, the predicted standard deviations of the\n"
          "transform and the predicted error at the working volume, and names each weakly\n"
          "determined direction with the poses that would fix it.\n"
          "Exit codes: 0 good; 4 usable but weak (the reasons are printed); 2 invalid input or\n"
          "degenerate (calibrate would refuse it, same words on stderr); 1 internal failure.\n"
          "Without --cell: what the poses alone determine (rotation spread per axis, flange\n"
          "position spread, repeated poses, the degenerate patterns calibrate refuses).\n"
          "Poses of a TCP in a user frame (manifest poses.tool / poses.frame) are named so; with\n"
          "--cell, the cell's tool and user_frame must name them and convert them to the flange.\n"
          "Example: spherecal check cell/dataset.yaml --cell cell.yaml --max-error 0.05\n"
          "         spherecal check cell/dataset.yaml\n"
          "         spherecal check week2/dataset.yaml --cell cell.yaml --calibration week1.result.yaml");
      app.add_option("manifest", args->manifest, "dataset manifest (poses only are read)")->required();
      app.add_option("--cell", args->cell,
                     "cell file (docs/planning.md): nominal transform, field of view, noise; without it, "
                     "only what the poses alone determine (rotation spread, repeats, degenerate patterns)");
      app.add_option("--calibration", args->calibration,
                     "a previous result YAML: its transform and sphere centre replace the cell's nominal ones");
      app.add_option("--max-error", args->options.max_error_mm,
                     "weak above this predicted working-volume RMS error, mm")
          ->capture_default_str()
          ->check(numberAbove(0, false));
      app.add_option("--max-axis-ratio", args->options.max_axis_ratio,
                     "weak when one axis's sigma exceeds this times the median of the three")
          ->capture_default_str()
          ->check(CLI::Range(1.0, 1e6));
      app.add_flag("-q,--quiet", args->quiet, "no per-pose lines");
      return [args] { return runCheck(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
