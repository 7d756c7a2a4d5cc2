// SPDX-License-Identifier: BSD-3-Clause
// The executable's own copy of the PCL templates the library derives from, so that it starts
// like a Unix tool. The library's classes are PCL's (SACSegmentationTukeyCircle is a
// pcl::SACSegmentation, ArcEndTrim a pcl::FilterIndices), and Debian's PCL compiles these
// templates into libpcl_segmentation and libpcl_filters, which load libpcl_features,
// libpcl_sample_consensus, search, kdtree, octree and ml: about 190,000 symbol relocations,
// most of the executable's start-up. Instantiated here from PCL's own impl headers (PCLBase
// and FilterIndices for SPHERECAL_POINT_TYPES; the segmentation and clustering for
// pcl::PointXYZ, the one type the executable segments in), the executable links none of them
// (-Wl,--as-needed, tools/CMakeLists.txt); the code is the same, so are the results. The library and its
// embedders are unchanged: they keep linking PCL's libraries.
//
// SACSegmentation::initSACModel / initSAC name every model and method a plain
// SACSegmentation can run; those are in pcl_sample_consensus_code.cpp and
// pcl_sample_consensus_ellipse_code.cpp.
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include <pcl/impl/pcl_base.hpp>
#include <pcl/filters/impl/filter_indices.hpp>
#include <pcl/segmentation/impl/sac_segmentation.hpp>
#include <pcl/segmentation/impl/extract_clusters.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/search.hpp>
#include <pcl/search/impl/organized.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>

#include "spherecal/types.h"

// PCLBase too: every PCL library exports it, and the linker would take it from the first
// one on the command line (libpcl_segmentation), keeping that one loaded.
PCL_INSTANTIATE(PCLBase, SPHERECAL_POINT_TYPES)
// SACSegmentation for pcl::PointXYZ only: the library's PointXYZI segmentation is an object of
// its own (lib/src/sample_consensus/sac_segmentation_tukey_circle_xyzi.cpp) the executable
// does not link.
PCL_INSTANTIATE(SACSegmentation, (pcl::PointXYZ))
PCL_INSTANTIATE(FilterIndices, SPHERECAL_POINT_TYPES)
// fitCloud's clustering (calibration/cloud_fit.h): Euclidean clusters over a k-d tree.
PCL_INSTANTIATE(EuclideanClusterExtraction, (pcl::PointXYZ))
PCL_INSTANTIATE(extractEuclideanClusters, (pcl::PointXYZ))
PCL_INSTANTIATE(Search, (pcl::PointXYZ))
PCL_INSTANTIATE(KdTree, (pcl::PointXYZ))
PCL_INSTANTIATE(KdTreeFLANN, (pcl::PointXYZ))
PCL_INSTANTIATE(OrganizedNeighbor, (pcl::PointXYZ))
