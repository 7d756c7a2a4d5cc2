// SPDX-License-Identifier: BSD-3-Clause
// Explicit instantiation of the spherecal filters for SPHERECAL_POINT_TYPES (one TU: PCL
// headers are expensive).
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include "spherecal/filters/arc_end_trim.h"
#include "spherecal/filters/arc_trim.h"
#include "spherecal/filters/impl/arc_end_trim.hpp"
#include "spherecal/filters/impl/arc_trim.hpp"
#include "spherecal/filters/impl/radius_band.hpp"
#include "spherecal/filters/radius_band.h"
#include "spherecal/types.h"

PCL_INSTANTIATE(ArcEndTrim, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(ArcTrim, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(RadiusBand, SPHERECAL_POINT_TYPES)
