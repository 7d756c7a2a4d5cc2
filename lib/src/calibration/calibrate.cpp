// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/calibrate.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <pcl/memory.h>

#include "calibrate_internal.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/filters/radius_band.h"
#include "spherecal/geometry/section.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/result.h"

namespace spherecal {

namespace calibrate_internal {

// calibrate_internal.h says what it is; calibrateScans and likelyCauses call it.
SolvedCentres centresAtSolvedRadius(MeasuredList measured, const std::vector<std::size_t>& obs_sample,
                                    const std::optional<double>& radius) {
  centresAtRadius(measured, radius);
  SolvedCentres out;
  out.observations.reserve(obs_sample.size());
  for (const std::size_t i : obs_sample) out.observations.push_back(measured[i].observation);
  out.measured = std::move(measured);
  return out;
}

namespace {

/// The samples the solver sees: the calibrate-role ones that gave a centre (method paper:
/// only those whose section lies in the band), with what the band did.
struct Selection {
  AlignedVector<HandEyeObservation> observations;
  std::vector<std::size_t> obs_sample;  ///< the sample behind each observation
  std::vector<char> in_band;            ///< per sample: its section lies in the band
  std::vector<char> out_of_band;        ///< per calibrate sample with a centre: it does not
  std::size_t n_calibrate = 0, n_out_of_band = 0;
  std::string first_failure;  ///< of a calibrate sample: the one worth quoting if all failed
  bool band_drops = false;    ///< method paper: out-of-band samples are not used
  std::string band_text;      ///< "section band [low, high] R"
};

/// The section band (RadiusBand, Liu 2021 sec. 2.1; manifest section_band) over the samples,
/// and the solver's samples. paper uses only calibrate samples inside, as the paper
/// collected only those; best keeps every sample, whose covariance weight already says how
/// much an equator-near (y ill-determined) or small (short arc) section is worth. A measured
/// centre has no section: the band does not apply to it.
Selection selectSamples(const Dataset& dataset, const MeasuredList& measured, const SectionBand& band,
                        HandEyeMethod method) {
  const std::size_t n = dataset.samples.size();
  Selection sel;
  sel.in_band = inBandSamples(band, measured);
  sel.out_of_band.assign(n, 0);
  sel.band_drops = method == HandEyeMethod::Paper && !measuresCentres(dataset);
  for (std::size_t i = 0; i < n; ++i) {
    if (dataset.samples[i].role != Role::Calibrate) continue;
    ++sel.n_calibrate;
    if (!measured[i].ok) {
      if (sel.first_failure.empty()) sel.first_failure = dataset.samples[i].scan + ": " + measured[i].reason;
      continue;
    }
    if (!measuresCentres(dataset) && !sel.in_band[i]) {
      sel.out_of_band[i] = 1;
      ++sel.n_out_of_band;
      if (sel.band_drops) continue;
    }
    sel.observations.push_back(measured[i].observation);
    sel.obs_sample.push_back(i);
  }
  sel.band_text =
      "section band [" + formatSignificant(band.getBandLow(), 4) + ", " + formatSignificant(band.getBandHigh(), 4) + "] R";
  return sel;
}

/// Enough samples for the method, and a model the input and the method allow.
/// \throws DegenerateData / InvalidInput naming the manifest.
void checkSolvable(const Dataset& dataset, const Selection& sel, const CalibrationOptions& options) {
  if (sel.observations.empty())
    throw DegenerateData(dataset.manifest_path.string() + ": none of the " + std::to_string(sel.n_calibrate) +
                         " calibrate samples gave a sphere centre" +
                         (sel.band_drops && sel.n_out_of_band > 0
                              ? " inside the " + sel.band_text + " (method paper uses only those; manifest key section_band)"
                              : std::string()) +
                         (sel.first_failure.empty() ? "" : " (first: " + sel.first_failure + ")"));
  // Redundancy: the paper's affine solve is refused unless its equations number
  // at least twice its unknowns (3 m >= 2 k: as many residual degrees of freedom as
  // unknowns, so that the fit has something to be checked against). With the sphere centre
  // estimated k = 15 (m >= 10), given k = 12 (m >= 8). Below that it returned errors of
  // 0.3-31 mm with exit 0 on the simulator (paper and hard presets, narrowed bands).
  if (options.method == HandEyeMethod::Paper) {
    const int k = unknownsOf(true, "", !dataset.sphere_center);
    const int need = (2 * k + 2) / 3;
    const std::size_t m = sel.observations.size();
    if (static_cast<int>(m) < need && dataset.centres_only)
      throw DegenerateData(dataset.manifest_path.string() + ": method paper has " + std::to_string(m) +
                           " calibrate centres, its affine solve (" + std::to_string(k) + " unknowns) needs at least " +
                           std::to_string(need) + " (twice as many equations as unknowns); use method best");
    if (static_cast<int>(m) < need)
      throw DegenerateData(dataset.manifest_path.string() + ": method paper has " + std::to_string(m) +
                           " calibrate samples inside the " + sel.band_text + ", its affine solve (" +
                           std::to_string(k) + " unknowns) needs at least " + std::to_string(need) +
                           " (twice as many equations as unknowns); " + std::to_string(sel.n_out_of_band) +
                           " are outside the band. Widen the manifest's section_band, plan poses with sections "
                           "in the band (spherecal plan), or use method best, which uses every sample");
  }
  if (options.method != HandEyeMethod::Best && (options.model || dataset.sphere_radius_estimate))
    throw InvalidInput(dataset.manifest_path.string() + ": " +
                       (options.model ? "model " + toString(*options.model) : std::string("sphere.radius: estimate")) +
                       " needs method best (method " + toString(options.method) + " is the paper's affine solve)");
}

/// What the input allows before any scan is read: measured centres and 3D clouds have no
/// section radii, so neither the effective radius (d_i = sqrt(R_eff^2 - r_i^2)) nor an unknown
/// sphere radius exists (docs/formats.md, "Measured centres", "3D clouds").
/// \throws InvalidInput naming the manifest and the model.
void checkModelForInput(const Dataset& dataset, const CalibrationOptions& options) {
  if (!measuresCentres(dataset) || !(options.model == HandEyeModel::RigidRadius || dataset.sphere_radius_estimate))
    return;
  throw InvalidInput(dataset.manifest_path.string() + ": " +
                     (dataset.sphere_radius_estimate ? std::string("sphere.radius: estimate")
                                                     : std::string("model rigid+radius")) +
                     (dataset.centres_only
                          ? " needs sections (scans): a measured centre carries no section radius"
                          : " needs sections (laser profiles): a 3D cloud's sphere fit carries no section radius") +
                     "; use model rigid, rigid+scale or affine");
}

/// The solver's "observation k: ..." with the scan behind observation k named instead.
std::string namingTheScan(const Dataset& dataset, const Selection& sel, std::string what) {
  const std::string tag = "observation ";
  std::size_t k = 0, used = 0;
  if (what.rfind(tag, 0) == 0) {
    try {
      k = std::stoul(what.substr(tag.size()), &used);
    } catch (const std::exception&) {
      used = 0;
    }
  }
  if (used > 0 && k < sel.obs_sample.size())
    what = (dataset.samples[sel.obs_sample[k]].scan_path.string()) + what.substr(tag.size() + used);
  return dataset.manifest_path.string() + ": " + what;
}

/// The solve of the selected samples: method best through the models (their leave-one-out
/// choice), the paper's methods directly; `solution` is the chosen one.
struct Solved {
  HandEyeSolution solution;
  HandEyeModelSolution models;
};

Solved solveSelected(const Dataset& dataset, const Selection& sel, const CalibrationOptions& options,
                     const HandEyeOptions& solve_options) {
  Solved out;
  try {
    if (options.method == HandEyeMethod::Best) {
      HandEyeModelOptions model_options;
      model_options.model = options.model;
      model_options.estimate_radius = dataset.sphere_radius_estimate;
      out.models = solveHandEyeModels(sel.observations, solve_options, model_options);
      out.solution = out.models.solution;
    } else {
      out.solution = solveHandEye(sel.observations, solve_options);
    }
  } catch (const DegenerateData& e) {
    throw DegenerateData(dataset.manifest_path.string() + ": " + e.what() +
                         (sel.band_drops && sel.n_out_of_band > 0
                              ? " (method paper uses the " + std::to_string(sel.observations.size()) +
                                    " calibrate samples inside the " + sel.band_text + "; " +
                                    std::to_string(sel.n_out_of_band) + " are outside: manifest key section_band)"
                              : std::string()));
  } catch (const InvalidInput& e) {
    throw InvalidInput(namingTheScan(dataset, sel, e.what()));
  }
  return out;
}

/// The result's calibration and provenance: the transform, sphere centre, leave-one-out,
/// sigmas and covariance, the dataset's facts, the solver's notes and, for method best, the
/// chosen model and the leave-one-out's model table.
CalibrationResult resultOf(const Dataset& dataset, const Selection& sel, const CalibrationOptions& options,
                           const Solved& solved) {
  const HandEyeSolution& solution = solved.solution;
  CalibrationResult result;
  result.setup = dataset.setup;
  result.units = "mm";
  result.method = toString(options.method);
  result.transform = solution.transform;
  result.sphere_center = solution.sphere_center;
  result.sphere_center_estimated = solution.sphere_center_estimated;
  result.loo_mean = solution.loo_mean;
  result.loo_max = solution.loo_max;
  result.sigma_translation_mm = solution.sigma_translation_mm;
  result.sigma_rotation_deg = solution.sigma_rotation_deg;
  result.sigma_sphere_center_mm = solution.sigma_sphere_center_mm;
  if (solution.covariance_valid) result.covariance = solution.covariance;
  result.condition_number = solution.condition_number;
  result.tool_version = version();
  setDatasetFacts(result, dataset);
  result.notes = solution.notes;
  if (measuresCentres(dataset))  // the solver's reason names an observation; the dataset's is simpler
    for (std::string& note : result.notes)
      if (note.rfind("model rigid+radius not compared", 0) == 0)
        note = dataset.centres_only ? "model rigid+radius not compared: measured centres carry no section radius"
                                    : "model rigid+radius not compared: 3D clouds' sphere fits carry no section radius";
  if (sel.n_out_of_band > 0)
    result.notes.push_back(std::to_string(sel.n_out_of_band) + " calibrate sample(s) outside the " + sel.band_text +
                           (sel.band_drops ? ": not used (method paper uses only sections in the band, Liu 2021 sec. 2.1)"
                            : options.method == HandEyeMethod::PaperBaseline
                                ? ": kept (method paper-baseline weights every sample equally)"
                                : ": kept with their covariance weight"));
  if (options.method != HandEyeMethod::Best) return result;
  const HandEyeModelSolution& models = solved.models;
  result.model = toString(models.model);
  result.sphere_radius_effective = models.sphere_radius_effective;
  result.sphere_radius_effective_sigma = models.sigma_sphere_radius_effective;
  result.scanner_scale = models.scanner_scale;
  result.scanner_scale_sigma = models.sigma_scanner_scale;
  // The table is the leave-one-out's (docs/formats.md, `models`): without it no model was
  // scored, and a 0 mm error would read as a measured one.
  // --fast-loo changes only the models' folds, which give best's leave-one-out figure.
  result.loo_folds_from_full = options.fast_leave_one_out && options.leave_one_out && result.loo_mean.has_value();
  if (options.leave_one_out)
    for (const HandEyeModelScore& sc : models.scores) {
      if (!sc.available || !std::isfinite(sc.loo_mean)) continue;  // not scored: left out (formats.md)
      ModelScore m;
      m.name = toString(sc.model);
      m.loo_mean = sc.loo_mean;
      m.loo_max = sc.loo_max;
      m.chosen = sc.chosen;
      m.sphere_radius_effective = sc.sphere_radius_effective;
      m.scanner_scale = sc.scanner_scale;
      result.models.push_back(m);
    }
  return result;
}

/// The rows: the solver's figures for the samples it saw, an evaluation with its answer for
/// the rest (verify samples, and calibrate samples whose profile gave no centre); then the
/// residual statistics of both roles.
void addRows(CalibrationResult& result, const Dataset& dataset, const MeasuredList& measured, const Selection& sel,
             const SectionBand& band, const HandEyeSolution& solution) {
  const std::size_t n = dataset.samples.size();
  const Eigen::Matrix3d rotation = solution.transform.rigidPart().linear();
  std::vector<int> solver_index(n, -1);
  for (std::size_t k = 0; k < sel.obs_sample.size(); ++k) solver_index[sel.obs_sample[k]] = static_cast<int>(k);
  std::vector<double> calibrate_residuals, verify_residuals;
  result.samples.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int k = solver_index[i];
    if (k < 0) {
      result.samples.push_back(evaluate(dataset.setup, solution.transform, rotation, solution.sphere_center,
                                        dataset.samples[i], measured[i]));
      if (result.samples.back().role == Role::Verify && measured[i].ok)
        result.samples.back().reason = "verify sample";
      else if (sel.out_of_band[i])
      {
        const double ratio = measured[i].section_radius / band.getSphereRadius();
        const double nearest = ratio > band.getBandHigh() ? band.getBandHigh() : band.getBandLow();
        result.samples.back().reason =
            "section radius " + formatAgainst(ratio, nearest, 4) + " R outside the " + sel.band_text + " (method paper)";
      }
      markBand(band, result.samples.back(), measured[i].section_radius, sel.in_band[i]);
      continue;
    }
    const std::size_t ks = static_cast<std::size_t>(k);
    SampleResult s;
    s.scan = dataset.samples[i].scan;
    s.role = dataset.samples[i].role;
    s.section_radius = measured[i].section_radius;
    s.side = solution.sides.at(ks);
    s.center_scanner = centerWithSide(measured[i].observation, s.side);
    s.residual = solution.residuals.at(ks);
    s.residual_vector = residualVectorScanner(dataset.setup, solution.transform, rotation, solution.sphere_center,
                                              dataset.samples[i].T_BE, s.center_scanner);
    s.weight = solution.weights.at(ks);
    if (ks < solution.thresholds_mm.size() && std::isfinite(solution.thresholds_mm[ks]))
      s.threshold = solution.thresholds_mm[ks];
    s.used = s.weight > 0;
    s.reason = s.used ? "" : solution.reasons.at(ks);
    if (s.used) calibrate_residuals.push_back(s.residual);
    markBand(band, s, measured[i].section_radius, sel.in_band[i]);
    result.samples.push_back(s);
  }
  for (const SampleResult& s : result.samples)
    if (s.role == Role::Verify && std::isfinite(s.residual)) verify_residuals.push_back(s.residual);
  result.calibrate = stats(calibrate_residuals);
  bool any_verify = false;
  for (const auto& s : dataset.samples) any_verify |= s.role == Role::Verify;
  if (any_verify) result.verify = stats(verify_residuals);
}

/// The noise model the solve used (robot_noise) and the notes that say it in words, and the
/// head's stated bow when the uncertainty carries it.
void addNoiseNotes(CalibrationResult& result, const Dataset& dataset, const CalibrationOptions& options,
                   const HandEyeSolution& solution) {
  if (solution.robot_noise) {
    const RobotNoiseEstimate& rn = *solution.robot_noise;
    result.robot_noise = RobotNoiseRecord{rn.sigma_mm, rn.estimated, rn.prior_mm, rn.samples, rn.dof, rn.profile_scale, {}};
    if (rn.rotation_observable) result.robot_noise->rotation_sigma_deg = rn.rotation_sigma_deg;
    // What the second component scales: the circle fits' covariances, a centres-only dataset's
    // stated ones, or nothing (centres without a stated covariance: one isotropic component).
    const std::string scaled = !dataset.centres_only ? ", circle-fit centre uncertainty x " + formatSignificant(rn.profile_scale, 4)
                               : statesCovariance(dataset) ? ", stated centre covariance x " + formatSignificant(rn.profile_scale, 4)
                                                           : std::string(", holding all of the centres' noise as they state no covariance");
    result.notes.push_back(
        rn.estimated ? "noise estimated from the residuals: robot position " + formatSignificant(rn.sigma_mm, 4) +
                           " mm per axis" + scaled + " (" +
                           std::to_string(rn.samples) + " samples, " + std::to_string(rn.dof) + " degrees of freedom" +
                           (rn.at_zero ? "; the profile fits' own uncertainty explains the residuals" : "") + ")"
                     : "robot position noise " + formatSignificant(rn.sigma_mm, 4) + " mm per axis, as given (not estimated)");
    if (rn.rotation_observable)
      result.notes.push_back("robot orientation noise estimated: " + formatSignificant(rn.rotation_sigma_deg, 4) +
                             " deg per axis (its lever arm, the sphere centre from the flange, turns it into "
                             "centre error)");
    else if (rn.estimated && options.hand_eye.estimate_robot_rotation)
      result.notes.push_back("robot orientation noise not estimated: these poses do not separate it from position "
                             "noise (the two estimates would correlate above 0.9); position noise carries it");
  }
  if (dataset.scanner && solution.covariance_valid)
    result.notes.push_back("uncertainty carries the head's stated laser-line bow: " + formatSignificant(dataset.scanner->bow_mm, 4) +
                           " mm over a " + formatSignificant(dataset.scanner->fov_x_mm, 4) +
                           " mm field (manifest scanner), the part the rigid unknowns absorb included");
}

/// Plausibility: residuals that no robot within max_robot_sigma explains mean the inputs
/// disagree (pairing, convention, side, units, radius), not a noisy cell. Records the test;
/// \throws ImplausibleCalibration (with the likely causes) when it fails and is checked.
/// The test reads the centres at the solved radius; the likely causes solve the solver's input
/// again at the manifest's radius (`measured`, also re-paired) with each cause undone.
void checkPlausible(CalibrationResult& result, const Dataset& dataset, const MeasuredList& measured,
                    const SolvedCentres& centres, const Selection& sel, const CalibrationOptions& options,
                    const HandEyeOptions& solve_options, const HandEyeSolution& solution, const ScanSource& source) {
  const PlausibilityTest test =
      testPlausibility(centres.observations, solution, dataset.setup, solve_options.max_robot_sigma,
                       unknownsOf(options.method != HandEyeMethod::Best, result.model, !dataset.sphere_center));
  result.plausibility = PlausibilityRecord{test.chi2, test.limit, test.bound_mm, std::max(test.dof, 0), test.plausible};
  if (test.plausible || !options.check_plausibility) return;
  std::string causes;
  for (const std::string& c : likelyCauses(dataset, measured, sel.observations, sel.obs_sample, solve_options, &source))
    causes += (causes.empty() ? "" : "; ") + c;
  result.status = "failed";
  result.failure = "implausible calibration (rms " + formatSignificant(result.calibrate.rms, 4) + " mm): " + test.reason +
                   ". Likely causes: " + causes;
  throw ImplausibleCalibration(dataset.manifest_path.string() + ": " + result.failure, result);
}

/// calibrate(): the stages in order (docs/architecture.md, the data flow). `band_radius`: the
/// radius the section band and each row's r_over_R are taken against, when not the
/// dataset's (a radius estimate's later rounds: the manifest's nominal, as `sphere_radius`).
CalibrationResult calibrateScans(const Dataset& dataset, const ScanSource& source, const CalibrationOptions& options,
                                 std::optional<double> band_radius = std::nullopt) {
  const ProfileFitOptions fit = checkedFitOptions(dataset, options);
  checkModelForInput(dataset, options);
  MeasuredList measured = measureAll(dataset, source, fit, options);
  SectionBand band = sectionBandOf(dataset);
  if (band_radius) band.setSphereRadius(*band_radius);
  const Selection sel = selectSamples(dataset, measured, band, options.method);
  const HandEyeOptions solve_options = handEyeOptionsFor(dataset, options);
  Solved solved;
  try {
    checkSolvable(dataset, sel, options);
    solved = solveSelected(dataset, sel, options, solve_options);
  } catch (const DegenerateData& e) {
    // Scans a thousandfold off the sphere fail here (no circle at R, or sections at the pole
    // whose centres line up), with a message about the symptom: name the cause too.
    const std::vector<std::string> causes = scanCauses(dataset, measured, &source);
    if (causes.empty()) throw;
    std::string list;
    for (const std::string& c : causes) list += (list.empty() ? "" : "; ") + c;
    throw DegenerateData(std::string(e.what()) + (causes.size() > 1 ? "; likely causes: " : "; likely cause: ") + list);
  }
  // A copy: the likely causes start again from the manifest's radius.
  const SolvedCentres centres = centresAtSolvedRadius(measured, sel.obs_sample, solved.models.sphere_radius_effective);
  CalibrationResult result = resultOf(dataset, sel, options, solved);
  addRows(result, dataset, centres.measured, sel, band, solved.solution);
  addNoiseNotes(result, dataset, options, solved.solution);
  // formats.md, "Limits": a solution holding NaN or inf is refused, never written.
  requireFiniteSolution(result, dataset.manifest_path.string());
  checkPlausible(result, dataset, measured, centres, sel, options, solve_options, solved.solution, source);
  return result;
}

/// `source` with each scan kept after its first load: the radius estimate's later rounds
/// measure the same scans again (a scan that failed to load is asked for again, and fails
/// the same way).
ScanSource cached(ScanSource source, std::vector<std::optional<ScanProfile>>& store) {
  return [source = std::move(source), &store](std::size_t i) {
    if (!store[i]) store[i] = source(i);
    return *store[i];
  };
}

/// `sphere.radius: estimate`: when the estimate rejects the nominal (kNominalZ), the whole
/// calibration again at the nominal R_eff until R_eff stays within kRadiusStep standard
/// deviations of the nominal it was solved at, at most kRadiusRounds times. The nominal sets
/// more than the start: each section's depth d = sqrt(R^2 - r^2) and its covariance (dd/dr =
/// -r/d, steep at the equator) are taken at it, and so are the robot noise estimate, the
/// rigid start and its gate, so a nominal off the sphere pulls R_eff towards itself (the
/// paper preset, nominal 2 % high, read 14.964 mm for 15). The fixed point R_eff(N) = N does
/// not depend on where it starts (bench/README.md, "The radius estimate at its fixed
/// point"). The result keeps the manifest's nominal as `sphere_radius` (docs/formats.md),
/// the last run's radius as `sphere_radius_solved_at`, and says the rounds in a note.
CalibrationResult calibrateEstimatingRadius(const Dataset& dataset, const ScanSource& source,
                                            const CalibrationOptions& options) {
  constexpr int kRadiusRounds = 8;
  // A tenth of a standard deviation: the iteration contracts by 0.3-0.6 per round on the
  // presets, so what it stops short of the fixed point is of the same order, far inside sd.
  constexpr double kRadiusStep = 0.1;
  // The first solve is kept when its estimate does not reject the nominal (|R_eff - N| <= 2
  // sd, a two-sided test at about 95 %): a nominal the data cannot tell from R_eff sets
  // nothing the estimate would correct, and a poorly determined R_eff (HandEyeSync cam0: sd
  // 0.32 mm, 0.6 sd from its nominal) would only wander along its own uncertainty.
  constexpr double kNominalZ = 2.0;
  std::vector<std::optional<ScanProfile>> store(dataset.samples.size());
  const ScanSource scans = cached(source, store);
  Dataset at = dataset;
  CalibrationResult result = calibrateScans(at, scans, options);
  CalibrationOptions again = options;
  again.progress = nullptr;  // the scans were reported once
  std::string trail;         // the radii solved at after the nominal
  std::string stop;          // why the rounds ended short of settling
  int rounds = 0;
  for (;;) {
    const std::optional<double> r = result.sphere_radius_effective, sd = result.sphere_radius_effective_sigma;
    // Without a finite sd there is no scale to judge the nominal or a step by.
    if (!r || !std::isfinite(*r) || !(*r > 0) || !sd || !std::isfinite(*sd) || !(*sd > 0)) {
      if (rounds > 0) stop = "the last solve gave R_eff no finite sd";
      break;
    }
    if (std::abs(*r - at.sphere_radius) <= (rounds == 0 ? kNominalZ : kRadiusStep) * *sd) break;
    if (rounds == kRadiusRounds) {
      stop = "it had not moved less than " + formatFixed(kRadiusStep, 1) + " sd after " +
             std::to_string(kRadiusRounds) + " rounds";
      break;
    }
    const double solved_at = at.sphere_radius;
    at.sphere_radius = *r;
    try {
      CalibrationResult next = calibrateScans(at, scans, again, dataset.sphere_radius);
      result = std::move(next);
    } catch (const Error& e) {
      at.sphere_radius = solved_at;
      stop = "solving again at " + formatFixed(*r, 4) + " mm failed (" + e.what() + ")";
      break;
    }
    ++rounds;
    trail += (trail.empty() ? "" : ", ") + formatFixed(*r, 4);
  }
  result.sphere_radius = dataset.sphere_radius;
  if (at.sphere_radius != dataset.sphere_radius) result.sphere_radius_solved_at = at.sphere_radius;
  if (rounds > 0 || !stop.empty()) {
    std::string note = std::string(kRadiusRoundsNote) + "the nominal " + formatFixed(dataset.sphere_radius, 4) +
                       " mm was rejected (R_eff more than " + formatFixed(kNominalZ, 0) + " sd from it)";
    if (rounds > 0) note += ", solved again at each estimate (" + trail + " mm)";
    note += stop.empty() ? " until it moved less than " + formatFixed(kRadiusStep, 1) + " sd"
                         : "; stopped: " + stop + ", so the result is the solve at " +
                               formatFixed(at.sphere_radius, 4) + " mm";
    result.notes.push_back(note);
  }
  return result;
}

CalibrationResult calibrateAny(const Dataset& dataset, const ScanSource& source, const CalibrationOptions& options) {
  if (dataset.sphere_radius_estimate && options.method == HandEyeMethod::Best)
    return calibrateEstimatingRadius(dataset, source, options);
  return calibrateScans(dataset, source, options);
}

}  // namespace
}  // namespace calibrate_internal

CalibrationResult calibrate(const Dataset& dataset, const CalibrationOptions& options) {
  return calibrate_internal::calibrateAny(dataset, calibrate_internal::filesOf(dataset), options);
}

CalibrationResult calibrate(const Dataset& dataset, const ProfileSource& source,
                            const CalibrationOptions& options) {
  return calibrate_internal::calibrateAny(dataset, calibrate_internal::scansOf(source), options);
}

}  // namespace spherecal
