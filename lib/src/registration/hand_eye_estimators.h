// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The paired-point estimators the hand-eye solves go through (internal; hand_eye_solver.h).
//
// Where the hand-eye solve is a paired-point problem: with p fixed (given, or estimated
// first), q_i = A_i p + b_i is known and X maps c_i (scanner) onto q_i (robot), which is
// what these estimators fit: paper-baseline and paper (eq. 9-13) entirely, and best's
// closed-form start when p is given. Not expressible: the start with p unknown (the target
// depends on the unknown p; closedForm solves R, t and p jointly) and the LM refinement
// (whitened, anisotropic residuals). Only the estimators' double-precision value API
// (estimate / estimateReweighted on Eigen::Matrix3Xd, which their PCL overrides forward to)
// is used: robot-frame centres (~1500 mm) in float point storage would lose ~1e-4 mm, so
// the point types here are nominal and never hold data.
#include <pcl/point_types.h>

#include "spherecal/registration/transformation_estimation_paired.h"

namespace spherecal::detail {

using AffineEstimator = TransformationEstimationAffine<pcl::PointXYZ, pcl::PointXYZ, double>;
using ReweightedEstimator =
    TransformationEstimationReweighted<pcl::PointXYZ, pcl::PointXYZ, double>;
using WeightedRigidEstimator =
    TransformationEstimationWeightedRigid<pcl::PointXYZ, pcl::PointXYZ, double>;

}  // namespace spherecal::detail
