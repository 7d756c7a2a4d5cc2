// SPDX-License-Identifier: BSD-3-Clause
// The cell of `spherecal plan` / `check` (docs/planning.md, "Cell file"): its field of view,
// frame names, validation, formatCell and cellFromSimConfig; the file is read in cell_reader.cpp.
#include "spherecal/planning/cell.h"

#include <cmath>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "spherecal/cell_io/robot_program.h"
#include "spherecal/cell_io/text_input.h"
#include "cell_internal.h"

namespace spherecal {

PoseConvention detail::cellProgramConvention(const std::string& program) {
  return program == "fanuc-ls" ? PoseConvention::Fanuc
         : program == "kuka-krl" ? PoseConvention::Kuka
                                 : PoseConvention::Quaternion;
}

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
    // The controller's tables (and the $config.dat plan writes): TOOL_DATA[16], BASE_DATA[32].
    const long last = is_tool ? 16 : 32;
    if (k < 0 || k > last)
      throw InvalidInput(what + ": " + quoteInput(n) + ", expected a KUKA " + table + " number 1.." + std::to_string(last) +
                         " (\"4\" or \"" + table + "[4]\"; the controller declares " + table + "[" +
                         std::to_string(last) + "])");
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
  if (!(f.x_near_max > f.x_near_min)) bad("scanner.near.x", "[" + messageNumber(f.x_near_min) + ", " + messageNumber(f.x_near_max) + "], expected min < max");
  if (!(f.x_far_max > f.x_far_min)) bad("scanner.far.x", "[" + messageNumber(f.x_far_min) + ", " + messageNumber(f.x_far_max) + "], expected min < max");
  if (c.scanner.points < 3) bad("scanner.points", std::to_string(c.scanner.points) + ", expected >= 3");
  if (!(c.scanner.point_sigma > 0)) bad("scanner.noise", "expected > 0 mm");
  if (c.scanner.receiver && !c.scanner.receiver->allFinite()) bad("scanner.receiver", "expected finite numbers");
  if (!(c.scanner.min_visible > 0 && c.scanner.min_visible <= 1))
    bad("scanner.min_visible", messageNumber(c.scanner.min_visible) + ", expected in (0, 1]");
  for (const auto& [key, v] : {std::pair<const char*, double>{"robot.position_sigma", c.position_sigma},
                                {"robot.rotation_sigma_deg", c.rotation_sigma_deg},
                                {"robot.solver_sigma", c.solver_robot_sigma}})
    if (!(v >= 0)) bad(key, messageNumber(v) + ", expected >= 0");
  if (!(c.band_min >= 0 && c.band_min < c.band_max && c.band_max <= 1))
    bad("section_band", "expected 0 <= min < max <= 1 (fractions of the radius)");
  if (c.poses < 4 || c.poses > 999) bad("poses", std::to_string(c.poses) + ", expected 4..999");
  if (!(c.reach_min.array() < c.reach_max.array()).all()) bad("robot.reach", "min must be < max on every axis");
  if (!(c.tilt_max_deg.array() >= 0).all() || !(c.tilt_max_deg.array() <= 180).all())
    bad("robot.tilt_max_deg", "expected 0..180 deg per axis");
  if (!(c.max_incidence_deg > 0 && c.max_incidence_deg <= 180)) bad("max_incidence_deg", "expected (0, 180]");
  if (!(c.facing.norm() > 0)) bad("sphere.facing", "must not be zero");
  if (!(c.nominal_translation_mm >= 0))
    bad("nominal.uncertainty.translation_mm", messageNumber(c.nominal_translation_mm) + ", expected >= 0");
  if (!(c.nominal_rotation_deg >= 0))
    bad("nominal.uncertainty.rotation_deg", messageNumber(c.nominal_rotation_deg) + ", expected >= 0");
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
        cell_io::RobotTarget::fromPose(name, is_tool ? c.T_tool : c.T_frame, detail::cellProgramConvention(c.program));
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
  // The simulator's nominal orientation (sim_poses.cpp, nominalRotation) and its spread.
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
