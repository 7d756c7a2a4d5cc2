// SPDX-License-Identifier: BSD-3-Clause
// The SAC methods and models pcl::SACSegmentation can create, for SPHERECAL_POINT_TYPES,
// compiled into the executable so that it does not load libpcl_sample_consensus (see
// pcl_segmentation_code.cpp). The 3D ellipse is in pcl_sample_consensus_ellipse_code.cpp:
// as one file these took 70 s of CPU to compile, the longest of the build (2026-12-24,
// g++ 12 -O3), and as two of about 35 s each they compile side by side.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include <pcl/sample_consensus/impl/lmeds.hpp>
#include <pcl/sample_consensus/impl/mlesac.hpp>
#include <pcl/sample_consensus/impl/msac.hpp>
#include <pcl/sample_consensus/impl/prosac.hpp>
#include <pcl/sample_consensus/impl/ransac.hpp>
#include <pcl/sample_consensus/impl/rmsac.hpp>
#include <pcl/sample_consensus/impl/rransac.hpp>
#include <pcl/sample_consensus/impl/sac_model_circle.hpp>
#include <pcl/sample_consensus/impl/sac_model_circle3d.hpp>
#include <pcl/sample_consensus/impl/sac_model_line.hpp>
#include <pcl/sample_consensus/impl/sac_model_parallel_line.hpp>
#include <pcl/sample_consensus/impl/sac_model_parallel_plane.hpp>
#include <pcl/sample_consensus/impl/sac_model_perpendicular_plane.hpp>
#include <pcl/sample_consensus/impl/sac_model_plane.hpp>
#include <pcl/sample_consensus/impl/sac_model_sphere.hpp>
#include <pcl/sample_consensus/impl/sac_model_stick.hpp>

#include "spherecal/types.h"

PCL_INSTANTIATE(LeastMedianSquares, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(MaximumLikelihoodSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(MEstimatorSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(ProgressiveSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(RandomSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(RandomizedMEstimatorSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(RandomizedRandomSampleConsensus, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelCircle2D, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelCircle3D, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelLine, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelParallelLine, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelParallelPlane, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelPerpendicularPlane, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelPlane, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelSphere, SPHERECAL_POINT_TYPES)
PCL_INSTANTIATE(SampleConsensusModelStick, SPHERECAL_POINT_TYPES)
