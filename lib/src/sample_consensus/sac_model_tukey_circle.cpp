// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the Tukey circle model for SPHERECAL_POINT_TYPES.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/sample_consensus/sac_model_tukey_circle.h"
#include "spherecal/sample_consensus/impl/sac_model_tukey_circle.hpp"
#include "spherecal/types.h"

PCL_INSTANTIATE(SampleConsensusModelTukeyCircle, SPHERECAL_POINT_TYPES)
