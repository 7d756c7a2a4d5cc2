// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the Tukey circle segmentation for SPHERECAL_POINT_TYPES.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"
#include "spherecal/sample_consensus/impl/sac_segmentation_tukey_circle.hpp"
#include "spherecal/types.h"

PCL_INSTANTIATE(SACSegmentationTukeyCircle, SPHERECAL_POINT_TYPES)
