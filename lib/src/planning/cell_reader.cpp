// SPDX-License-Identifier: BSD-3-Clause
// The cell file read (docs/planning.md, "Cell file"): loadCell, a section at a time.
#include <cmath>
#include <set>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"
#include "spherecal/planning/cell.h"
#include "spherecal/cell_io/robot_program.h"
#include "spherecal/cell_io/text_input.h"
#include "cell_internal.h"

namespace spherecal {
namespace {

using detail::cellProgramConvention;

struct Reader {
  std::string file;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InvalidInput(file + ": " + key + ": " + what);
  }
  void keys(const YAML::Node& node, const std::string& where, std::set<std::string> allowed) const {
    if (!node.IsMap()) fail(where.empty() ? "top level" : where, "expected a map");
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string k = kv.first.Scalar();
      if (!allowed.count(k)) fail((where.empty() ? "" : where + ".") + k, "unknown key " + quoteInput(k));
      if (!seen.insert(k).second) fail((where.empty() ? "" : where + ".") + k, "key given twice");
    }
  }
  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected a number");
    try {
      const double v = node.as<double>();
      if (!std::isfinite(v) || std::abs(v) > kMaxLengthMm) fail(key, "value " + quoteInput(node.Scalar()) + " out of range");
      return v;
    } catch (const YAML::Exception&) {
      fail(key, "expected a number, got " + quoteInput(node.Scalar()));
    }
  }
  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected a string");
    return node.Scalar();
  }
  Eigen::VectorXd vec(const YAML::Node& node, const std::string& key, int n) const {
    if (!node.IsSequence() || static_cast<int>(node.size()) != n)
      fail(key, "expected a list of " + std::to_string(n) + " numbers");
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = number(node[i], key + "[" + std::to_string(i) + "]");
    return v;
  }
  Eigen::Matrix3d rotation(const YAML::Node& node, const std::string& key) const {
    keys(node, key, {"quaternion"});
    if (!node["quaternion"]) fail(key, "missing key quaternion ([qw, qx, qy, qz])");
    const Eigen::VectorXd q = vec(node["quaternion"], key + ".quaternion", 4);
    if (std::abs(q.norm() - 1) > 1e-3)
      fail(key + ".quaternion", "norm " + messageNumber(q.norm()) + ", expected 1");
    return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  }
};

/// `sphere`: radius, centre, whether it is estimated, which way it faces.
void readCellSphere(const Reader& rd, const YAML::Node& root, CellDescription& c) {
  const YAML::Node s = root["sphere"];
  if (!s) rd.fail("sphere", "missing");
  rd.keys(s, "sphere", {"radius", "center", "estimate_center", "facing"});
  if (!s["radius"] || !s["center"]) rd.fail("sphere", "needs radius and center (nominal p_E or p_B)");
  c.sphere_radius = rd.number(s["radius"], "sphere.radius");
  c.sphere_center = rd.vec(s["center"], "sphere.center", 3);
  if (s["estimate_center"]) {
    const std::string v = rd.text(s["estimate_center"], "sphere.estimate_center");
    if (v != "true" && v != "false") rd.fail("sphere.estimate_center", quoteInput(v) + ", expected true or false");
    c.estimate_center = v == "true";
  }
  c.facing = c.setup == Setup::EyeToHand && c.sphere_center.norm() > 0 ? Eigen::Vector3d(c.sphere_center.normalized())
                                                                        : Eigen::Vector3d::UnitZ();
  if (s["facing"]) c.facing = rd.vec(s["facing"], "sphere.facing", 3);
}

