// SPDX-License-Identifier: BSD-3-Clause
// Writing a simulated dataset (scans, poses, manifest) and its truth file; reading truth.
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "sim_internal.h"
#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

std::string matrix(const Eigen::Isometry3d& T) {
  const Eigen::Matrix4d m = T.matrix();
  std::vector<std::string> rows;
  for (int r = 0; r < 4; ++r) rows.push_back(yamlNumbers({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
  return yamlFlowSequence(rows);
}

class TruthReader {
public:
  explicit TruthReader(std::filesystem::path path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InvalidInput(path_.string() + ": " + key + ": " + what);
  }

  YAML::Node get(const YAML::Node& node, const std::string& key, const std::string& full) const {
    if (!node.IsMap()) fail(full, "expected a map");
    const YAML::Node child = node[key];
    if (!child) fail(full, "missing");
    return child;
  }

  double number(const YAML::Node& node, const std::string& full) const {
    try {
      return node.as<double>();
    } catch (const YAML::Exception&) {
      fail(full, "expected a number");
    }
  }

  std::string text(const YAML::Node& node, const std::string& full) const {
    if (!node.IsScalar()) fail(full, "expected a scalar");
    return node.as<std::string>();
  }

  Eigen::Vector3d vector3(const YAML::Node& node, const std::string& full) const {
    if (!node.IsSequence() || node.size() != 3) fail(full, "expected [x, y, z]");
    return {number(node[0], full), number(node[1], full), number(node[2], full)};
  }

  Eigen::Isometry3d pose(const YAML::Node& node, const std::string& full) const {
    if (!node.IsSequence() || node.size() != 4) fail(full, "expected a 4x4 matrix");
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      if (!node[r].IsSequence() || node[r].size() != 4) fail(full, "expected a 4x4 matrix");
      for (int c = 0; c < 4; ++c) m(r, c) = number(node[r][c], full);
    }
    Eigen::Isometry3d T;
    T.matrix() = m;
    return T;
  }

private:
  std::filesystem::path path_;
};

}  // namespace

void writeTruth(const SimTruth& truth, const std::filesystem::path& path) {
  const bool e2h = truth.setup == Setup::EyeToHand;
  YamlWriter y;
  y.comment("Ground truth of a simulated spherecal dataset (written by spherecal simulate).");
  y.comment("Lengths in mm whatever the dataset's units. Poses: TRUE flange poses (the CSV holds");
  y.comment("the REPORTED ones, with robot noise and gross errors).");
  y.integer("spherecal_truth", 1);
  y.text("setup", toString(truth.setup));
  y.text("units", "mm");
  y.text("preset", truth.preset);
  y.value("seed", std::to_string(truth.seed));
  y.begin("transform");
  y.text("parent", e2h ? "base" : "flange");
  y.text("child", "scanner");
  y.value("matrix", matrix(truth.T_true));
  y.end();
  y.value("sphere_center", yamlNumbers(truth.sphere_center), e2h ? "p_E" : "p_B");
  y.number("sphere_radius_true", truth.sphere_radius_true);
  y.number("sphere_radius_nominal", truth.sphere_radius_nominal);
  y.begin("samples");
  for (const SimTruth::Sample& s : truth.samples) {
    y.beginItem();
    y.text("scan", s.scan);
    y.text("role", toString(s.role));
    y.value("T_BE_true", matrix(s.T_BE_true));
    y.value("center_scanner", yamlNumbers(s.center_scanner));
    y.number("section_radius", s.section_radius);
    y.value("side", yamlQuoted(sideToString(s.side)));
    y.flag("gross_pose_error", s.gross_pose_error);
    y.end();
  }
  y.end();
  writeFileAtomic(path, y.str());
}

SimTruth readTruth(const std::filesystem::path& path) {
  const std::string text = readInputFile(path, "truth file", kMaxResultBytes, InputText::Yes);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path.string() + ": not valid YAML: " + escapeInput(e.msg));
  }
  const TruthReader r(path);
  if (r.number(r.get(root, "spherecal_truth", "spherecal_truth"), "spherecal_truth") != 1)
    r.fail("spherecal_truth", "unsupported version, expected 1");
  SimTruth t;
  const std::string what = path.string() + ": setup";
  t.setup = parseSetup(r.text(r.get(root, "setup", "setup"), "setup"), what);
  if (r.text(r.get(root, "units", "units"), "units") != "mm") r.fail("units", "expected mm");
  if (root["preset"]) t.preset = r.text(root["preset"], "preset");
  if (root["seed"]) t.seed = root["seed"].as<std::uint64_t>();
  t.T_true = r.pose(r.get(r.get(root, "transform", "transform"), "matrix", "transform.matrix"),
                    "transform.matrix");
  t.sphere_center = r.vector3(r.get(root, "sphere_center", "sphere_center"), "sphere_center");
  t.sphere_radius_true = r.number(r.get(root, "sphere_radius_true", "sphere_radius_true"),
                                  "sphere_radius_true");
  t.sphere_radius_nominal = r.number(r.get(root, "sphere_radius_nominal", "sphere_radius_nominal"),
                                     "sphere_radius_nominal");
  const YAML::Node samples = r.get(root, "samples", "samples");
  if (!samples.IsSequence()) r.fail("samples", "expected a list");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::string k = "samples[" + std::to_string(i) + "]";
    const YAML::Node n = samples[i];
    SimTruth::Sample s;
    s.scan = r.text(r.get(n, "scan", k + ".scan"), k + ".scan");
    s.role = parseRole(r.text(r.get(n, "role", k + ".role"), k + ".role"), path.string() + ": " + k + ".role");
    s.T_BE_true = r.pose(r.get(n, "T_BE_true", k + ".T_BE_true"), k + ".T_BE_true");
    s.center_scanner = r.vector3(r.get(n, "center_scanner", k + ".center_scanner"), k + ".center_scanner");
    s.section_radius = r.number(r.get(n, "section_radius", k + ".section_radius"), k + ".section_radius");
    s.side = parseSide(r.text(r.get(n, "side", k + ".side"), k + ".side"), path.string() + ": " + k + ".side", false);
    try {
      s.gross_pose_error = r.get(n, "gross_pose_error", k + ".gross_pose_error").as<bool>();
    } catch (const YAML::Exception&) {
      r.fail(k + ".gross_pose_error", "expected true or false");
    }
    t.samples.push_back(s);
  }
  return t;
}

