// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <cmath>
#include <sstream>
#include <string>
#include <utility>

#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>

#include "spherecal/error.h"
#include "spherecal/sample_consensus/sac_segmentation_tukey_circle.h"

namespace spherecal {

template <typename PointT>
SACSegmentationTukeyCircle<PointT>::SACSegmentationTukeyCircle(bool random) : Base(random) {
  model_type_ = pcl::SACMODEL_CIRCLE2D;
}

// The model's setters are the one place these values are checked: a throwaway model on an
// empty cloud validates them.
template <typename PointT>
void SACSegmentationTukeyCircle<PointT>::setAxes(int first, int second) {
  Model(pcl::make_shared<PointCloud>()).setAxes(first, second);
  axis_a_ = first;
  axis_b_ = second;
}

template <typename PointT>
void SACSegmentationTukeyCircle<PointT>::setFitOptions(const CircleFitOptions& options) {
  Model(pcl::make_shared<PointCloud>()).setFitOptions(options);
  fit_options_ = options;
}

template <typename PointT>
void SACSegmentationTukeyCircle<PointT>::validate() const {
  // field(): the setter that set the value.
  const auto fail = [](const char* setter, std::ostream& what) {
    throw InvalidOption(setter,
                        "SACSegmentationTukeyCircle::segment: " + static_cast<std::ostringstream&>(what).str());
  };
  std::ostringstream m;
  if (!input_) fail("setInputCloud", m << "no input cloud (setInputCloud)");
  if (model_type_ != pcl::SACMODEL_CIRCLE2D)
    fail("setModelType", m << "model type " << model_type_ << ", expected pcl::SACMODEL_CIRCLE2D ("
           << pcl::SACMODEL_CIRCLE2D << "): the model is always the Tukey circle (setModelType)");
  switch (method_type_) {
    case pcl::SAC_RANSAC:
    case pcl::SAC_LMEDS:
    case pcl::SAC_MSAC:
    case pcl::SAC_RRANSAC:
    case pcl::SAC_RMSAC:
    case pcl::SAC_MLESAC:
    case pcl::SAC_PROSAC:
      break;
    default:
      fail("setMethodType", m << "method type " << method_type_ << ", expected one of pcl::SAC_RANSAC ("
             << pcl::SAC_RANSAC << ") .. pcl::SAC_PROSAC (" << pcl::SAC_PROSAC << ") (setMethodType)");
  }
  if (!(threshold_ > 0) || !std::isfinite(threshold_))
    fail("setDistanceThreshold", m << "distance threshold " << threshold_
           << ", expected > 0 and finite (setDistanceThreshold)");
  if (std::isnan(radius_min_) || std::isnan(radius_max_) || radius_min_ > radius_max_)
    fail("setRadiusLimits", m << "radius limits [" << radius_min_ << ", " << radius_max_
           << "], expected min <= max (setRadiusLimits)");
  if (!(probability_ > 0 && probability_ <= 1))
    fail("setProbability", m << "probability " << probability_ << ", expected in (0, 1] (setProbability)");
  if (max_iterations_ < 1 && max_iterations_ != -1)
    fail("setMaxIterations", m << "max iterations " << max_iterations_
           << ", expected >= 1, or -1 for the method's default (setMaxIterations)");
  if (indices_ && !fake_indices_) {
    const auto n = static_cast<pcl::index_t>(input_->size());
    for (std::size_t i = 0; i < indices_->size(); ++i)
      if ((*indices_)[i] < 0 || (*indices_)[i] >= n)
        fail("setIndices", m << "index " << (*indices_)[i] << " at position " << i
               << " of setIndices is outside the cloud of " << n << " points");
  }
}

namespace detail {
constexpr std::size_t kCircleSampleSize = 3;
}  // namespace detail

template <typename PointT>
void SACSegmentationTukeyCircle<PointT>::segment(pcl::PointIndices& inliers,
                                                 pcl::ModelCoefficients& coefficients) {
  validate();
  diagnostics_ = TukeyCircleDiagnostics{};
  diagnostics_.reason = optimize_coefficients_ ? "segment() found no circle"
                                               : "refinement off (setOptimizeCoefficients)";
  // Every method runs on the points finite in the plane's two axes: a scanner's cloud marks
  // missing points NaN (is_dense false), and PCL's MSAC scores a NaN distance as NaN and so
  // never accepts a model (an embedding review, 2026-12-25: a sample scan with 316 of 800
  // points NaN gave MSAC no circle, RANSAC 428 inliers). Inlier indices still index input_.
  // The caller's indices are restored on return.
  struct RestoreIndices {
    SACSegmentationTukeyCircle& s;
    decltype(SACSegmentationTukeyCircle::indices_) indices;
    bool fake;
    ~RestoreIndices() { s.indices_ = indices, s.fake_indices_ = fake; }
  } restore{*this, indices_, fake_indices_};
  {
    const auto finite = [this](pcl::index_t i) {
      const PointT& p = (*input_)[static_cast<std::size_t>(i)];
      return std::isfinite(p.data[axis_a_]) && std::isfinite(p.data[axis_b_]);
    };
    const bool all = !indices_ || fake_indices_;
    const std::size_t given = all ? input_->size() : indices_->size();
    auto kept = pcl::make_shared<pcl::Indices>();
    kept->reserve(given);
    for (std::size_t k = 0; k < given; ++k) {
      const pcl::index_t i = all ? static_cast<pcl::index_t>(k) : (*indices_)[k];
      if (finite(i)) kept->push_back(i);
    }
    if (kept->size() < given) {
      indices_ = kept;
      fake_indices_ = false;
    }
  }
  // PROSAC reads its first 3 indices unchecked; below 3 there is no sample for any method.
  const std::size_t n = indices_ && !fake_indices_ ? indices_->size() : input_->size();
  if (n < detail::kCircleSampleSize) {
    inliers.header = coefficients.header = input_->header;
    inliers.indices.clear();
    coefficients.values.clear();
    model_.reset();
    return;
  }
  // initSACModel points the model's diagnostics at diagnostics_; detach it afterwards so
  // that the model (getModel()) never writes into this object behind its back.
  const auto detach = [this] {
    if (const auto model = std::dynamic_pointer_cast<Model>(model_))
      model->setDiagnosticsSink(nullptr);
  };
  try {
    Base::segment(inliers, coefficients);
  } catch (...) {
    detach();
    throw;
  }
  detach();
  // Refinement off, no circle, or the fit failed: PCL's result stands.
  if (!diagnostics_.optimized || coefficients.values.size() != 3) return;
  const auto model = std::static_pointer_cast<Model>(model_);
  Eigen::VectorXf circle = Eigen::Map<const Eigen::VectorXf>(coefficients.values.data(), 3);
  // PCL refines over the sample model's inliers: a poor sample (PROSAC stops early) misses
  // the arc's ends, which fix r and the centre, and the refinement inherits that. One more
  // pass over the refined circle's inliers removes it: on half-background profiles (30 seeds)
  // PROSAC's refined error fell from 3.5-4.3 to 1.3-1.7 x the predicted sigma, that of every
  // method, and the methods then agree within 0.11 sigma; a third pass changes nothing.
  TukeyCircleDiagnostics second;
  if (refinement_passes_ > 1) second = model->optimize(inliers.indices, circle);
  if (second.optimized) {
    circle << static_cast<float>(second.fit.circle.x), static_cast<float>(second.fit.circle.z),
        static_cast<float>(second.fit.circle.r);
    diagnostics_ = std::move(second);
  }
  // The refinement knows no radius limits: it may follow the points to a circle outside
  // them (a sample model of a few points of a circle the limits exclude). Such a circle is
  // no answer of this segmentation: keep the sample model and its inliers, the result of
  // setOptimizeCoefficients(false).
  if (circle[2] < radius_min_ || circle[2] > radius_max_) {
    std::ostringstream why;
    why << "the refined circle's radius " << circle[2] << " is outside the radius limits ["
        << radius_min_ << ", " << radius_max_ << "]: kept the sample model";
    diagnostics_.optimized = false;
    diagnostics_.reason = why.str();
    sac_->getModelCoefficients(circle);
    sac_->getInliers(inliers.indices);
  } else {
    model->selectWithinDistance(circle, threshold_, inliers.indices);
  }
  coefficients.values.assign(circle.data(), circle.data() + circle.size());
}

template <typename PointT>
void SACSegmentationTukeyCircle<PointT>::setRefinementPasses(int passes) {
  if (passes != 1 && passes != 2)
    throw InvalidOption("setRefinementPasses",
                        "SACSegmentationTukeyCircle::setRefinementPasses: " + std::to_string(passes) + ", expected 1 or 2");
  refinement_passes_ = passes;
}

template <typename PointT>
bool SACSegmentationTukeyCircle<PointT>::initSACModel(const int model_type) {
  model_.reset();
  if (model_type != pcl::SACMODEL_CIRCLE2D) return false;  // validate() has thrown already
  const typename Model::Ptr model = pcl::make_shared<Model>(input_, *indices_, random_);
  model->setRadiusLimits(radius_min_, radius_max_);
  model->setAxes(axis_a_, axis_b_);
  model->setFitOptions(fit_options_);
  model->setDiagnosticsSink(&diagnostics_);
  model_ = model;
  return true;
}

}  // namespace spherecal

#define PCL_INSTANTIATE_SACSegmentationTukeyCircle(T) \
  template class spherecal::SACSegmentationTukeyCircle<T>;
