// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Private to io: what the manifest's reader (dataset.cpp) shares with the poses CSV's
/// reader (dataset_poses.cpp).
#include <filesystem>
#include <string>

#include "spherecal/io/dataset.h"

namespace spherecal {
namespace dataset_detail {

/// Strict number: the whole text is a finite decimal number. Returns false otherwise;
/// `not_finite` tells a NaN/inf spelling from garbage.
bool parseNumber(const std::string& text, double& value, bool& not_finite);

/// Reads the poses CSV `poses_file` (relative to `manifest_dir`, named in messages as
/// poses.file of `shown_manifest`) into `ds.samples`, with `ds.poses_path` and
/// `ds.centres_only`; the manifest's units, convention and centre side are read first.
/// \throws InvalidInput naming the row and column, IoError when the file is missing.
void loadPoses(Dataset& ds, const std::filesystem::path& manifest_dir, const std::string& shown_manifest,
               const std::string& poses_file);

}  // namespace dataset_detail
}  // namespace spherecal
