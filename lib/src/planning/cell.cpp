// SPDX-License-Identifier: BSD-3-Clause
// The cell file of `spherecal plan` / `check` (docs/planning.md, "Cell file").
#include "spherecal/planning/cell.h"

#include <cmath>
#include <cstdio>
#include <set>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "spherecal/cell_io/robot_program.h"
#include "spherecal/cell_io/text_input.h"

namespace spherecal {
namespace {

/// The program's rotation convention (the numbers of `tool` / `user_frame`, as import's --tool).
PoseConvention programConvention(const std::string& program) {
  return program == "fanuc-ls" ? PoseConvention::Fanuc
         : program == "kuka-krl" ? PoseConvention::Kuka
                                 : PoseConvention::Quaternion;
}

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

}  // namespace

void FieldOfView::xRange(double z, double& x_min, double& x_max) const {
  const double u = (z - z_near) / (z_far - z_near);
  if (!(u >= 0 && u <= 1)) {
    x_min = 1;
    x_max = -1;
    return;
  }
  x_min = x_near_min + u * (x_far_min - x_near_min);
  x_max = x_near_max + u * (x_far_max - x_near_max);
}

Eigen::Vector3d FieldOfView::towardSensor() const {
  return Eigen::Vector3d(0, 0, z_near < z_far ? -1.0 : 1.0);
}

std::string programFrameName(const std::string& program, const std::string& name, bool is_tool,
                             const std::string& what) {
  const std::string n = cell_io::trimBlanks(name);
  const std::string lower = cell_io::toLowerAscii(n);
  auto number = [&](const std::string& digits) -> long {
    if (digits.empty() || digits.size() > 3 || digits.find_first_not_of("0123456789") != std::string::npos)
      return -1;
    return std::stol(digits);
  };
  auto strip = [&](std::initializer_list<const char*> prefixes, const char* suffix) -> std::string {
    for (const char* p : prefixes) {
      const std::string ps = p;
      if (lower.rfind(ps, 0) == 0) {
        std::string rest = cell_io::trimBlanks(lower.substr(ps.size()));
        if (*suffix) {
          if (rest.empty() || rest.back() != *suffix) return std::string();
          rest.pop_back();
        }
        return cell_io::trimBlanks(rest);
      }
    }
    return *suffix ? std::string() : lower;
  };
  if (program == "fanuc-ls") {
    const long k = number(strip(is_tool ? std::initializer_list<const char*>{"utool", "ut"}
                                        : std::initializer_list<const char*>{"uframe", "uf"},
                                ""));
    if (k < 0 || k > 999)
      throw InvalidInput(what + ": " + quoteInput(n) + ", expected a Fanuc " + (is_tool ? "UTOOL" : "UFRAME") +
                         " number 1..999 (\"4\" or \"" + (is_tool ? "UTOOL" : "UFRAME") + " 4\")");
    if (k == 0)
      throw InvalidInput(what + ": " + (is_tool ? "UTOOL 0 is the flange" : "UFRAME 0 is the robot base") +
                         ": leave the key out");
    return (is_tool ? "UTOOL " : "UFRAME ") + std::to_string(k);
  }
  if (program == "kuka-krl") {
    const char* table = is_tool ? "TOOL_DATA" : "BASE_DATA";
    std::string digits = strip({is_tool ? "tool_data[" : "base_data["}, "]");
    if (digits.empty() && lower.find('[') == std::string::npos) digits = lower;
    const long k = number(digits);
    if (k < 0 || k > 999)
      throw InvalidInput(what + ": " + quoteInput(n) + ", expected a KUKA " + table + " number 1..999 (\"4\" or \"" +
                         table + "[4]\")");
    if (k == 0)
      throw InvalidInput(what + ": " + (is_tool ? "TOOL_NO 0 is the flange" : "BASE_NO 0 is the robot base") +
                         ": leave the key out");
    return std::string(table) + "[" + std::to_string(k) + "]";
  }
  if (program == "abb-rapid") {
    const bool ident = !n.empty() && n.size() <= 32 && std::isalpha(static_cast<unsigned char>(n[0])) &&
                       n.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_") ==
                           std::string::npos;
    if (!ident)
      throw InvalidInput(what + ": " + quoteInput(n) + ", expected a RAPID identifier (a letter, then letters, digits, _; 32 at most)");
    if (cell_io::isNullFrame(n))
      throw InvalidInput(what + ": " + n + " is the " + (is_tool ? "flange" : "robot base") + ": leave the key out");
    return n;
  }
  throw InvalidInput(what + ": needs a robot program (program: fanuc-ls, abb-rapid or kuka-krl), not " +
                     quoteInput(program));
}

void validateCell(const CellDescription& c, const std::string& what) {
  auto bad = [&](const std::string& key, const std::string& msg) {
    throw InvalidInput(what + ": " + key + ": " + msg);
  };
  if (!(c.sphere_radius > 0 && c.sphere_radius <= kMaxSphereRadiusMm))
    bad("sphere.radius", messageNumber(c.sphere_radius) + ", expected in (0, 1000] mm");
  const FieldOfView& f = c.scanner.fov;
  if (!(std::abs(f.z_far - f.z_near) > 2 * c.sphere_radius))
    bad("scanner", "the z range |far.z - near.z| = " + messageNumber(std::abs(f.z_far - f.z_near)) +
                       " mm must exceed the sphere's diameter " + messageNumber(2 * c.sphere_radius));
  if (!(f.x_near_max > f.x_near_min && f.x_far_max > f.x_far_min)) bad("scanner", "x ranges must have min < max");
  if (c.scanner.points < 3) bad("scanner.points", std::to_string(c.scanner.points) + ", expected >= 3");
  if (!(c.scanner.point_sigma > 0)) bad("scanner.noise", "expected > 0 mm");
  if (c.scanner.receiver && !c.scanner.receiver->allFinite()) bad("scanner.receiver", "expected finite numbers");
  if (!(c.scanner.min_visible > 0 && c.scanner.min_visible <= 1))
    bad("scanner.min_visible", messageNumber(c.scanner.min_visible) + ", expected in (0, 1]");
  if (!(c.position_sigma >= 0 && c.rotation_sigma_deg >= 0 && c.solver_robot_sigma >= 0))
    bad("robot", "noise figures must be >= 0");
  if (!(c.band_min >= 0 && c.band_min < c.band_max && c.band_max <= 1))
    bad("section_band", "expected 0 <= min < max <= 1 (fractions of the radius)");
  if (c.poses < 4 || c.poses > 999) bad("poses", std::to_string(c.poses) + ", expected 4..999");
  if (!(c.reach_min.array() < c.reach_max.array()).all()) bad("robot.reach", "min must be < max on every axis");
  if (!(c.tilt_max_deg.array() >= 0).all() || !(c.tilt_max_deg.array() <= 180).all())
    bad("robot.tilt_max_deg", "expected 0..180 deg per axis");
  if (!(c.max_incidence_deg > 0 && c.max_incidence_deg <= 180)) bad("max_incidence_deg", "expected (0, 180]");
  if (!(c.facing.norm() > 0)) bad("sphere.facing", "must not be zero");
  if (!(c.nominal_translation_mm >= 0 && c.nominal_rotation_deg >= 0)) bad("nominal.uncertainty", "expected >= 0");
  if (c.program != "fanuc-ls" && c.program != "abb-rapid" && c.program != "kuka-krl" && c.program != "none")
    bad("program", quoteInput(c.program) + ", expected fanuc-ls, abb-rapid, kuka-krl or none");
  for (const bool is_tool : {true, false}) {
    const std::string& name = is_tool ? c.tool_name : c.frame_name;
    const Eigen::Isometry3d& T = is_tool ? c.T_tool : c.T_frame;
    const std::string key = is_tool ? "tool" : "user_frame";
    if (name.empty()) {
      if (!T.isApprox(Eigen::Isometry3d::Identity(), 1e-12)) bad(key, "a pose without a name");
      continue;
    }
    if (programFrameName(c.program, name, is_tool, what + ": " + key + ".name") != name)
      bad(key + ".name", quoteInput(name) + " is not written as the program names it (" +
                             programFrameName(c.program, name, is_tool, what + ": " + key + ".name") + ")");
    if (!T.matrix().allFinite() || T.translation().norm() > kMaxLengthMm) bad(key + ".pose", "not a sensible pose");
  }
}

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
  if (sc["points"]) c.scanner.points = static_cast<int>(rd.number(sc["points"], "scanner.points"));
  if (sc["noise"]) c.scanner.point_sigma = rd.number(sc["noise"], "scanner.noise");
  if (const YAML::Node rc = sc["receiver"]) {
    // Either the receiver's position in C, or the triangulation baseline from the emitter.
    if (rc.IsSequence()) {
      c.scanner.receiver = rd.vec(rc, "scanner.receiver", 3);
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
  // The program's tool and user frame: a name as the program calls it and the pose (the TCP
  // in the flange, the frame in the base) in the program's convention, as import's --tool.
  for (const bool is_tool : {true, false}) {
    const std::string key = is_tool ? "tool" : "user_frame";
    const YAML::Node n = root[key];
    if (!n) continue;
    rd.keys(n, key, {"name", "pose"});
    if (!n["name"] || !n["pose"]) rd.fail(key, "needs name and pose ({name: .., pose: [x, y, z, ...]})");
    (is_tool ? c.tool_name : c.frame_name) =
        programFrameName(c.program, rd.text(n["name"], key + ".name"), is_tool, path.string() + ": " + key + ".name");
    const PoseConvention conv = programConvention(c.program);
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
  validateCell(c, path.string());
  return c;
}

namespace {
std::string quaternion(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  return yamlNumbers({q.w(), q.x(), q.y(), q.z()});
}
}  // namespace

std::string formatCell(const CellDescription& c) {
  const FieldOfView& f = c.scanner.fov;
  YamlWriter y;
  y.integer("spherecal_cell", 1);
  y.text("setup", toString(c.setup));
  y.begin("sphere");
  y.number("radius", c.sphere_radius);
  y.value("center", yamlNumbers(c.sphere_center));
  y.flag("estimate_center", c.estimate_center);
  y.value("facing", yamlNumbers(c.facing));
  y.end();
  y.begin("scanner");
  y.value("near", YamlFlowMap().number("z", f.z_near).value("x", yamlNumbers({f.x_near_min, f.x_near_max})).str());
  y.value("far", YamlFlowMap().number("z", f.z_far).value("x", yamlNumbers({f.x_far_min, f.x_far_max})).str());
  y.integer("points", c.scanner.points);
  y.number("noise", c.scanner.point_sigma);
  if (c.scanner.receiver) y.value("receiver", yamlNumbers(*c.scanner.receiver));
  y.number("min_visible", c.scanner.min_visible);
  y.end();
  y.begin("nominal");
  y.value("translation", yamlNumbers(Eigen::Vector3d(c.T_nominal.translation())));
  y.value("quaternion", quaternion(c.T_nominal.linear()));
  y.value("uncertainty", YamlFlowMap()
                             .number("translation_mm", c.nominal_translation_mm)
                             .number("rotation_deg", c.nominal_rotation_deg)
                             .str());
  y.end();
  y.begin("robot");
  y.begin("reach");
  y.value("min", yamlNumbers(c.reach_min));
  y.value("max", yamlNumbers(c.reach_max));
  y.end();
  y.value("reference", YamlFlowMap().value("quaternion", quaternion(c.reference_rotation)).str());
  y.value("tilt_max_deg", yamlNumbers(c.tilt_max_deg));
  y.number("position_sigma", c.position_sigma);
  y.number("rotation_sigma_deg", c.rotation_sigma_deg);
  y.number("solver_sigma", c.solver_robot_sigma);
  y.end();
  y.value("section_band", yamlNumbers({c.band_min, c.band_max}));
  y.number("max_incidence_deg", c.max_incidence_deg);
  y.integer("poses", c.poses);
  y.text("convention", toString(c.convention));
  y.text("program", c.program);
  for (const bool is_tool : {true, false}) {
    const std::string& name = is_tool ? c.tool_name : c.frame_name;
    if (name.empty()) continue;
    const cell_io::RobotTarget t =
        cell_io::RobotTarget::fromPose(name, is_tool ? c.T_tool : c.T_frame, programConvention(c.program));
    std::vector<double> pose = {t.position.x(), t.position.y(), t.position.z()};
    pose.insert(pose.end(), t.rotation.begin(), t.rotation.end());
    y.value(is_tool ? "tool" : "user_frame", YamlFlowMap().text("name", name).value("pose", yamlNumbers(pose)).str());
  }
  return y.str();
}

CellDescription cellFromSimConfig(const SimConfig& cfg) {
  CellDescription c;
  c.setup = cfg.setup;
  c.sphere_radius = cfg.sphere_radius;
  c.sphere_center = cfg.sphere_center;
  c.estimate_center = !cfg.write_sphere_center;
  const SimScanner& s = cfg.scanner;
  const double t = 0.5 * s.fov_x / s.reference_distance;
  const double zn = s.reference_distance - s.z_half_range, zf = s.reference_distance + s.z_half_range;
  // Reported frame C: height convention flips z (z_C = z_ref - z_S); x is unchanged.
  c.scanner.fov.z_near = s.height_convention ? s.reference_distance - zn : zn;
  c.scanner.fov.z_far = s.height_convention ? s.reference_distance - zf : zf;
  c.scanner.fov.x_near_min = -zn * t, c.scanner.fov.x_near_max = zn * t;
  c.scanner.fov.x_far_min = -zf * t, c.scanner.fov.x_far_max = zf * t;
  c.scanner.points = s.points;
  c.scanner.point_sigma = s.noise_sigma;
  // The simulator's receiver (SimScanner::receiver_y, receiver_z, frame S) in frame C.
  c.scanner.receiver = Eigen::Vector3d(scannerFrameToPhysical(s).inverse() * Eigen::Vector3d(0, s.receiver_y, s.receiver_z));
  c.T_nominal = cfg.transform;
  c.position_sigma = cfg.robot.position_sigma;
  c.rotation_sigma_deg = cfg.robot.rotation_sigma_deg;
  // The simulator's nominal orientation (simulator.cpp, nominalRotation) and its spread.
  const Eigen::Isometry3d T_SC = scannerFrameToPhysical(s);
  const double spread = cfg.robot.orientation_spread_deg;
  if (cfg.setup == Setup::EyeToHand) {
    const Eigen::Vector3d view = (cfg.transform * T_SC.inverse()).linear().col(2);
    c.reference_rotation =
        Eigen::Quaterniond::FromTwoVectors(cfg.sphere_center.normalized(), -view).toRotationMatrix();
    c.facing = cfg.sphere_center.normalized();
    const Eigen::Vector3d p = (cfg.transform * Eigen::Vector3d(0, 0, c.scanner.fov.z_near)) ;
    c.reach_min = p - Eigen::Vector3d::Constant(600), c.reach_max = p + Eigen::Vector3d::Constant(600);
  } else {
    c.reference_rotation = (Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                            (cfg.transform * T_SC.inverse()).linear().transpose());
    c.facing = Eigen::Vector3d::UnitZ();
    c.reach_min = cfg.sphere_center - Eigen::Vector3d::Constant(600);
    c.reach_max = cfg.sphere_center + Eigen::Vector3d::Constant(600);
  }
  c.tilt_max_deg = Eigen::Vector3d(spread, spread, cfg.robot.roll_spread_deg);
  c.max_incidence_deg = 75;
  c.band_min = 0.30;
  c.band_max = 0.95;
  c.poses = cfg.n_calibrate;
  return c;
}

}  // namespace spherecal
