// SPDX-License-Identifier: BSD-3-Clause
// writeDatasetFiles: a manifest and its poses CSV per formats.md, in any pose convention;
// numbers through formatShortest, the manifest through YamlWriter.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/text.h"
#include "spherecal/io/yaml_writer.h"

namespace spherecal {

void writeDatasetFiles(const Dataset& dataset, const std::filesystem::path& manifest_path,
                       const std::string& poses_file_name) {
  const std::string where = manifest_path.string();
  // mm -> file units by division: 25.4 mm is written 0.0254 (the quotient correctly rounded),
  // where * 1e-3 wrote 0.025400000000000002 and read back 25.400000000000002.
  double per_file_unit = 1.0;
  if (dataset.units == "mm") {
    per_file_unit = 1.0;
  } else if (dataset.units == "m") {
    per_file_unit = 1000.0;
  } else {
    throw InvalidInput(where + ": units: unknown unit " + quoteInput(dataset.units) + ", expected mm or m");
  }
  if (!(dataset.sphere_radius > 0))
    throw InvalidInput(where + ": sphere.radius must be > 0, got " + formatShortest(dataset.sphere_radius));
  if (poses_file_name.empty()) throw InvalidInput(where + ": empty poses file name");

  bool any_side = false, all_side = true;
  for (const DatasetSample& s : dataset.samples) {
    any_side = any_side || s.side != kSideAuto;
    all_side = all_side && s.side != kSideAuto;
  }
  if (any_side && !all_side)
    throw InvalidInput(where + ": some samples have a side and others not; a side column " +
                       "must be given for every row");

  // A centres-only dataset states a covariance on every row or on none (one header).
  std::size_t with_covariance = 0;
  for (const DatasetSample& s : dataset.samples) with_covariance += s.centre_covariance_given ? 1 : 0;
  const bool centres = dataset.centres_only;
  const bool covariance = centres && with_covariance > 0;
  if (covariance && with_covariance != dataset.samples.size())
    throw InvalidInput(where + ": some centres state a covariance and others not; the columns cxx..czz " +
                       "must be given for every row");

  // Poses CSV first, so a manifest never points at a missing file.
  const std::vector<std::string> rot_cols = rotationColumns(dataset.convention);
  const bool side_column = !centres && all_side && !dataset.samples.empty();
  std::ostringstream csv;
  csv << (centres ? "name,x,y,z" : "scan,x,y,z");
  for (const std::string& col : rot_cols) csv << ',' << col;
  if (centres) csv << ",cx,cy,cz";
  if (covariance) csv << ",cxx,cxy,cxz,cyy,cyz,czz";
  csv << ",role";
  if (side_column) csv << ",side";
  csv << '\n';
  for (const DatasetSample& s : dataset.samples) {
    std::vector<double> pose = s.pose_values;
    if (pose.empty()) {
      const Eigen::Vector3d t = s.T_BE.translation() / per_file_unit;
      pose = {t.x(), t.y(), t.z()};
      for (double v : rotationToValues(dataset.convention, s.T_BE.linear())) pose.push_back(v);
    } else if (pose.size() != 3 + rot_cols.size()) {
      throw InvalidInput(where + ": " + s.scan + ": " + std::to_string(pose.size()) + " pose values, expected " +
                         std::to_string(3 + rot_cols.size()) + " (x, y, z and convention " +
                         toString(dataset.convention) + "'s columns)");
    }
    csv << csvField(s.scan);
    for (double v : pose) csv << ',' << formatShortest(v);
    if (centres) {
      const Eigen::Vector3d c = s.centre / per_file_unit;
      csv << ',' << formatShortest(c.x()) << ',' << formatShortest(c.y()) << ',' << formatShortest(c.z());
    }
    if (covariance) {
      const Eigen::Matrix3d& c = s.centre_covariance;
      for (const double v : {c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2)})
        csv << ',' << formatShortest(v / per_file_unit / per_file_unit);
    }
    csv << ',' << toString(s.role);
    if (side_column) csv << ',' << sideToString(s.side);
    csv << '\n';
  }
  const std::filesystem::path poses_path = manifest_path.parent_path() / poses_file_name;
  writeFileAtomic(poses_path, csv.str());

  YamlWriter y;
  y.integer("spherecal_dataset", 1);
  y.text("setup", toString(dataset.setup));
  y.text("units", dataset.units);
  y.begin("sphere");
  y.number("radius", dataset.sphere_radius / per_file_unit);
  if (dataset.sphere_center) y.value("center", yamlNumbers(Eigen::Vector3d(*dataset.sphere_center / per_file_unit)));
  y.end();
  if (!centres) y.text("center_side", sideToString(dataset.center_side));  // a centre's cy is its side
  if (dataset.sensor != SensorKind::Profile) y.text("sensor", toString(dataset.sensor));
  if (dataset.section_band_given)  // a band the dataset was planned for (plan): calibrate keeps to it
    y.value("section_band", yamlNumbers(std::vector<double>{dataset.section_band_low, dataset.section_band_high}));
  if (dataset.scanner)
    y.value("scanner", YamlFlowMap()
                           .number("bow", dataset.scanner->bow_mm / per_file_unit)
                           .number("fov_x", dataset.scanner->fov_x_mm / per_file_unit)
                           .str());
  if (dataset.acquired) y.text("acquired", *dataset.acquired);
  y.begin("poses");
  y.text("file", poses_file_name);
  y.text("convention", toString(dataset.convention));
  if (!dataset.pose_tool.empty()) y.text("tool", dataset.pose_tool);
  if (!dataset.pose_frame.empty()) y.text("frame", dataset.pose_frame);
  y.end();
  writeFileAtomic(manifest_path, y.str());
}

}  // namespace spherecal
