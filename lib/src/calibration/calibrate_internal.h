// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// What calibrate.cpp's stages share with the files beside it (calibrate_samples.cpp: the
// samples measured, the band, the rows; calibrate_causes.cpp: an implausible calibration's
// likely causes; calibrate_verify.cpp: measureCentres and verifyCalibration). Not installed.
#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <pcl/point_types.h>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/filters/radius_band.h"

namespace spherecal::calibrate_internal {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Measured = ProfileMeasurement;
using MeasuredList = std::vector<Measured, Eigen::aligned_allocator<Measured>>;

/// The scan of sample i: its points, or none and why (a rejected sample).
using ScanSource = std::function<ScanProfile(std::size_t sample_index)>;

/// The manifest's section band as RadiusBand sees it.
using SectionBand = RadiusBand<pcl::PointXYZI>;

/// A centres-only dataset, or one of 3D clouds: each sample is a measured centre stating its
/// side, with no section (the section band does not apply).
inline bool measuresCentres(const Dataset& dataset) {
  return dataset.centres_only || dataset.sensor == SensorKind::Cloud;
}

/// One sample's scan fitted with `fit` (validated once for the dataset).
Measured measure(const DatasetSample& sample, const ScanProfile& scan, const ProfileFitOptions& fit);
/// Sample i of `dataset` measured: its centre for a centres-only dataset, else its scan (a
/// 3D cloud's sphere for `sensor: cloud`).
Measured measureSample(const Dataset& dataset, std::size_t i, const ScanSource& source, const ProfileFitOptions& fit);
/// Every sample measured (measureSample) on options.jobs threads, options.progress called once
/// per sample by one thread at a time; the same list whatever the count, and an error rethrown
/// for the lowest sample, as one after another.
MeasuredList measureAll(const Dataset& dataset, const ScanSource& source, const ProfileFitOptions& fit,
                        const CalibrationOptions& options);
/// Every centre that was measured seen on a sphere of `radius` (withSphereRadius: d_i =
/// sqrt(radius^2 - r_i^2), its covariance with it); none: as measured. calibrate applies the
/// solved R_eff through it once (centresAtSolvedRadius), verify a calibration's.
void centresAtRadius(MeasuredList& measured, const std::optional<double>& radius);
/// The centres at a solved radius: every measured centre as a model with effective sphere
/// radius `radius` (rigid+radius's R_eff) sees it, d_i = sqrt(R_eff^2 - r_i^2) with its
/// covariance (centresAtRadius), else as measured; `observations` are those of the samples
/// `obs_sample` (the solver's, in its order). The one place a solution's R_eff meets the
/// centres: calibrate's rows and plausibility test read them, and the likely causes test their
/// rigid+radius solve on them.
struct SolvedCentres {
  MeasuredList measured;                           ///< every sample
  AlignedVector<HandEyeObservation> observations;  ///< the solver's samples
};
SolvedCentres centresAtSolvedRadius(MeasuredList measured, const std::vector<std::size_t>& obs_sample,
                                    const std::optional<double>& radius);
/// Whether any row of a centres-only dataset states its covariance.
bool statesCovariance(const Dataset& dataset);
/// The dataset's section band (manifest `section_band`, relative to the sphere radius).
SectionBand sectionBandOf(const Dataset& dataset);
/// 1 for each sample whose section lies in `band` (RadiusBand's filter over the sections).
std::vector<char> inBandSamples(SectionBand band, const MeasuredList& measured);
/// r_over_R and in_band of a row (none when the profile gave no circle).
void markBand(const SectionBand& band, SampleResult& s, double r, bool in_band);
/// The options every profile of `dataset` is fitted with (profileFitOptionsFor), checked
/// once together with the solver's settings: what validateCalibrationOptions checks, with the
/// dataset's radius. \throws InvalidOption naming the option.
ProfileFitOptions checkedFitOptions(const Dataset& dataset, const CalibrationOptions& options);
/// The dataset's facts a result records: its manifest, sphere radius, pose convention,
/// acquisition date, tool and user frame, whether it holds measured centres, and the section
/// band when its samples have sections.
void setDatasetFacts(CalibrationResult& result, const Dataset& dataset);
/// count, mean, rms and max of `values`.
ResidualStats stats(const std::vector<double>& values);
/// The row of a sample the solver did not see, under (transform, p).
SampleResult evaluate(Setup setup, const ScannerTransform& transform, const Eigen::Matrix3d& rotation,
                      const Eigen::Vector3d& p, const DatasetSample& sample, const Measured& m);
/// Scans from the dataset's PCD files / from a caller's source.
ScanSource filesOf(const Dataset& dataset);
ScanSource scansOf(const ProfileSource& source);
/// Unknowns of a solve (rotation, translation, the sphere centre when estimated, extras).
int unknownsOf(bool affine, const std::string& model, bool estimate_p);
/// RMS of the residuals of the samples a solution used.
double usedRms(const HandEyeSolution& s);
/// An implausible calibration's likely causes, each checked by solving again with it undone,
/// from the centres at the manifest's radius: `measured` (every sample) and `obs`, the
/// solver's input (measured[obs_sample[k]].observation).
/// `source`: the scans, read again for scanCauses (none: only what `measured` says).
std::vector<std::string> likelyCauses(const Dataset& dataset, const MeasuredList& measured,
                                      const AlignedVector<HandEyeObservation>& obs,
                                      const std::vector<std::size_t>& obs_sample, HandEyeOptions opt,
                                      const ScanSource* source = nullptr);
/// The scans as likely causes, in words (only a failed calibration asks: `source` is read
/// again):
/// - their units, when they look a thousandfold off the sphere's: the calibrate samples'
///   median section radius under 1/50 of sphere.radius, or their points' median extent under
///   1/50 or over 100 sphere diameters;
/// - the sensor, when a profile dataset's scans are mostly 3D clouds (looksLikeCloud: y
///   spread at least a tenth of the x or z spread), i.e. a depth camera's without `sensor: cloud`.
/// `checked` (when given) gets the names of the causes it looked at.
std::vector<std::string> scanCauses(const Dataset& dataset, const MeasuredList& measured, const ScanSource* source,
                                    std::vector<std::string>* checked = nullptr);

}  // namespace spherecal::calibrate_internal
