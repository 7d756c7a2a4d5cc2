// SPDX-License-Identifier: BSD-3-Clause
// The SAC methods and models pcl::SACSegmentation can create, for pcl::PointXYZ (the one point
// type the executable segments in: profile_stages.cpp, cloud_fit.cpp), compiled into the
// executable so that it does not load libpcl_sample_consensus (see pcl_segmentation_code.cpp).
// The 3D ellipse is in pcl_sample_consensus_ellipse_code.cpp, so that the two compile side by
// side: 27 s and 36 s of CPU (g++ 12 -O3, 2026-12-24 at PointXYZ alone; for PointXYZ and
// PointXYZI they took 33 s and 42 s).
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

PCL_INSTANTIATE(LeastMedianSquares, (pcl::PointXYZ))
PCL_INSTANTIATE(MaximumLikelihoodSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(MEstimatorSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(ProgressiveSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(RandomSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(RandomizedMEstimatorSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(RandomizedRandomSampleConsensus, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelCircle2D, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelCircle3D, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelLine, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelParallelLine, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelParallelPlane, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelPerpendicularPlane, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelPlane, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelSphere, (pcl::PointXYZ))
PCL_INSTANTIATE(SampleConsensusModelStick, (pcl::PointXYZ))