/// `scanner`: the field of view, points, noise, the receiver and the visible fraction.
void readCellScanner(const Reader& rd, const YAML::Node& root, CellDescription& c) {
  const YAML::Node sc = root["scanner"];
  if (!sc) rd.fail("scanner", "missing");
  rd.keys(sc, "scanner", {"near", "far", "points", "noise", "receiver", "min_visible"});
  for (const char* which : {"near", "far"}) {
    const YAML::Node n = sc[which];
    const std::string key = std::string("scanner.") + which;
    if (!n) rd.fail(key, "missing ({z: .., x: [min, max]})");
    rd.keys(n, key, {"z", "x"});
    if (!n["z"] || !n["x"]) rd.fail(key, "needs z and x");
    const double z = rd.number(n["z"], key + ".z");
    const Eigen::VectorXd x = rd.vec(n["x"], key + ".x", 2);
    if (std::string(which) == "near") {
      c.scanner.fov.z_near = z, c.scanner.fov.x_near_min = x[0], c.scanner.fov.x_near_max = x[1];
    } else {
      c.scanner.fov.z_far = z, c.scanner.fov.x_far_min = x[0], c.scanner.fov.x_far_max = x[1];
    }
  }
  if (sc["points"]) {
    const double points = rd.number(sc["points"], "scanner.points");
    if (points != std::floor(points)) rd.fail("scanner.points", messageNumber(points) + ", expected a whole number");
    c.scanner.points = static_cast<int>(points);
  }
  if (sc["noise"]) c.scanner.point_sigma = rd.number(sc["noise"], "scanner.noise");
  if (const YAML::Node rc = sc["receiver"]) {
    // Either the receiver's position in C, or the triangulation baseline from the emitter.
    if (rc.IsSequence()) {
      c.scanner.receiver = rd.vec(rc, "scanner.receiver", 3);
      // At the emitter (the origin of C) there is no baseline, as the map form's baseline 0.
      if (!(c.scanner.receiver->norm() > 0))
        rd.fail("scanner.receiver", "[0, 0, 0] is the emitter: the receiver sits a baseline away from it");
    } else {
      rd.keys(rc, "scanner.receiver", {"baseline", "direction", "emitter"});
      if (!rc["baseline"] || !rc["direction"])
        rd.fail("scanner.receiver", "expected [x, y, z] or {baseline: mm, direction: [dx, dy, dz], emitter: [x, y, z]}");
      const double length = rd.number(rc["baseline"], "scanner.receiver.baseline");
      if (!(length > 0)) rd.fail("scanner.receiver.baseline", messageNumber(length) + ", expected > 0 mm");
      const Eigen::Vector3d dir = rd.vec(rc["direction"], "scanner.receiver.direction", 3);
      if (!(dir.norm() > 0)) rd.fail("scanner.receiver.direction", "must not be zero");
      const Eigen::Vector3d emitter =
          rc["emitter"] ? Eigen::Vector3d(rd.vec(rc["emitter"], "scanner.receiver.emitter", 3)) : Eigen::Vector3d::Zero();
      c.scanner.receiver = Eigen::Vector3d(emitter + length * dir.normalized());
    }
  }
  if (sc["min_visible"]) c.scanner.min_visible = rd.number(sc["min_visible"], "scanner.min_visible");
}

/// `nominal`: the scanner-to-robot transform and its uncertainty.
void readCellNominal(const Reader& rd, const YAML::Node& root, CellDescription& c) {
  const YAML::Node nm = root["nominal"];
  if (!nm) rd.fail("nominal", "missing (the scanner-to-robot transform, good to a few mm and degrees)");
  rd.keys(nm, "nominal", {"translation", "quaternion", "uncertainty"});
  if (!nm["translation"] || !nm["quaternion"]) rd.fail("nominal", "needs translation and quaternion");
  c.T_nominal.setIdentity();
  c.T_nominal.translation() = rd.vec(nm["translation"], "nominal.translation", 3);
  {
    YAML::Node q;
    q["quaternion"] = nm["quaternion"];
    c.T_nominal.linear() = rd.rotation(q, "nominal");
  }
  if (nm["uncertainty"]) {
    rd.keys(nm["uncertainty"], "nominal.uncertainty", {"translation_mm", "rotation_deg"});
    if (nm["uncertainty"]["translation_mm"])
      c.nominal_translation_mm = rd.number(nm["uncertainty"]["translation_mm"], "nominal.uncertainty.translation_mm");
    if (nm["uncertainty"]["rotation_deg"])
      c.nominal_rotation_deg = rd.number(nm["uncertainty"]["rotation_deg"], "nominal.uncertainty.rotation_deg");
  }
}

/// `robot`: reach, reference orientation, tilt limits and noise figures.
void readCellRobot(const Reader& rd, const YAML::Node& root, CellDescription& c) {
  const YAML::Node rb = root["robot"];
  if (!rb) rd.fail("robot", "missing");
  rd.keys(rb, "robot", {"reach", "reference", "tilt_max_deg", "position_sigma", "rotation_sigma_deg", "solver_sigma"});
  if (!rb["reach"] || !rb["reference"]) rd.fail("robot", "needs reach and reference");
  rd.keys(rb["reach"], "robot.reach", {"min", "max"});
  if (!rb["reach"]["min"] || !rb["reach"]["max"]) rd.fail("robot.reach", "needs min and max");
  c.reach_min = rd.vec(rb["reach"]["min"], "robot.reach.min", 3);
  c.reach_max = rd.vec(rb["reach"]["max"], "robot.reach.max", 3);
  c.reference_rotation = rd.rotation(rb["reference"], "robot.reference");
  if (rb["tilt_max_deg"]) c.tilt_max_deg = rd.vec(rb["tilt_max_deg"], "robot.tilt_max_deg", 3);
  if (rb["position_sigma"]) c.position_sigma = rd.number(rb["position_sigma"], "robot.position_sigma");
  if (rb["rotation_sigma_deg"]) c.rotation_sigma_deg = rd.number(rb["rotation_sigma_deg"], "robot.rotation_sigma_deg");
  if (rb["solver_sigma"]) c.solver_robot_sigma = rd.number(rb["solver_sigma"], "robot.solver_sigma");
}

