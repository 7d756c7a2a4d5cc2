// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the cell_io room: what import.cpp (pairing, clouds, the dataset written) and
// import_frames.cpp (each position's tool and frame, kept or removed) share.
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/StdVector>

#include "spherecal/cell_io/import.h"

namespace spherecal::cell_io::detail {

using Poses = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

struct ResolvedFrames {
  Poses poses;  ///< per selected target: what the dataset holds (file units)
  std::vector<bool> as_written;  ///< per selected target: no frame applied, poses[i] == its pose()
  std::string tool, frame;
  std::vector<std::string> removed;
};

/// "tool / frame: n positions (a, b, ...)", one line per tool and frame found in `targets`.
std::vector<std::string> framesFound(const std::vector<RobotTarget>& targets);

/// The poses of the targets `which` of `program` with their tools and frames removed as
/// `o` says (given numbers, named frames, the program's or `config`'s definitions), or kept;
/// throws InvalidInput where the positions' frames cannot be made one.
ResolvedFrames resolveFrames(const RobotProgram& program, const RobotProgram* config, const ImportOptions& o,
                             PoseConvention convention, const std::vector<std::size_t>& which,
                             const std::string& shown);

}  // namespace spherecal::cell_io::detail
