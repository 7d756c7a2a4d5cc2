// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiations of the PCL-shaped paired-point estimators: source and target over
// SPHERECAL_POINT_TYPES, Scalar float (PCL's default) and double.
#include "spherecal/registration/transformation_estimation_paired.h"

#include <pcl/point_types.h>

#include <pcl/impl/instantiate.hpp>

#include "spherecal/registration/impl/transformation_estimation_paired.hpp"
#include "spherecal/types.h"

#define SPHERECAL_SCALARS (float)(double)

PCL_INSTANTIATE_PRODUCT(TransformationEstimationPaired,
                        (SPHERECAL_POINT_TYPES)(SPHERECAL_POINT_TYPES)(SPHERECAL_SCALARS))
PCL_INSTANTIATE_PRODUCT(TransformationEstimationAffine,
                        (SPHERECAL_POINT_TYPES)(SPHERECAL_POINT_TYPES)(SPHERECAL_SCALARS))
PCL_INSTANTIATE_PRODUCT(TransformationEstimationWeightedRigid,
                        (SPHERECAL_POINT_TYPES)(SPHERECAL_POINT_TYPES)(SPHERECAL_SCALARS))
PCL_INSTANTIATE_PRODUCT(TransformationEstimationReweighted,
                        (SPHERECAL_POINT_TYPES)(SPHERECAL_POINT_TYPES)(SPHERECAL_SCALARS))
