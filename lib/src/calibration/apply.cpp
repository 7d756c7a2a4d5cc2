// SPDX-License-Identifier: BSD-3-Clause
#include <pcl/point_types.h>

#include "spherecal/calibration/apply.h"
#include "spherecal/calibration/impl/apply.hpp"

#include <cmath>

#include <pcl/memory.h>

#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/io/pcd_writer.h"
#include "spherecal/io/profile.h"

namespace spherecal {

std::string applyTargetFrame(Setup setup) {
  return setup == Setup::EyeToHand ? "flange" : "base";
}

Eigen::Matrix4d scannerToTarget(Setup setup, const ScannerTransform& calibration,
                                const Eigen::Isometry3d& T_BE) {
  // eye-to-hand: T_BC c = T_BE p_E, so flange coordinates are T_BE^-1 T_BC c;
  // eye-in-hand: base coordinates are T_BE T_EC c (formats.md, "Frames and the two setups").
  if (setup == Setup::EyeToHand) return T_BE.inverse(Eigen::Isometry).matrix() * calibration.matrix();
  return T_BE.matrix() * calibration.matrix();
}

pcl::PointCloud<PointXYZIS> applyCalibration(const CalibrationResult& calibration,
                                             const Dataset& dataset, const ProfileSource& source,
                                             const ApplyOptions& options) {
  requireMatchingSetup(calibration, dataset);
  requireUsableCalibration(calibration, "the calibration");  // the CLI checks it first, naming its file
  std::vector<std::size_t> selected;
  for (std::size_t i = 0; i < dataset.samples.size(); ++i)
    if (!options.role || dataset.samples[i].role == *options.role) selected.push_back(i);
  if (selected.empty())
    throw InvalidInput(dataset.manifest_path.string() + ": no sample" +
                       (options.role ? " with role " + toString(*options.role) : std::string()) +
                       " to apply");

  pcl::PointCloud<PointXYZIS> cloud;
  for (std::size_t k = 0; k < selected.size(); ++k) {
    const std::size_t i = selected[k];
    const DatasetSample& sample = dataset.samples[i];
    if (options.progress) options.progress(k, selected.size(), sample.scan);
    const pcl::PointCloud<pcl::PointXYZI>::ConstPtr profile = source(i);
    if (!profile)
      throw InvalidInput("apply: the profile source gave no cloud (a null pointer) for sample " + std::to_string(i) +
                         " (" + quoteInput(sample.scan) + ")");
    const pcl::PointCloud<pcl::PointXYZI> moved =
        transformProfile(*profile, scannerToTarget(calibration.setup, calibration.transform, sample.T_BE));
    // No reserve per sample: reserving size + moved.size() each time defeated the vector's
    // geometric growth, so every sample copied the cloud again (999 samples: 20 s).
    for (const pcl::PointXYZI& p : moved.points) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      PointXYZIS q;
      q.x = p.x;
      q.y = p.y;
      q.z = p.z;
      q.intensity = p.intensity;
      q.sample = static_cast<std::uint32_t>(i);
      cloud.push_back(q);
    }
  }
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = true;
  return cloud;
}

pcl::PointCloud<PointXYZIS> applyCalibration(const CalibrationResult& calibration,
                                             const Dataset& dataset, const ApplyOptions& options) {
  // A scan without a finite point adds no point (calibrate rejects its sample). A
  // centres-only dataset has no scans: each measured centre is its sample's one point, so
  // the cloud shows the centres in the target frame (for the setup's fixed sphere: one
  // cluster whose spread is the residuals).
  const ProfileSource from_files = [&dataset](std::size_t i) {
    // A 3D cloud keeps its y (loadScan by the dataset's sensor); a profile's y is ignored.
    if (!dataset.centres_only) return loadScan(dataset.samples[i].scan_path, dataset.unit_scale, dataset.sensor).cloud;
    auto centre = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
    pcl::PointXYZI p;
    p.getVector3fMap() = dataset.samples[i].centre.cast<float>();
    p.intensity = 0.f;
    centre->push_back(p);
    return pcl::PointCloud<pcl::PointXYZI>::ConstPtr(centre);
  };
  return applyCalibration(calibration, dataset, from_files, options);
}

void writeAppliedCloud(const pcl::PointCloud<PointXYZIS>& cloud, const std::filesystem::path& path) {
  if (cloud.empty()) throw InvalidInput(path.string() + ": no point to write");
  writePcd(cloud, path, PcdEncoding::Binary);  // the bytes pcl::PCDWriter::writeBinary writes
}

}  // namespace spherecal
