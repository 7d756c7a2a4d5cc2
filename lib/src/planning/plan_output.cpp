// SPDX-License-Identifier: BSD-3-Clause
// `spherecal plan`'s output folder: the dataset, the robot program of the cell and the
// prediction (docs/planning.md).
#include "spherecal/planning/plan.h"

#include <stdlib.h>

#include <cstdio>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "spherecal/cell_io/robot_program.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

std::vector<cell_io::RobotTarget> targetsOf(const AlignedVector<Eigen::Isometry3d>& poses, const std::string& prefix,
                                           PoseConvention convention) {
  std::vector<cell_io::RobotTarget> t;
  for (std::size_t i = 0; i < poses.size(); ++i)
    t.push_back(cell_io::RobotTarget::fromPose(prefix + std::to_string(i + 1), poses[i], convention));
  return t;
}

std::string predictionYaml(const CellDescription& cell, const PosePlan& plan) {
  const AccuracyPrediction& p = plan.prediction;
  YamlWriter y(0, 3);
  y.comment("Predicted accuracy of this pose set (docs/planning.md): the solver's spread (1 sigma)");
  y.comment("from the error model, with the cell's noise figures. Not a measurement.");
  y.integer("spherecal_prediction", 1);
  y.text("setup", toString(cell.setup));
  y.text("units", "mm");
  y.value("seed", std::to_string(plan.seed));
  y.integer("poses", static_cast<long long>(plan.poses.size()));
  y.flag("estimate_center", cell.estimate_center);
  y.number("working_volume_rms_mm", p.working_volume_rms_mm);
  y.number("condition_number", p.condition_number);
  y.value("sigma_rotation_deg", yamlNumbers(p.sigma_rotation_deg),
          std::string("about the ") + (cell.setup == Setup::EyeToHand ? "base" : "flange") + " axes");
  y.value("sigma_rotation_scanner_deg", yamlNumbers(p.sigma_rotation_scanner_deg), "about the scanner axes");
  y.value("sigma_translation_mm", yamlNumbers(p.sigma_translation_mm));
  y.value("sigma_sphere_center_mm", yamlNumbers(p.sigma_sphere_center_mm));
  y.value("candidates",
          YamlFlowMap().integer("drawn", plan.candidates_drawn).integer("feasible", plan.candidates_feasible).str());
  if (!plan.random_rms_mm.empty()) {
    const YamlFlowMap rms = YamlFlowMap()
                                .number("p10", sortedQuantile(plan.random_rms_mm, 0.1))
                                .number("median", sortedQuantile(plan.random_rms_mm, 0.5))
                                .number("p90", sortedQuantile(plan.random_rms_mm, 0.9));
    y.value("random_sets",
            YamlFlowMap().integer("count", static_cast<long long>(plan.random_rms_mm.size()))
                .value("working_volume_rms_mm", rms.str())
                .str(),
            "random feasible sets of as many poses, same candidates");
  }
  if (cell.scanner.receiver)
    y.value("receiver", yamlNumbers(*cell.scanner.receiver),
            "scanner frame; every arc seen >= " + yamlNumber(cell.scanner.min_visible));
  else
    y.value("receiver", "none", "visibility not checked (the cell gives no scanner.receiver; min_visible is not applied)");
  y.begin("samples");
  for (std::size_t i = 0; i < plan.poses.size(); ++i) {
    const PoseGeometry& g = plan.poses[i];
    char name[32];
    std::snprintf(name, sizeof name, "scans/%03zu.pcd", i);
    YamlFlowMap m;
    m.text("scan", name).number("section_radius", g.section_radius).value("center_scanner", yamlNumbers(g.center_scanner));
    m.number("view_margin_mm", g.view_margin).number("incidence_deg", g.incidence_deg);
    m.number("visible_fraction", g.visible_fraction).integer("arc_points", g.arc_points);
    y.item(m.value("tilt_deg", yamlNumbers({g.tilt_deg[0], g.tilt_deg[1], g.tilt_deg[2]})).str());
  }
  y.end();
  return y.str();
}

}  // namespace

std::vector<cell_io::RobotTarget> programTargets(const CellDescription& cell,
                                                const AlignedVector<Eigen::Isometry3d>& poses,
                                                const std::string& prefix, PoseConvention convention) {
  // The moves are the TCP of the cell's tool in its user frame: T_frame^-1 T_BE T_tool.
  AlignedVector<Eigen::Isometry3d> moved;
  for (const Eigen::Isometry3d& T_BE : poses) moved.push_back(cell.T_frame.inverse() * T_BE * cell.T_tool);
  std::vector<cell_io::RobotTarget> t = targetsOf(moved, prefix, convention);
  for (cell_io::RobotTarget& x : t) {
    x.tool = cell.tool_name;
    x.frame = cell.frame_name;
  }
  return t;
}

