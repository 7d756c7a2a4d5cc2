// SPDX-License-Identifier: BSD-3-Clause
// measureCentres (a profile dataset measured into a centres-only one) and verifyCalibration
// (an existing calibration's residuals on a dataset: `spherecal verify`).
#include <cmath>
#include <limits>

#include "calibrate_internal.h"
#include "spherecal/error.h"
#include "spherecal/profile/profile_fit.h"  // kSeenRadiusTolerance
#include "spherecal/registration/observation.h"

namespace spherecal {

MeasuredCentres measureCentres(const Dataset& dataset, const ProfileSource& source, const CalibrationOptions& options) {
  using namespace calibrate_internal;
  const ProfileFitOptions fit = checkedFitOptions(dataset, options);
  if (dataset.centres_only) return {dataset, {}};
  MeasuredCentres out;
  out.dataset = dataset;
  out.dataset.centres_only = true;
  out.dataset.samples.clear();
  const ScanSource scans = scansOf(source);
  for (std::size_t i = 0; i < dataset.samples.size(); ++i) {
    const DatasetSample& sample = dataset.samples[i];
    if (options.progress) options.progress(i, dataset.samples.size(), sample.scan);
    const Measured m = measure(sample, scans(i), fit);
    if (!m.ok || sample.side == kSideAuto) {
      out.rejected.push_back(sample.scan + ": " + (m.ok ? "side auto (a measured centre states its side)" : m.reason));
      continue;
    }
    DatasetSample row = sample;
    row.scan_path.clear();
    row.centre = centerWithSide(m.observation, sample.side);
    row.centre_covariance = covarianceWithSide(m.observation, sample.side);
    row.centre_covariance_given = true;
    out.dataset.samples.push_back(row);
  }
  return out;
}

namespace {
/// verify -o's note naming the calibration's dataset: kVerifyNoteHead + dataset + kVerifyNoteTail.
constexpr const char* kVerifyNoteHead = "verify: the calibration of ";
constexpr const char* kVerifyNoteTail =
    " evaluated on this dataset; that calibration's leave-one-out, model table, plausibility test and notes are in "
    "its own result";
}  // namespace

CalibrationResult verifyCalibration(const CalibrationResult& calibration, const Dataset& dataset,
                                    const CalibrationOptions& options) {
  using namespace calibrate_internal;
  validateCalibrationOptions(options);
  requireMatchingSetup(calibration, dataset);
  requireUsableCalibration(calibration, "the calibration");  // the CLI checks it first, naming its file
  HandEyeMethod method = options.method;
  try {
    method = parseHandEyeMethod(calibration.method);
  } catch (const InvalidInput&) {
    // A result from another tool: fit profiles with the default (best) method.
  }
  // A dataset with `radius: estimate` is placed at the calibration's R_eff (below), and its
  // profiles are fitted there too, as calibrate's rounds fit them: at its own nominal the
  // fit would refuse sections wider than 1.03 x the nominal that R_eff keeps.
  ProfileFitOptions fit = profileFitOptionsFor(dataset, options, method);
  if (dataset.sphere_radius_estimate && calibration.sphere_radius_effective)
    fit.sphere_radius = *calibration.sphere_radius_effective;
  validateProfileFitOptions(fit);
  const Eigen::Vector3d p = dataset.sphere_center.value_or(calibration.sphere_center);
  // rigid+radius: R_eff is the sphere as this scanner sees it. After a certified R, R_eff - R
  // is the scanner's offset and carries to this dataset's sphere (its estimate, when
  // `estimate`). After `estimate` the calibration's R was a nominal and R_eff - nominal holds
  // the nominal's own error too: a certified sphere within kSeenRadiusTolerance of R_eff is
  // the sphere that calibration saw, taken at R_eff; one further off is another sphere, and
  // the difference is carried as for a certificate (bench/README.md, "Verify after a radius
  // estimate").
  std::optional<double> effective = calibration.sphere_radius_effective;
  if (effective && calibration.sphere_radius && !dataset.sphere_radius_estimate) {
    const bool seen_here = calibration.sphere_radius_estimated &&
                           std::abs(dataset.sphere_radius - *effective) <= kSeenRadiusTolerance * *effective;
    if (!seen_here) *effective = dataset.sphere_radius + (*effective - *calibration.sphere_radius);
  }

  CalibrationResult result = calibration;
  result.samples.clear();
  // The figures and notes of the calibration's own solve (its leave-one-out, model table,
  // plausibility test, what the solver decided) describe its dataset, not this one: left out,
  // with one note naming that dataset (the `dataset` key becomes this one's). The transform
  // and its uncertainty stay. A verify result verified again keeps the note it has: its
  // `dataset` is an evaluation's, not the calibration's.
  result.loo_mean.reset();
  result.loo_max.reset();
  result.loo_folds_from_full = false;
  result.models.clear();
  result.plausibility.reset();
  const std::string from = std::string(kVerifyNoteHead) +
                           (calibration.dataset.empty() ? std::string("another dataset") : calibration.dataset) +
                           kVerifyNoteTail;
  const bool reverified = !calibration.notes.empty() && calibration.notes.front().rfind(kVerifyNoteHead, 0) == 0;
  result.notes = {reverified ? calibration.notes.front() : from};
  setDatasetFacts(result, dataset);
  // The centre the residuals were evaluated with: the dataset's when it gives one (it wrote
  // the calibration's estimate beside residuals computed with the manifest's).
  result.sphere_center = p;
  if (dataset.sphere_center) {
    result.sphere_center_estimated = false;
    result.sigma_sphere_center_mm.reset();
  }
  if (fit.sphere_radius != dataset.sphere_radius) result.sphere_radius_solved_at = fit.sphere_radius;
  const ScanSource source = filesOf(dataset);
  const SectionBand band = sectionBandOf(dataset);
  std::vector<double> residuals;
  const Eigen::Matrix3d rotation = calibration.transform.rigidPart().linear();
  const std::size_t n = dataset.samples.size();
  MeasuredList measured = measureAll(dataset, source, fit, options);
  centresAtRadius(measured, effective);
  const std::vector<char> in_band = inBandSamples(band, measured);
  for (std::size_t i = 0; i < n; ++i) {
    const Measured& m = measured[i];
    result.samples.push_back(evaluate(dataset.setup, calibration.transform, rotation, p, dataset.samples[i], m));
    markBand(band, result.samples.back(), m.section_radius, in_band[i]);
    if (m.ok) residuals.push_back(result.samples.back().residual);
  }
  // Every sample is evaluated as a verify sample: none was calibrated on here (count 0, no
  // figures).
  result.calibrate = stats({});
  result.verify = stats(residuals);
  return result;
}

}  // namespace spherecal
