// SPDX-License-Identifier: BSD-3-Clause
// `spherecal plan`: candidates, selection, output folder, simulation at given poses
// (docs/planning.md, "The optimisation").
#include "spherecal/planning/plan.h"

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "spherecal/cell_io/robot_program.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

using Rng = std::mt19937;
double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

Eigen::Matrix3d expSo3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

/// One random pose: orientation uniform in the tilt box, sphere centre uniform over the
/// field of view with the section radius uniform over the band; the position follows.
Eigen::Isometry3d drawPose(const CellDescription& cell, Rng& rng) {
  Eigen::Vector3d w;
  for (int k = 0; k < 3; ++k) w[k] = degToRad(uniform(rng, -cell.tilt_max_deg[k], cell.tilt_max_deg[k] + 1e-12));
  const Eigen::Matrix3d R_BE = cell.reference_rotation * expSo3(w);
  const double R = cell.sphere_radius;
  const double r = R * uniform(rng, cell.band_min, cell.band_max);
  const double y = (uniform(rng, 0, 1) < 0.5 ? -1 : 1) * std::sqrt(std::max(0.0, R * R - r * r));
  const FieldOfView& f = cell.scanner.fov;
  const double z = uniform(rng, std::min(f.z_near, f.z_far), std::max(f.z_near, f.z_far));
  double x0, x1;
  f.xRange(z, x0, x1);
  const Eigen::Vector3d c(uniform(rng, x0, x1), y, z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_BE;
  if (cell.setup == Setup::EyeToHand)
    T.translation() = cell.T_nominal * c - R_BE * cell.sphere_center;
  else
    T.translation() = cell.sphere_center - R_BE * (cell.T_nominal * c);
  return T;
}

AlignedVector<PoseGeometry> feasibleCandidates(const CellDescription& cell, int count, Rng& rng, int& drawn) {
  AlignedVector<PoseGeometry> out;
  drawn = 0;
  const long max_draws = 200L * count + 10000;
  while (static_cast<int>(out.size()) < count && drawn < max_draws) {
    ++drawn;
    PoseGeometry g = poseGeometry(cell, drawPose(cell, rng));
    if (poseFeasible(cell, g)) out.push_back(g);
  }
  return out;
}

/// trace(M cov_66), cov = A^-1 B A^-1 (with a tiny ridge so that partial sets compare).
double objective(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& M, double ridge) {
  const int k = static_cast<int>(A.rows());
  Eigen::MatrixXd Ar = A;
  Ar.diagonal().array() += ridge;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(Ar);
  const Eigen::MatrixXd X = ldlt.solve(Eigen::MatrixXd::Identity(k, k));
  const Eigen::MatrixXd cov = X * B * X;
  return (M * cov.topLeftCorner(6, 6)).trace();
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& pose, double pos_sigma, double rot_sigma_rad, Rng& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d dp, w;
  for (int k = 0; k < 3; ++k) dp[k] = pos_sigma * n(rng);
  for (int k = 0; k < 3; ++k) w[k] = rot_sigma_rad * n(rng);
  Eigen::Isometry3d out = pose;
  out.linear() = expSo3(w) * pose.linear();
  out.translation() += dp;
  return out;
}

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
    y.value("receiver", "none", "visibility not checked (the cell gives no scanner.receiver)");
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

double sortedQuantile(const std::vector<double>& v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double at = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(at);
  const double t = at - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] + t * (v[i + 1] - v[i]) : v[i];
}

AlignedVector<PoseGeometry> randomFeasiblePoses(const CellDescription& cell, int count, std::uint64_t seed) {
  validateCell(cell, "cell");
  Rng rng(static_cast<std::uint32_t>(seed ^ (seed >> 32)));
  int drawn = 0;
  AlignedVector<PoseGeometry> out = feasibleCandidates(cell, count, rng, drawn);
  if (static_cast<int>(out.size()) < count)
    throw DegenerateData("cell: only " + std::to_string(out.size()) + " feasible poses in " + std::to_string(drawn) +
                         " draws; widen the reach, tilt limits or section band");
  return out;
}

