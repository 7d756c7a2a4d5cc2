// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file PCD files written without PCL's io library.
///
/// The bytes are those `pcl::PCDWriter` (PCL 1.13) writes for the same cloud: header,
/// ascii values at the given precision, binary records, binary_compressed planes through the
/// same LZF encoder (spherecal/io/lzf.h); test `PcdWriter.*MatchesPcl` compares them. Any
/// point type registered with POINT_CLOUD_REGISTER_POINT_STRUCT works. Reading and writing
/// PCD here keeps libpcl_io, and the VTK it loads, out of the spherecal executable.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <pcl/PCLPointField.h>
#include <pcl/common/io.h>
#include <pcl/point_cloud.h>

#include "spherecal/io/atomic_file.h"
#include "spherecal/io/profile.h"

namespace spherecal {
namespace detail {

/// A cloud as the writer sees it: the fields of its point type and its records.
struct PcdCloudView {
  std::vector<pcl::PCLPointField> fields;  ///< pcl::getFields<PointT>(), "_" padding included
  const unsigned char* points = nullptr;   ///< first record
  std::size_t point_step = 0;              ///< bytes from one record to the next
  std::size_t size = 0;                    ///< records
  std::uint32_t width = 0, height = 0;
  Eigen::Vector4f sensor_origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf sensor_orientation = Eigen::Quaternionf::Identity();
};

/// The file's bytes. \throws IoError naming `shown` when the body cannot be encoded
/// (binary_compressed above 2^32 / 1.5 bytes, or an LZF failure, as PCL refuses them).
std::string pcdFileBytes(const PcdCloudView& cloud, PcdEncoding encoding, int ascii_precision,
                         const std::string& shown);

}  // namespace detail

/// The bytes of the PCD v0.7 file `pcl::PCDWriter` writes for `cloud` (writeASCII with
/// `ascii_precision`, writeBinary, writeBinaryCompressed). \throws IoError naming `shown`.
template <typename PointT>
std::string pcdFileBytes(const pcl::PointCloud<PointT>& cloud, PcdEncoding encoding,
                         int ascii_precision = 9, const std::string& shown = "PCD") {
  detail::PcdCloudView view;
  view.fields = pcl::getFields<PointT>();
  view.points = reinterpret_cast<const unsigned char*>(cloud.points.data());
  view.point_step = sizeof(PointT);
  view.size = cloud.size();
  view.width = cloud.width;
  view.height = cloud.height;
  view.sensor_origin = cloud.sensor_origin_;
  view.sensor_orientation = cloud.sensor_orientation_;
  return detail::pcdFileBytes(view, encoding, ascii_precision, shown);
}

/// Write `cloud` as a PCD file atomically (a temporary file renamed into place, mode 0644),
/// ascii at 9 significant digits (a float survives the text round trip). \throws IoError.
template <typename PointT>
void writePcd(const pcl::PointCloud<PointT>& cloud, const std::filesystem::path& path, PcdEncoding encoding) {
  writeFileAtomic(path, pcdFileBytes(cloud, encoding, 9, path.string()));
}

}  // namespace spherecal
