// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file One laser profile from a PCD file (ascii, binary, binary_compressed).
#include <cstddef>
#include <filesystem>
#include <vector>
#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/error.h"

namespace spherecal {

struct Profile {
  /// Finite points only, in mm, scanner frame; intensity 0 when the file has none.
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud;
  std::size_t points_in_file = 0;  ///< width * height
  std::size_t skipped_nan = 0;     ///< non-finite points dropped
  bool has_intensity = false;
};

/// A well-formed profile file with no finite point: the scanner saw nothing (shadow, out of
/// range, a missed trigger). Callers that measure many scans take it as a rejected sample
/// (calibration/measure.h, loadScanProfile); every other InvalidInput is a bad file.
class EmptyProfile : public InvalidInput {
public:
  using InvalidInput::InvalidInput;
};

/// Load a profile; lengths multiplied by `unit_scale` (1000 for metres).
/// \throws IoError (missing/unreadable), EmptyProfile (no finite point) or InvalidInput (not
/// a PCD, truncated, no x or z field), naming the file; InvalidOption ("unit_scale") unless
/// unit_scale is finite and > 0. Only regular files of at most 256 MiB are read (docs/formats.md, "Limits").
Profile loadProfile(const std::filesystem::path& path, double unit_scale = 1.0);

/// The same, for the bytes of a PCD file already in memory (e.g. received from a scanner's
/// SDK); `shown` names it in messages. \throws InvalidInput naming `shown`.
Profile parseProfile(const std::string& bytes, const std::string& shown, double unit_scale = 1.0);

/// A 3D cloud of the sphere (a `sensor: cloud` dataset's scan, docs/formats.md): as
/// loadProfile, but y is kept and the file needs float fields x, y and z (other fields, e.g.
/// rgb, are ignored). Points with a non-finite coordinate are dropped and counted.
Profile loadCloud(const std::filesystem::path& path, double unit_scale = 1.0);
/// loadCloud for bytes in memory. \throws InvalidInput naming `shown`.
Profile parseCloud(const std::string& bytes, const std::string& shown, double unit_scale = 1.0);

/// A 3D cloud's y spread (5th to 95th percentile) against the larger of its x and z spreads:
/// a sphere seen by a depth camera spans y about as it spans x (ratio ~1); a laser profile's
/// y is 0, a constant such as an encoder position, noise or a small tilt of the plane, and is
/// ignored (formats.md): a tenth is a tilt of 5.7 deg, far above noise and far below a cloud.
/// Real clouds (lixiny's depth-camera sets, `realdata_clouds`, 2026-12-25): 0.99-1.17 over the
/// 50 cropped ones, 0.72-1.09 over 10 uncropped ones with their background.
inline constexpr double kCloudSpreadRatio = 0.1;

/// Whether points (x[i], y[i], z[i]; rows with a non-finite value skipped) leave the laser
/// plane: their y spread is at least kCloudSpreadRatio of their x or z spread (the rule of
/// `spherecal fit`'s cloud detection and of import's flat OpenCV lists).
bool ySpreadsOutOfPlane(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z);

enum class PcdEncoding { Ascii, Binary, BinaryCompressed };

/// Write atomically (temporary file renamed into place). \throws IoError.
template <typename PointT>
void writeProfile(const pcl::PointCloud<PointT>& cloud, const std::filesystem::path& path,
                  PcdEncoding encoding);

}  // namespace spherecal
