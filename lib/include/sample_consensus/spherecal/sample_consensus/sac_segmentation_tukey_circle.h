// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file pcl::SACSegmentation running SampleConsensusModelTukeyCircle: PCL's segmentation
/// front end (any SAC method, threshold, radius limits, iterations, probability) with our
/// circle model and, on setOptimizeCoefficients(true), its Tukey IRLS refinement.
#include <string>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/memory.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "spherecal/types.h"  // SPHERECAL_REQUIRE_PRECOMPILED_POINT
#include "spherecal/geometry/circle_fit.h"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"

namespace spherecal {

/// SACSegmentationTukeyCircle: pcl::SACSegmentation whose model is always
/// SampleConsensusModelTukeyCircle, a circle in a coordinate plane of the points (by default
/// the laser plane XOZ).
///
/// segment() fills `coefficients.values` with (x_c, z_c, r): the centre along the first and
/// second plane axis and the radius, in the points' units (pcl::SACMODEL_CIRCLE2D's layout,
/// with (x, y) replaced by the configured axes), and `inliers.indices` with the points within
/// the distance threshold of that circle (indices into the input cloud).
///
/// What the base class's parameters do here:
/// - setMethodType: SAC_RANSAC, SAC_LMEDS, SAC_MSAC, SAC_RRANSAC, SAC_RMSAC, SAC_MLESAC or
///   SAC_PROSAC (PROSAC takes the indices as ranked best first; RRANSAC and RMSAC drop a
///   model unless a random 10 % of the points are all inliers, so they suit only profiles
///   already cut to the sphere). PCL would run RANSAC for any other value; segment() throws.
/// - setModelType: the model is fixed; the type is pcl::SACMODEL_CIRCLE2D from construction
///   (what the model's getModelType() reports) and segment() throws for any other value.
/// - setDistanceThreshold (required, > 0), setRadiusLimits, setMaxIterations (default 50,
///   -1 keeps the method's own), setProbability, setSamplesMaxDist, setNumberOfThreads and
///   setIndices act as for PCL's models; setAxis and setEpsAngle have no effect (no axis
///   constraint in this model).
/// - setOptimizeCoefficients(true) (the default) refines the sample model with the Tukey
///   IRLS of Liu 2021 eq. (6)-(8) (setFitOptions) over its inliers, as PCL does, and then
///   once more over the refined circle's inliers (a poor sample model's inliers miss the
///   arc's ends; after the second pass the methods agree to ~0.1 sigma), and returns the
///   inliers of the final circle. A refined circle outside the radius limits is not taken:
///   the sample model and its inliers are returned, as without refinement.
///   getDiagnostics() says whether the refinement was taken, and why not.
///
/// Results: fewer than 3 points (after setIndices), or no valid sample model (all points
/// collinear or coincident, every circle outside the radius limits), give PCL's empty result:
/// no inliers, no coefficients (when a method ran, PCL logs that it found none). A wrong
/// configuration throws InvalidOption, whose field() names the setter of the wrong value.
///
/// \code
///   spherecal::SACSegmentationTukeyCircle<pcl::PointXYZ> seg;
///   seg.setInputCloud(profile);          // one laser profile, y = 0
///   seg.setMethodType(pcl::SAC_MSAC);
///   seg.setDistanceThreshold(0.05);      // mm
///   seg.setRadiusLimits(1.0, 15.0);      // at most the sphere's radius
///   seg.setMaxIterations(1000);
///   pcl::PointIndices inliers;
///   pcl::ModelCoefficients circle;       // (x_c, z_c, r)
///   seg.segment(inliers, circle);
///   if (circle.values.empty()) { /* no circle in this profile */ }
/// \endcode
///
/// Thread safety: as PCL's segmentation classes (one object per thread).
template <typename PointT>
class SACSegmentationTukeyCircle : public pcl::SACSegmentation<PointT> {
public:
  SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT);
  using Base = pcl::SACSegmentation<PointT>;
  using PointCloud = typename Base::PointCloud;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;
  using Model = SampleConsensusModelTukeyCircle<PointT>;
  using Ptr = pcl::shared_ptr<SACSegmentationTukeyCircle<PointT>>;
  using ConstPtr = pcl::shared_ptr<const SACSegmentationTukeyCircle<PointT>>;

  /// \param random as for pcl::SACSegmentation: seed the model's sampler from the clock
  ///   (true) or with PCL's fixed seed (false: the same input gives the same result).
  explicit SACSegmentationTukeyCircle(bool random = false);

  /// Plane axes as indices into (x, y, z), as SampleConsensusModelTukeyCircle::setAxes:
  /// default (0, 2). \throws InvalidOption ("setAxes") unless 0 <= a, b <= 2 and a != b.
  void setAxes(int first, int second);
  int getFirstAxis() const { return axis_a_; }
  int getSecondAxis() const { return axis_b_; }

  /// Options of the refinement (weight kind, tuning c in tau = c sigma, geometric stage,
  /// iterations), as SampleConsensusModelTukeyCircle::setFitOptions. \throws
  /// InvalidOption naming the field for tuning <= 0, max_iterations < 0 or tolerance <= 0.
  void setFitOptions(const CircleFitOptions& options);
  const CircleFitOptions& getFitOptions() const { return fit_options_; }

  /// How many refinement passes setOptimizeCoefficients(true) runs: 2 (the default: PCL's
  /// pass over the sample model's inliers, then one over the refined circle's, see below)
  /// or 1 (PCL's pass alone, as pcl::SACSegmentation does; what fitProfile uses, which
  /// refits on a wider band itself). \throws InvalidOption ("setRefinementPasses") unless 1 or 2.
  void setRefinementPasses(int passes);
  int getRefinementPasses() const { return refinement_passes_; }

  /// The refinement of the last segment() call: `optimized` false with the reason when the
  /// sample model was kept (refinement off, no circle found, the fit failed, or it left the
  /// radius limits); `fit` is the last pass's (weights in the order of its input inliers).
  const TukeyCircleDiagnostics& getDiagnostics() const { return diagnostics_; }

  /// \throws InvalidOption, field() the setter, for no input cloud, an index outside it, a model type
  ///   other than pcl::SACMODEL_CIRCLE2D, an unknown method type, a threshold that is not
  ///   positive and finite, radius limits with min > max or NaN, a probability outside
  ///   (0, 1], or max_iterations < 1 other than -1.
  void segment(pcl::PointIndices& inliers, pcl::ModelCoefficients& coefficients) override;

protected:
  using Base::fake_indices_;
  using Base::indices_;
  using Base::input_;
  using Base::max_iterations_;
  using Base::method_type_;
  using Base::model_;
  using Base::model_type_;
  using Base::optimize_coefficients_;
  using Base::probability_;
  using Base::radius_max_;
  using Base::radius_min_;
  using Base::random_;
  using Base::sac_;
  using Base::threshold_;

  /// Builds the Tukey circle model on the input and indices with the radius limits, axes and
  /// fit options (PCL's own initSACModel sets radius limits only when both differ from the
  /// model's defaults).
  bool initSACModel(const int model_type) override;
  std::string getClassName() const override { return "SACSegmentationTukeyCircle"; }

private:
  void validate() const;

  int axis_a_ = 0, axis_b_ = 2;
  int refinement_passes_ = 2;
  CircleFitOptions fit_options_{};
  TukeyCircleDiagnostics diagnostics_{};
};

}  // namespace spherecal

#ifdef PCL_NO_PRECOMPILE
#include "spherecal/sample_consensus/impl/sac_segmentation_tukey_circle.hpp"
#endif
