// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <string>

#include "spherecal/calibration/apply.h"
#include "spherecal/error.h"

namespace spherecal {

template <typename PointT>
pcl::PointCloud<PointT> transformProfile(const pcl::PointCloud<PointT>& profile,
                                         const Eigen::Matrix4d& scanner_to_target) {
  if (!scanner_to_target.allFinite())
    throw InvalidInput("transformProfile: the transform has non-finite entries");
  if (scanner_to_target.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw InvalidInput("transformProfile: the transform's last row is not (0, 0, 0, 1)");
  const Eigen::Matrix3d A = scanner_to_target.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = scanner_to_target.topRightCorner<3, 1>();
  pcl::PointCloud<PointT> out = profile;  // header, size, organisation, other fields
  for (PointT& p : out.points) {
    const Eigen::Vector3d q = A * Eigen::Vector3d(p.x, p.y, p.z) + t;
    p.x = static_cast<float>(q.x());
    p.y = static_cast<float>(q.y());
    p.z = static_cast<float>(q.z());
  }
  return out;
}

template <typename PointT>
pcl::PointCloud<PointT> transformProfile(const pcl::PointCloud<PointT>& profile,
                                         const CalibrationResult& calibration,
                                         const Eigen::Isometry3d& T_BE) {
  return transformProfile(profile, scannerToTarget(calibration.setup, calibration.transform, T_BE));
}

}  // namespace spherecal