PosePlan planPoses(const CellDescription& cell, std::uint64_t seed, const PlanOptions& options) {
  validateCell(cell, cell.path.empty() ? std::string("cell") : cell.path.string());
  PosePlan plan;
  plan.seed = seed;
  Rng rng(static_cast<std::uint32_t>(seed ^ (seed >> 32)));
  const AlignedVector<PoseGeometry> cand = feasibleCandidates(cell, options.candidates, rng, plan.candidates_drawn);
  plan.candidates_feasible = static_cast<int>(cand.size());
  const int n = cell.poses;
  if (static_cast<int>(cand.size()) < std::max(n, 2 * n))
    throw DegenerateData((cell.path.empty() ? std::string("cell") : cell.path.string()) + ": only " +
                         std::to_string(cand.size()) + " feasible poses in " + std::to_string(plan.candidates_drawn) +
                         " draws (need " + std::to_string(2 * n) +
                         "): widen robot.reach, robot.tilt_max_deg, section_band or max_incidence_deg");
  const int k = cell.estimate_center ? 9 : 6;
  AlignedVector<PoseInformation> contrib;
  for (const PoseGeometry& g : cand) contrib.push_back(poseInformation(cell, g));
  const Eigen::MatrixXd M = workingVolumeMetric(cell);
  double scale = 0;
  for (const PoseInformation& c : contrib) scale += c.a.trace();
  const double ridge = 1e-9 * scale / contrib.size();

  std::vector<int> chosen;
  std::vector<char> used(cand.size(), 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(k, k), B = Eigen::MatrixXd::Zero(k, k);
  // Greedy: add the candidate that lowers the predicted working-volume error most.
  for (int j = 0; j < n; ++j) {
    int best = -1;
    double best_f = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cand.size(); ++c) {
      if (used[c]) continue;
      const double f = objective(A + contrib[c].a.topLeftCorner(k, k), B + contrib[c].b.topLeftCorner(k, k), M, ridge);
      if (f < best_f) best_f = f, best = static_cast<int>(c);
    }
    chosen.push_back(best);
    used[best] = 1;
    A += contrib[best].a.topLeftCorner(k, k);
    B += contrib[best].b.topLeftCorner(k, k);
  }
  // Exchange (Fedorov): swap a chosen pose for a candidate while that lowers the error.
  double f_now = objective(A, B, M, ridge);
  for (int pass = 0; pass < options.exchange_passes; ++pass) {
    bool improved = false;
    for (int i = 0; i < n; ++i) {
      const int out_c = chosen[i];
      const Eigen::MatrixXd A0 = A - contrib[out_c].a.topLeftCorner(k, k);
      const Eigen::MatrixXd B0 = B - contrib[out_c].b.topLeftCorner(k, k);
      int best = -1;
      double best_f = f_now * (1 - 1e-9);
      for (std::size_t c = 0; c < cand.size(); ++c) {
        if (used[c]) continue;
        const double f = objective(A0 + contrib[c].a.topLeftCorner(k, k), B0 + contrib[c].b.topLeftCorner(k, k), M, ridge);
        if (f < best_f) best_f = f, best = static_cast<int>(c);
      }
      if (best >= 0) {
        used[out_c] = 0;
        used[best] = 1;
        chosen[i] = best;
        A = A0 + contrib[best].a.topLeftCorner(k, k);
        B = B0 + contrib[best].b.topLeftCorner(k, k);
        f_now = best_f;
        improved = true;
      }
    }
    if (!improved) break;
  }
  for (int c : chosen) plan.poses.push_back(cand[c]);
  plan.prediction = predictAccuracy(cell, plan.poses, cell.estimate_center);
  // Random sets of the same size from the same feasible candidates: the baseline the user
  // sees next to the plan (its own stream, so the plan does not depend on it).
  Rng pick(static_cast<std::uint32_t>(seed ^ (seed >> 32)) ^ 0x9e3779b9u);
  std::vector<int> order(cand.size());
  for (std::size_t c = 0; c < cand.size(); ++c) order[c] = static_cast<int>(c);
  for (int set = 0; set < options.random_sets; ++set) {
    Eigen::MatrixXd Ar = Eigen::MatrixXd::Zero(k, k), Br = Eigen::MatrixXd::Zero(k, k);
    for (int j = 0; j < n; ++j) {  // partial Fisher-Yates: n distinct candidates
      std::swap(order[j], order[j + std::uniform_int_distribution<int>(0, static_cast<int>(cand.size()) - 1 - j)(pick)]);
      Ar += contrib[order[j]].a.topLeftCorner(k, k);
      Br += contrib[order[j]].b.topLeftCorner(k, k);
    }
    const double f = objective(Ar, Br, M, ridge);
    if (std::isfinite(f) && f >= 0) plan.random_rms_mm.push_back(std::sqrt(f));
  }
  std::sort(plan.random_rms_mm.begin(), plan.random_rms_mm.end());
  if (!plan.prediction.valid)
    throw DegenerateData("cell: the planned poses do not determine the transform; widen the tilt limits");
  return plan;
}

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

