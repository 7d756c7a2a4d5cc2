// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the Tukey circle segmentation for pcl::PointXYZI, for embedders.
// In an object of its own (never in a unity batch: lib/CMakeLists.txt), so that a program
// that does not segment PointXYZI clouds does not link it: SACSegmentation<PointXYZI>'s
// virtual initSACModel names every SAC model and method PCL has, and the executable, which
// compiles PCL's SAC templates in (tools/pcl_sample_consensus_code.cpp), then needs them
// for PointXYZ only.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"
#include "spherecal/sample_consensus/impl/sac_segmentation_tukey_circle.hpp"

PCL_INSTANTIATE(SACSegmentationTukeyCircle, (pcl::PointXYZI))
