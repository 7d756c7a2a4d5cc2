// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Apply a calibration: laser profiles (scanner frame) into the workpiece frame, i.e.
/// the flange for eye-to-hand (`T_BE^-1 T_BC p`) or the base for eye-in-hand (`T_BE T_EC p`).
/// The `apply` command, and the same transform for embedders on pcl::PointCloud<PointT>.
///
/// \code
///   spherecal::CalibrationResult cal = spherecal::readResult("cell.result.yaml");
///   // one profile, as it comes from the scanner, with the robot pose at its acquisition:
///   pcl::PointCloud<pcl::PointXYZI> in_flange = spherecal::transformProfile(profile, cal, T_BE);
///   // a whole dataset into one cloud with a per-point sample index:
///   auto cloud = spherecal::applyCalibration(cal, spherecal::loadDataset("d/dataset.yaml"));
///   spherecal::writeAppliedCloud(cloud, "d/cloud.pcd");
/// \endcode
///
/// The calibration's full `transform` is used, as solved: rigid for `best`, the affine 3x4
/// for the paper methods (their documented model) and models rigid+scale / affine; its 4x4
/// meets PCL here. Lengths in mm, as in CalibrationResult.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"

namespace spherecal {

/// A point of an applied dataset: position (mm, target frame), the profile's intensity (0
/// when the scan has none) and `sample`, the 0-based index of the profile's row in the
/// dataset (poses CSV data rows, in file order). PCD field names: x y z intensity sample.
struct EIGEN_ALIGN16 PointXYZIS {
  PCL_ADD_POINT4D;
  float intensity = 0.f;
  std::uint32_t sample = 0;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/// "flange" (eye-to-hand) or "base" (eye-in-hand): the frame apply() writes into.
std::string applyTargetFrame(Setup setup);

/// The map from scanner coordinates to the target frame for one robot pose:
/// eye-to-hand `T_BE^-1 * M` (M = T_BC), eye-in-hand `T_BE * M` (M = T_EC), as the 4x4 PCL
/// takes. `M` may be affine.
Eigen::Matrix4d scannerToTarget(Setup setup, const ScannerTransform& calibration,
                                const Eigen::Isometry3d& T_BE);

/// `profile` (scanner frame) mapped by `scanner_to_target` (in double), every other field
/// (intensity, ...) copied; header, width, height and is_dense kept; non-finite points stay
/// non-finite. \throws InvalidInput when the matrix is not finite or its last row is not
/// (0, 0, 0, 1).
template <typename PointT>
pcl::PointCloud<PointT> transformProfile(const pcl::PointCloud<PointT>& profile,
                                         const Eigen::Matrix4d& scanner_to_target);

/// Same, with the transform of `calibration` for the robot pose `T_BE` (scannerToTarget).
template <typename PointT>
pcl::PointCloud<PointT> transformProfile(const pcl::PointCloud<PointT>& profile,
                                         const CalibrationResult& calibration,
                                         const Eigen::Isometry3d& T_BE);

struct ApplyOptions {
  std::optional<Role> role;  ///< only samples of this role; all when empty
  /// Called before each profile (index among the selected ones, count, scan); may be empty.
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
};

/// Every selected profile of `dataset`, read from its PCD file, with its pose, into one
/// cloud (finite points only, is_dense, height 1). \throws InvalidInput when the setups of
/// calibration and dataset differ or no sample is selected; IoError / InvalidInput from
/// loading a profile (naming the file).
pcl::PointCloud<PointXYZIS> applyCalibration(const CalibrationResult& calibration,
                                             const Dataset& dataset,
                                             const ApplyOptions& options = {});
/// Same, with profiles from `source` (mm, scanner frame), e.g. in memory.
pcl::PointCloud<PointXYZIS> applyCalibration(const CalibrationResult& calibration,
                                             const Dataset& dataset, const ProfileSource& source,
                                             const ApplyOptions& options = {});

/// Write as binary PCD (readable by pcl_viewer), atomically. \throws IoError, InvalidInput
/// (empty cloud).
void writeAppliedCloud(const pcl::PointCloud<PointXYZIS>& cloud, const std::filesystem::path& path);

}  // namespace spherecal

POINT_CLOUD_REGISTER_POINT_STRUCT(spherecal::PointXYZIS,
                                  (float, x, x)(float, y, y)(float, z, z)(float, intensity, intensity)(
                                      std::uint32_t, sample, sample))

// The templates over the point type are defined here, for every type with x, y, z (they only
// copy or map points; the work is compiled in the library).
#include "spherecal/calibration/impl/apply.hpp"
