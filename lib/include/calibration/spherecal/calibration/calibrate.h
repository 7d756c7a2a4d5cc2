// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The calibration pipeline: dataset -> per-profile circle -> sphere centre ->
/// hand-eye solve -> CalibrationResult. One entry point for the tools and for embedders.
///
/// \code
///   spherecal::Dataset ds = spherecal::loadDataset("cell/dataset.yaml");
///   spherecal::CalibrationResult res = spherecal::calibrate(ds, {});
///   spherecal::writeResult(res, "cell/dataset.result.yaml");
/// \endcode
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/hand_eye_models.h"

namespace spherecal {

/// What a user chooses for a calibration. The problem's facts (setup, a known sphere centre,
/// the sphere radius, each sample's side and role) are the Dataset's and are read from it;
/// none of them is a field here, and calibrate() writes into nothing it is given (it builds
/// the fit's and the solver's options once: profileFitOptionsFor, handEyeOptionsFor).
struct CalibrationOptions {
  HandEyeMethod method = HandEyeMethod::Best;
  bool leave_one_out = true;
  bool fast_leave_one_out = false;  ///< HandEyeOptions::fast_leave_one_out
  /// Method best: the model (hand_eye_models.h); empty = chosen by honest leave-one-out
  /// (rigid when leave_one_out is off). A manifest with `sphere.radius: estimate` uses
  /// rigid+radius. The paper methods keep the paper's affine and refuse a model.
  std::optional<HandEyeModel> model;
  /// The profile fit's settings (e.g. best's final_tuning); the fit's method follows
  /// `method` (profileFitMethodFor) and its radius is the dataset's.
  ProfileFitSettings profile_fit;
  /// The solver's settings: robot_sigma, outlier_gate, min_rotation_spread_deg,
  /// min_spread_ratio, max_iterations, covariance, ...
  HandEyeSettings hand_eye;
  /// Called before each profile is processed (index from 0, total, scan name); may be empty.
  /// With jobs > 1 it is called by one thread at a time, in the order the profiles start.
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
  /// Threads measuring the scans (fits, a depth camera's clouds: seconds each); 0: one per
  /// hardware thread. The result is the same; the ScanSource is then called from several
  /// threads, each index once (the file reader is safe; give 1 for a source that is not).
  unsigned jobs = 1;
  /// Refuse a calibration whose residuals no plausible robot error explains
  /// (testPlausibility, bound HandEyeOptions::max_robot_sigma): ImplausibleCalibration.
  bool check_plausibility = true;
};

/// A calibration that cannot be right: its residuals need more than the largest plausible
/// robot error (hand_eye.h, testPlausibility). result() is the whole calibration, with
/// status "failed" and `failure` the reason, so that a caller can still write it and show it
/// in a report; what() names the dataset, the test's figures and the likely causes checked
/// (pairing order, pose convention / direction, side, units, radius).
class ImplausibleCalibration : public Error {
public:
  ImplausibleCalibration(const std::string& what, CalibrationResult result)
      : Error(what), result_(std::move(result)) {}
  const CalibrationResult& result() const { return result_; }

private:
  CalibrationResult result_;
};

/// The profile fit each calibration method uses (paper-baseline: least squares, paper: the
/// paper's Tukey IRLS, best: Best), e.g. to redo a result's fits for a report.
ProfileFitMethod profileFitMethodFor(HandEyeMethod method);

/// Supplies the profile of sample i (mm, finite points). Lets callers calibrate from
/// memory (simulator, embedders) instead of PCD files. An empty cloud is a sample rejected as
/// "no finite point", a null one a sample rejected as "the profile source gave no cloud"
/// (applyCalibration: InvalidInput naming the sample).
using ProfileSource =
    std::function<pcl::PointCloud<pcl::PointXYZI>::ConstPtr(std::size_t sample_index)>;

/// Checks `options` before any profile is read (the profile fit's and the solver's settings,
/// by their own validators, the fit's for the method's fit; a paper method with best's
/// robot_sigma fixed, a gate other than the default, estimate_robot_rotation or
/// fast_leave_one_out is refused, as they would be ignored). \throws InvalidOption naming the option. calibrate(), measureCentres()
/// and verifyCalibration() call it once, first.
void validateCalibrationOptions(const CalibrationOptions& options);
/// \throws InvalidOption (`field`, "`what` needs method best ...") unless `method` is best: for
/// callers that know a best-only option was given, its default value included
/// (validateCalibrationOptions sees only values other than the defaults).
void requireMethodBest(HandEyeMethod method, const std::string& field, const std::string& what);

/// The options every profile of `dataset` is fitted with under `options` (and `method`, when
/// it is not options.method: verify fits as the calibration did): the settings, the
/// method's fit (profileFitMethodFor) and the dataset's sphere radius.
ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options);
ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options,
                                       HandEyeMethod method);

/// The options `dataset` is solved with under `options`: the settings, the dataset's setup
/// and given sphere centre, the larger of the settings' and the manifest's laser-line bow,
/// options.method and options.leave_one_out. Measured centres that state no covariance have
/// no fit covariance to scale, so estimate_profile_scale is off for them.
HandEyeOptions handEyeOptionsFor(const Dataset& dataset, const CalibrationOptions& options);

/// Calibrate from the dataset's PCD files. A profile that cannot be read throws (IoError /
/// InvalidInput naming the file); a profile that reads but cannot be fitted, or holds no
/// finite point or too few for a circle, is reported as a rejected sample with its reason.
/// \throws DegenerateData when the usable samples cannot determine the transform,
/// ImplausibleCalibration when the solution fails the plausibility test
/// (options.check_plausibility).
CalibrationResult calibrate(const Dataset& dataset, const CalibrationOptions& options);
/// Same, with profiles from `source`.
CalibrationResult calibrate(const Dataset& dataset, const ProfileSource& source,
                            const CalibrationOptions& options);

/// A profile dataset turned into a centres-only one (docs/formats.md, "Measured centres").
struct MeasuredCentres {
  Dataset dataset;                    ///< centres_only, each row's centre and covariance stated
  std::vector<std::string> rejected;  ///< "scan: reason" of each sample left out
};

/// Each sample's profile from `source`, measured as calibrate() measures it with
/// `options.method`: its centre (the row's side applied) and the fit's covariance become the
/// row. A sample whose profile gives no centre, or whose side is auto (a measured centre
/// states its side), is left out and listed in `rejected`. Used by `simulate --centres`.
MeasuredCentres measureCentres(const Dataset& dataset, const ProfileSource& source,
                               const CalibrationOptions& options);

/// Residuals of an existing calibration on a dataset (the `verify` command): every sample
/// is evaluated; the result carries the given calibration with fresh residual statistics
/// (all samples counted under `verify`).
CalibrationResult verifyCalibration(const CalibrationResult& calibration, const Dataset& dataset,
                                    const CalibrationOptions& options);

}  // namespace spherecal