std::string formatKukaSrc(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                          const std::string& module) {
  // The E6POS lines come from the vendor room's writer (one grammar per format).
  const std::string dat = cell_io::formatKukaDat(programTargets(cell, poses, "XP", PoseConvention::Kuka), module);
  std::istringstream in(dat);
  std::ostringstream o;
  o << "&ACCESS RVP\n&REL 1\nDEF " << module << "( )\n"
    << ";spherecal plan: move through the poses, take one profile at each (trigger the scan\n";
  if (cell.tool_name.empty() && cell.frame_name.empty()) {
    o << ";where the WAIT is). Run with $TOOL = $NULLFRAME and $BASE = $ROBROOT: the positions are\n"
      << ";the flange in the robot base, mm, deg, R = Rz(A) Ry(B) Rx(C). Set S and T for your cell.\n";
  } else {
    const std::string tool = cell.tool_name.empty() ? "$NULLFRAME" : cell.tool_name;
    const std::string base = cell.frame_name.empty() ? "$NULLFRAME" : cell.frame_name;
    o << ";where the WAIT is). The positions are the " << (cell.tool_name.empty() ? "flange" : "TCP of " + tool)
      << " in " << (cell.frame_name.empty() ? "the robot base" : base) << ",\n"
      << ";mm, deg, R = Rz(A) Ry(B) Rx(C), converted from the planned flange poses with the cell\n"
      << ";file's values of " << tool << " and " << base << ": check them against the controller's.\n"
      << ";Set S and T for your cell.\n";
  }
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("DECL ", 0) == 0) o << line << '\n';
  if (!cell.tool_name.empty() || !cell.frame_name.empty())
    o << "$TOOL = " << (cell.tool_name.empty() ? "$NULLFRAME" : cell.tool_name) << "\n$BASE = "
      << (cell.frame_name.empty() ? "$NULLFRAME" : cell.frame_name) << "\n";
  for (std::size_t i = 0; i < poses.size(); ++i)
    o << "PTP XP" << i + 1 << "\nWAIT SEC 0.5 ;scan " << i << '\n';
  o << "END\n";
  return o.str();
}

std::string formatAbbProgram(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                             const std::string& module) {
  std::string mod = cell_io::formatAbbRapid(programTargets(cell, poses, "p", PoseConvention::Quaternion), module);
  const std::string tool = cell.tool_name.empty() ? "tool0" : cell.tool_name;
  const std::string wobj = cell.frame_name.empty() ? "wobj0" : cell.frame_name;
  std::ostringstream proc;
  // The cell's tool and work object, declared here so that the module says what its targets
  // are in (import reads them back to the flange in the base).
  auto pose = [](const Eigen::Isometry3d& T) {
    const Eigen::Quaterniond q(T.linear());
    char b[256];
    std::snprintf(b, sizeof b, "[[%.3f,%.3f,%.3f],[%.9f,%.9f,%.9f,%.9f]]", T.translation().x(), T.translation().y(),
                  T.translation().z(), q.w(), q.x(), q.y(), q.z());
    return std::string(b);
  };
  if (!cell.tool_name.empty() || !cell.frame_name.empty())
    proc << "  ! The cell file's tool / work object; where the controller defines them already, check\n"
         << "  ! they agree.\n";
  if (!cell.tool_name.empty())
    proc << "  PERS tooldata " << tool << ":=[TRUE," << pose(cell.T_tool)
         << ",[1,[0,0,1],[1,0,0,0],0,0,0]];  ! set the load for your tool\n";
  if (!cell.frame_name.empty())
    proc << "  PERS wobjdata " << wobj << ":=[FALSE,TRUE,\"\"," << pose(cell.T_frame) << ",[[0,0,0],[1,0,0,0]]];\n";
  proc << "  ! spherecal plan: move through the poses, take one profile at each (at the WaitTime).\n"
       << "  ! Set the robconf of each target for your cell.\n  PROC main()\n";
  for (std::size_t i = 0; i < poses.size(); ++i)
    proc << "    MoveJ p" << i + 1 << ", v100, fine, " << tool << "\\WObj:=" << wobj << ";\n    WaitTime 0.5;\n";
  proc << "  ENDPROC\n";
  const std::size_t at = mod.rfind("ENDMODULE");
  SPHERECAL_ASSERT(at != std::string::npos);
  mod.insert(at, proc.str());
  return mod;
}

std::string formatKukaSrc(const AlignedVector<Eigen::Isometry3d>& poses, const std::string& module) {
  return formatKukaSrc(CellDescription{}, poses, module);
}

