// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the Tukey sphere model for SPHERECAL_POINT_TYPES.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"
#include "spherecal/sample_consensus/impl/sac_model_tukey_sphere.hpp"
#include "spherecal/types.h"

PCL_INSTANTIATE(SampleConsensusModelTukeySphere, SPHERECAL_POINT_TYPES)
