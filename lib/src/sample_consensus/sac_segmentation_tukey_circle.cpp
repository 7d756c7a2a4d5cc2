// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the Tukey circle segmentation for pcl::PointXYZ, the point type the
// profile fit segments in (profile_stages.cpp). pcl::PointXYZI, the other of
// SPHERECAL_POINT_TYPES, is in sac_segmentation_tukey_circle_xyzi.cpp.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"
#include "spherecal/sample_consensus/impl/sac_segmentation_tukey_circle.hpp"
#include "spherecal/types.h"

PCL_INSTANTIATE(SACSegmentationTukeyCircle, (pcl::PointXYZ))