namespace {
/// The cell's TOOL_DATA[n] / BASE_DATA[n] as a $config.dat holds them, for `import --config`.
std::string formatKukaFrames(const CellDescription& cell) {
  std::ostringstream o;
  o << "&ACCESS RVP\n&REL 1\nDEFDAT  PLAN_FRAMES\n"
    << ";The cell file's tool and base of plan.src / plan_poses.dat, as R1/System/$config.dat holds\n"
    << ";them: for `spherecal import --poses plan_poses.dat --config plan_frames.dat` (the flange\n"
    << ";poses again). Not for the controller: check its own $config.dat agrees.\n";
  for (const bool is_tool : {true, false}) {
    const std::string& name = is_tool ? cell.tool_name : cell.frame_name;
    if (name.empty()) continue;
    const cell_io::RobotTarget t =
        cell_io::RobotTarget::fromPose(name, is_tool ? cell.T_tool : cell.T_frame, PoseConvention::Kuka);
    char b[320];
    std::snprintf(b, sizeof b, "%s={X %.4f,Y %.4f,Z %.4f,A %.5f,B %.5f,C %.5f}\n", name.c_str(), t.position.x(),
                  t.position.y(), t.position.z(), t.rotation[0], t.rotation[1], t.rotation[2]);
    o << (is_tool ? "DECL FRAME TOOL_DATA[16]\n" : "DECL FRAME BASE_DATA[32]\n") << b;
  }
  o << "ENDDAT\n";
  return o.str();
}
}  // namespace

std::string formatAbbProgram(const AlignedVector<Eigen::Isometry3d>& poses, const std::string& module) {
  return formatAbbProgram(CellDescription{}, poses, module);
}

namespace {

/// The plan's dataset: the cell's sphere and convention, scans/NNN.pcd at each pose.
Dataset planDataset(const CellDescription& cell, const PosePlan& plan) {
  Dataset ds;
  ds.setup = cell.setup;
  ds.units = "mm";
  ds.unit_scale = 1;
  ds.sphere_radius = cell.sphere_radius;
  if (!cell.estimate_center) ds.sphere_center = cell.sphere_center;
  ds.center_side = Side::Plus;
  ds.convention = cell.convention;
  // The band the poses were planned for, so that calibrate (and method paper) use it.
  ds.section_band_low = cell.band_min;
  ds.section_band_high = cell.band_max;
  ds.section_band_given = true;
  for (std::size_t i = 0; i < plan.poses.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "scans/%03zu.pcd", i);
    DatasetSample s;
    s.scan = name;
    s.T_BE = plan.poses[i].T_BE;
    s.side = plan.poses[i].center_scanner.y() >= 0 ? Side::Plus : Side::Minus;
    ds.samples.push_back(s);
  }
  return ds;
}

/// The robot program of the cell's `program` (nothing for none) into `dir`.
void writePlanProgram(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses, const fs::path& dir) {
  if (cell.program == "fanuc-ls")
    writeFileAtomic(dir / "plan.ls",
                    cell_io::formatFanucLs(programTargets(cell, poses, "P", PoseConvention::Fanuc), "PLAN"));
  else if (cell.program == "abb-rapid")
    writeFileAtomic(dir / "Plan.mod", formatAbbProgram(cell, poses, "SpherecalPlan"));
  else if (cell.program == "kuka-krl") {
    writeFileAtomic(dir / "plan.src", formatKukaSrc(cell, poses, "plan"));
    writeFileAtomic(dir / "plan_poses.dat",
                    cell_io::formatKukaDat(programTargets(cell, poses, "XP", PoseConvention::Kuka), "plan_poses"));
    if (!cell.tool_name.empty() || !cell.frame_name.empty())
      writeFileAtomic(dir / "plan_frames.dat", formatKukaFrames(cell));
  }
}

}  // namespace

void writePlan(const CellDescription& cell, const PosePlan& plan, const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InvalidInput(dir.string() + ": exists and is not a folder");
    if (!fs::is_empty(dir, ec) && !force)
      throw InvalidInput(dir.string() + ": folder not empty (writePlan replaces it only when forced)");
  }
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : plan.poses) poses.push_back(g.T_BE);
  const fs::path tmp = makeTemporaryFolderBeside(dir, "plan");
  try {
    const Dataset ds = planDataset(cell, plan);
    writeDatasetFiles(ds, tmp / "dataset.yaml", "poses.csv");
    (void)loadDataset(tmp / "dataset.yaml");  // what we wrote must read back
    writePlanProgram(cell, poses, tmp);
    writeFileAtomic(tmp / "prediction.yaml", predictionYaml(cell, plan));
    fs::create_directory(tmp / "scans");
    if (fs::exists(dir, ec)) {
      const fs::path old = tmp.string() + ".old";
      fs::rename(dir, old);
      fs::rename(tmp, dir);
      fs::remove_all(old, ec);
    } else {
      fs::rename(tmp, dir);
    }
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp, ec);
    throw IoError(dir.string() + ": cannot write the plan: " + e.what());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace spherecal
