// SPDX-License-Identifier: BSD-3-Clause
// calibrate()'s samples: each measured (profile, cloud or stated centre), the section band
// over them, the rows of the samples the solver did not see, and the residual statistics.
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include <pcl/memory.h>

#include "calibrate_internal.h"
#include "spherecal/error.h"
#include "spherecal/parallel.h"
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/registration/observation.h"

namespace spherecal::calibrate_internal {
namespace {

/// A centres-only dataset's row (docs/formats.md, "Measured centres"): the centre as the
/// solver's observation, no section. A row without a stated covariance gets a zero one: all
/// of its noise is then the one isotropic variance the solve estimates (handEyeOptionsFor).
Measured measureCentre(const DatasetSample& sample) {
  Measured m;
  m.observation = makeCentreObservation(sample.centre, sample.centre_covariance, sample.T_BE);
  m.reason = observationDefect(m.observation);
  m.ok = m.reason.empty();
  return m;
}

}  // namespace

/// One sample's scan fitted with `fit` (validated once for the dataset).
Measured measure(const DatasetSample& sample, const ScanProfile& scan, const ProfileFitOptions& fit) {
  if (!scan.unusable.empty()) {  // handled as a failed fit
    Measured m;
    m.observation.T_BE = sample.T_BE;
    m.observation.side = sample.side;
    m.reason = scan.unusable;
    return m;
  }
  return detail::measureProfileChecked(*scan.cloud, fit, sample.T_BE, sample.side);
}

/// Sample i of `dataset` measured: its centre for a centres-only dataset, else its scan (a
/// 3D cloud's sphere for `sensor: cloud`).
Measured measureSample(const Dataset& dataset, std::size_t i, const ScanSource& source, const ProfileFitOptions& fit) {
  if (dataset.centres_only) return measureCentre(dataset.samples[i]);
  if (dataset.sensor == SensorKind::Cloud) return measureCloudScan(source(i), dataset.sphere_radius, dataset.samples[i].T_BE);
  return measure(dataset.samples[i], source(i), fit);
}

MeasuredList measureAll(const Dataset& dataset, const ScanSource& source, const ProfileFitOptions& fit,
                        const CalibrationOptions& options) {
  const std::size_t n = dataset.samples.size();
  MeasuredList measured(n);
  std::mutex progress_lock;
  parallelFor(n, parallelThreads(options.jobs, n), [&](std::size_t i) {
    if (options.progress) {
      const std::lock_guard<std::mutex> hold(progress_lock);
      options.progress(i, n, dataset.samples[i].scan);
    }
    measured[i] = measureSample(dataset, i, source, fit);
  });
  return measured;
}

void centresAtRadius(MeasuredList& measured, const std::optional<double>& radius) {
  if (!radius) return;
  for (Measured& m : measured)
    if (m.ok) m.observation = withSphereRadius(m.observation, *radius);
}

bool statesCovariance(const Dataset& dataset) {
  for (const DatasetSample& s : dataset.samples)
    if (s.centre_covariance_given) return true;
  return false;
}

/// The dataset's section band (manifest `section_band`, relative to the sphere radius).
SectionBand sectionBandOf(const Dataset& dataset) {
  SectionBand band;
  band.setSphereRadius(dataset.sphere_radius);
  band.setBand(dataset.section_band_low, dataset.section_band_high, true);
  return band;
}

/// The section band run as RadiusBand's filter over the samples' sections: one point per
/// sample that gave a circle (its centre in the laser plane), labelled by the sample, judged
/// at its fitted radius. 1 for a sample whose section lies in the band.
std::vector<char> inBandSamples(SectionBand band, const MeasuredList& measured) {
  auto sections = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  std::vector<int> labels;
  std::vector<double> radii(measured.size(), kNaN);
  for (std::size_t i = 0; i < measured.size(); ++i) {
    if (!std::isfinite(measured[i].section_radius)) continue;
    pcl::PointXYZI p;
    p.x = static_cast<float>(measured[i].fit.fit.circle.x);
    p.y = 0.f;
    p.z = static_cast<float>(measured[i].fit.fit.circle.z);
    p.intensity = 0.f;
    sections->push_back(p);
    labels.push_back(static_cast<int>(i));
    radii[i] = measured[i].section_radius;
  }
  std::vector<char> in(measured.size(), 0);
  if (sections->empty()) return in;
  band.setInputCloud(sections);
  band.setProfileLabels(labels);
  band.setSectionRadii(radii);
  pcl::Indices kept;
  band.filter(kept);
  for (const pcl::index_t k : kept) in[static_cast<std::size_t>(labels[static_cast<std::size_t>(k)])] = 1;
  return in;
}

/// r_over_R and in_band of a row (none when the profile gave no circle).
void markBand(const SectionBand& band, SampleResult& s, double r, bool in_band) {
  if (!std::isfinite(r)) return;
  s.r_over_R = r / band.getSphereRadius();
  s.in_band = in_band;
}

ProfileFitOptions checkedFitOptions(const Dataset& dataset, const CalibrationOptions& options) {
  const ProfileFitOptions fit = profileFitOptionsFor(dataset, options);
  validateProfileFitOptions(fit);
  validateHandEyeSettings(options.hand_eye);
  return fit;
}

void setDatasetFacts(CalibrationResult& result, const Dataset& dataset) {
  result.dataset = dataset.manifest_path.string();
  result.sphere_radius = dataset.sphere_radius;
  result.sphere_radius_estimated = dataset.sphere_radius_estimate;
  result.sphere_radius_solved_at.reset();  // set by the radius rounds, or verify, for this dataset
  result.pose_convention = toString(dataset.convention);
  result.acquired = dataset.acquired;
  result.pose_tool = dataset.pose_tool;
  result.pose_frame = dataset.pose_frame;
  result.centres_only = dataset.centres_only;
  result.section_band.reset();
  if (!measuresCentres(dataset)) result.section_band = Eigen::Vector2d(dataset.section_band_low, dataset.section_band_high);
}

ResidualStats stats(const std::vector<double>& values) {
  ResidualStats s;
  double sum = 0, sum2 = 0;
  for (double v : values) {
    sum += v;
    sum2 += v * v;
    s.max = std::max(s.max, v);
  }
  s.count = values.size();
  if (s.count > 0) {
    s.mean = sum / static_cast<double>(s.count);
    s.rms = std::sqrt(sum2 / static_cast<double>(s.count));
  } else {  // no rms, mean or max: 0 would read as a perfect fit (formats.md)
    s.rms = s.mean = s.max = std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

/// The per-sample row for a calibration (transform, p): the side given, or for an undecided
/// one the side with the smaller residual; a profile that gave no centre keeps its reason.
SampleResult evaluate(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                      const Eigen::Vector3d& p, const DatasetSample& sample, const Measured& m) {
  SampleResult s;
  s.scan = sample.scan;
  s.role = sample.role;
  s.section_radius = m.section_radius;
  s.residual = kNaN;
  s.used = false;
  s.weight = 0;
  if (!m.ok) {
    s.reason = m.reason;
    s.side = sample.side == kSideAuto ? Side::Plus : sample.side;
    s.center_scanner = Eigen::Vector3d::Constant(kNaN);
    return s;
  }
  const ObservationEvaluation e = evaluateObservation(setup, transform, rotation, p, m.observation);
  s.side = e.side;
  s.center_scanner = e.center_scanner;
  s.residual = e.residual;
  s.residual_vector = e.residual_vector;
  return s;
}

/// Profiles from the dataset's PCD files; a valid PCD without a finite point is unusable.
ScanSource filesOf(const Dataset& dataset) {
  return [&dataset](std::size_t i) {
    return loadScan(dataset.samples[i].scan_path, dataset.unit_scale, dataset.sensor);
  };
}

/// Profiles from a caller's source (an empty cloud is measured as "no finite point", a null
/// one is a sample rejected with that reason: the caller's input, not a defect here).
ScanSource scansOf(const ProfileSource& source) {
  return [&source](std::size_t i) {
    ScanProfile scan;
    scan.cloud = source(i);
    if (!scan.cloud) {
      scan.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
      scan.unusable = "the profile source gave no cloud (a null pointer)";
    }
    return scan;
  };
}

/// Unknowns of a solve: rotation and translation, the sphere centre when estimated, and the
/// model's extras (rigid+radius 1, rigid+scale 2, affine and the paper methods 6 more).
int unknownsOf(bool affine, const std::string& model, bool estimate_p) {
  int k = 6 + (estimate_p ? 3 : 0);
  if (affine || model == "affine") return k + 6;
  if (model == "rigid+radius") return k + 1;
  if (model == "rigid+scale") return k + 2;
  return k;
}

double usedRms(const HandEyeSolution& s) {
  double sum = 0;
  int m = 0;
  for (std::size_t i = 0; i < s.residuals.size(); ++i)
    if (s.weights[i] > 0) sum += s.residuals[i] * s.residuals[i], ++m;
  return m > 0 ? std::sqrt(sum / m) : kNaN;
}

}  // namespace spherecal::calibrate_internal