void writePlan(const CellDescription& cell, const PosePlan& plan, const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InvalidInput(dir.string() + ": exists and is not a folder");
    if (!fs::is_empty(dir, ec) && !force)
      throw InvalidInput(dir.string() + ": folder not empty (writePlan replaces it only when forced)");
  }
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : plan.poses) poses.push_back(g.T_BE);
  const fs::path abs_out = fs::absolute(dir);
  std::string tmpl = (abs_out.parent_path() / ("." + abs_out.filename().string() + ".plan-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw IoError(dir.string() + ": cannot create a temporary folder beside it");
  const fs::path tmp = tmpl;
  try {
    Dataset ds;
    ds.setup = cell.setup;
    ds.units = "mm";
    ds.unit_scale = 1;
    ds.sphere_radius = cell.sphere_radius;
    if (!cell.estimate_center) ds.sphere_center = cell.sphere_center;
    ds.center_side = Side::Plus;
    ds.convention = cell.convention;
    for (std::size_t i = 0; i < plan.poses.size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "scans/%03zu.pcd", i);
      DatasetSample s;
      s.scan = name;
      s.T_BE = plan.poses[i].T_BE;
      s.side = plan.poses[i].center_scanner.y() >= 0 ? Side::Plus : Side::Minus;
      ds.samples.push_back(s);
    }
    writeDatasetFiles(ds, tmp / "dataset.yaml", "poses.csv");
    (void)loadDataset(tmp / "dataset.yaml");  // what we wrote must read back
    if (cell.program == "fanuc-ls")
      writeFileAtomic(tmp / "plan.ls",
                      cell_io::formatFanucLs(programTargets(cell, poses, "P", PoseConvention::Fanuc), "PLAN"));
    else if (cell.program == "abb-rapid")
      writeFileAtomic(tmp / "Plan.mod", formatAbbProgram(cell, poses, "SpherecalPlan"));
    else if (cell.program == "kuka-krl") {
      writeFileAtomic(tmp / "plan.src", formatKukaSrc(cell, poses, "plan"));
      writeFileAtomic(tmp / "plan_poses.dat",
                      cell_io::formatKukaDat(programTargets(cell, poses, "XP", PoseConvention::Kuka), "plan_poses"));
      if (!cell.tool_name.empty() || !cell.frame_name.empty())
        writeFileAtomic(tmp / "plan_frames.dat", formatKukaFrames(cell));
    }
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

SimulatedDataset simulateAtPoses(const SimConfig& cfg, const AlignedVector<Eigen::Isometry3d>& poses,
                                 std::uint64_t seed) {
  Rng rng(static_cast<std::uint32_t>(seed ^ (seed >> 32)));
  const double R = cfg.sphere_radius + cfg.radius_certificate_error;
  SimulatedDataset out;
  Dataset& ds = out.dataset;
  ds.setup = cfg.setup;
  ds.sphere_radius = cfg.sphere_radius;
  if (cfg.write_sphere_center) ds.sphere_center = cfg.sphere_center;
  ds.center_side = Side::Plus;
  ds.poses_path = "poses.csv";
  out.truth = simTruthHeader(cfg, seed);
  SimTruth& truth = out.truth;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Isometry3d& T_BE = poses[i];
    const Eigen::Vector3d c = cfg.setup == Setup::EyeToHand ? Eigen::Vector3d(cfg.transform.inverse() * (T_BE * cfg.sphere_center))
                                                            : Eigen::Vector3d((T_BE * cfg.transform).inverse() * cfg.sphere_center);
    const Side side = c.y() >= 0 ? Side::Plus : Side::Minus;
    char name[32];
    std::snprintf(name, sizeof name, "scans/%03zu.pcd", i);
    DatasetSample s;
    s.scan = name;
    s.scan_path = name;
    s.T_BE = perturb(T_BE, cfg.robot.position_sigma, degToRad(cfg.robot.rotation_sigma_deg), rng);
    s.side = cfg.write_sides ? side : kSideAuto;
    s.line = static_cast<int>(i) + 2;
    ds.samples.push_back(s);
    SimTruth::Sample ts;
    ts.scan = name;
    ts.T_BE_true = T_BE;
    ts.center_scanner = c;
    ts.section_radius = std::sqrt(std::max(0.0, R * R - c.y() * c.y()));
    ts.side = side;
    truth.samples.push_back(ts);
    const std::uint64_t profile_seed = (static_cast<std::uint64_t>(rng()) << 32) | rng();
    out.profiles.push_back(simulateProfile(cfg.scanner, c, R, profile_seed));
  }
  return out;
}

std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finiteProfiles(const SimulatedDataset& sim) {
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> out;
  for (const auto& cloud : sim.profiles) {
    auto f = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
    for (const pcl::PointXYZI& p : *cloud)
      if (std::isfinite(p.x) && std::isfinite(p.z)) f->push_back(p);
    out.push_back(f);
  }
  return out;
}

}  // namespace spherecal