/// `tool`, `user_frame`: the program's tool and user frame, a name as the program calls it and
/// the pose (the TCP in the flange, the frame in the base) in the program's convention, as
/// import's --tool.
void readCellFrames(const Reader& rd, const YAML::Node& root, CellDescription& c) {
  for (const bool is_tool : {true, false}) {
    const std::string key = is_tool ? "tool" : "user_frame";
    const YAML::Node n = root[key];
    if (!n) continue;
    rd.keys(n, key, {"name", "pose"});
    if (!n["name"] || !n["pose"]) rd.fail(key, "needs name and pose ({name: .., pose: [x, y, z, ...]})");
    (is_tool ? c.tool_name : c.frame_name) =
        programFrameName(c.program, rd.text(n["name"], key + ".name"), is_tool, rd.file + ": " + key + ".name");
    const PoseConvention conv = cellProgramConvention(c.program);
    const std::vector<std::string> rot = rotationColumns(conv);
    std::string layout = "x, y, z";
    for (const std::string& r : rot) layout += ", " + r;
    const YAML::Node pn = n["pose"];
    if (!pn.IsSequence() || pn.size() != 3 + rot.size())
      rd.fail(key + ".pose", "expected " + std::to_string(3 + rot.size()) + " numbers (" + layout + ": program " +
                                 c.program + "'s convention " + toString(conv) + ")");
    cell_io::RobotTarget t;
    t.convention = conv;
    for (std::size_t i = 0; i < pn.size(); ++i) {
      const double v = rd.number(pn[i], key + ".pose[" + std::to_string(i) + "]");
      if (i < 3)
        t.position[static_cast<Eigen::Index>(i)] = v;
      else
        t.rotation.push_back(v);
    }
    try {
      (is_tool ? c.T_tool : c.T_frame) = t.pose();
    } catch (const InvalidInput& e) {
      rd.fail(key + ".pose", e.what());
    }
  }
}

}  // namespace

CellDescription loadCell(const std::filesystem::path& path) {
  const std::string text = readInputFile(path, "cell file", kMaxManifestBytes, InputText::Yes);
  Reader rd{path.string()};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path.string() + ": YAML: " + e.msg);
  }
  rd.keys(root, "", {"spherecal_cell", "setup", "sphere", "scanner", "nominal", "robot", "section_band",
                     "max_incidence_deg", "poses", "convention", "program", "tool", "user_frame"});
  if (!root["spherecal_cell"] || rd.text(root["spherecal_cell"], "spherecal_cell") != "1")
    rd.fail("spherecal_cell", "missing or not 1");
  CellDescription c;
  c.path = path;
  if (!root["setup"]) rd.fail("setup", "missing");
  c.setup = parseSetup(rd.text(root["setup"], "setup"), path.string() + ": setup");

  readCellSphere(rd, root, c);
  readCellScanner(rd, root, c);
  readCellNominal(rd, root, c);
  readCellRobot(rd, root, c);
  if (root["section_band"]) {
    const Eigen::VectorXd b = rd.vec(root["section_band"], "section_band", 2);
    c.band_min = b[0], c.band_max = b[1];
  }
  if (root["max_incidence_deg"]) c.max_incidence_deg = rd.number(root["max_incidence_deg"], "max_incidence_deg");
  if (root["poses"]) c.poses = static_cast<int>(rd.number(root["poses"], "poses"));
  if (root["convention"])
    c.convention = parsePoseConvention(rd.text(root["convention"], "convention"), path.string() + ": convention");
  c.program = c.convention == PoseConvention::Fanuc ? "fanuc-ls"
              : c.convention == PoseConvention::Kuka ? "kuka-krl"
              : c.convention == PoseConvention::Quaternion ? "abb-rapid"
                                                            : "none";
  if (root["program"]) c.program = rd.text(root["program"], "program");
  readCellFrames(rd, root, c);
  validateCell(c, path.string());
  return c;
}

}  // namespace spherecal
