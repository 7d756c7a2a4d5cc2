// SPDX-License-Identifier: BSD-3-Clause
// The 3D ellipse SAC model pcl::SACSegmentation can create, for pcl::PointXYZ: the
// other half of pcl_sample_consensus_code.cpp, on its own so that the two compile side by
// side (this one alone takes about 36 s of CPU, g++ 12 -O3).
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include <pcl/sample_consensus/impl/sac_model_ellipse3d.hpp>

PCL_INSTANTIATE(SampleConsensusModelEllipse3D, (pcl::PointXYZ))