void writeSimulatedDataset(const SimulatedDataset& sim, const std::filesystem::path& dir,
                           PoseConvention convention, PcdEncoding encoding, const std::string& units) {
  double to_file = 1.0;
  if (units == "m") {
    to_file = 1e-3;
  } else if (units != "mm") {
    throw InvalidInput("units: unknown unit " + quoteInput(units) + ", expected mm or m");
  }
  if (sim.profiles.size() != sim.dataset.samples.size())
    throw InvalidInput("writeSimulatedDataset: " + std::to_string(sim.profiles.size()) +
                       " profiles for " + std::to_string(sim.dataset.samples.size()) + " samples");
  std::error_code ec;
  std::filesystem::create_directories(dir / "scans", ec);
  if (ec) throw IoError((dir / "scans").string() + ": cannot create directory: " + ec.message());

  // Scans, then poses + manifest, then truth: a manifest only appears once its scans exist.
  for (std::size_t i = 0; i < sim.profiles.size(); ++i) {
    const std::filesystem::path path = dir / sim.dataset.samples[i].scan;
    if (sim.dataset.sensor == SensorKind::Cloud) {
      detail::writeDepthCloud(*sim.profiles[i], path, encoding, to_file);  // x y z
    } else if (to_file == 1.0) {
      writeProfile(*sim.profiles[i], path, encoding);
    } else {
      pcl::PointCloud<pcl::PointXYZI> scaled = *sim.profiles[i];
      for (pcl::PointXYZI& p : scaled.points) {
        p.x = static_cast<float>(p.x * to_file);
        p.y = static_cast<float>(p.y * to_file);
        p.z = static_cast<float>(p.z * to_file);
      }
      writeProfile(scaled, path, encoding);
    }
  }
  Dataset ds = sim.dataset;
  ds.units = units;
  ds.unit_scale = 1.0 / to_file;
  ds.convention = convention;
  ds.manifest_path = dir / "dataset.yaml";
  writeDatasetFiles(ds, ds.manifest_path, "poses.csv");
  writeTruth(sim.truth, dir / "truth.yaml");
}

}  // namespace spherecal
