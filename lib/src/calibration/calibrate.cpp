// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/calibrate.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>

#include <pcl/memory.h>

#include "spherecal/calibration/measure.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/filters/radius_band.h"
#include "spherecal/geometry/section.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/result.h"

namespace spherecal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Measured = ProfileMeasurement;

/// The scan of sample i: its points, or none and why (a rejected sample).
using ScanSource = std::function<ScanProfile(std::size_t sample_index)>;

/// A centres-only dataset, or one of 3D clouds: each sample is a measured centre stating its
/// side, with no section (the section band does not apply).
bool measuresCentres(const Dataset& dataset) { return dataset.centres_only || dataset.sensor == SensorKind::Cloud; }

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

/// A centres-only dataset's row (docs/formats.md, "Measured centres"): the centre as the
/// solver's observation, no section. A row without a stated covariance gets a zero one: all
/// of its noise is then the one isotropic variance the solve estimates (see calibrateScans).
Measured measureCentre(const DatasetSample& sample) {
  Measured m;
  m.observation = makeCentreObservation(sample.centre, sample.centre_covariance, sample.T_BE);
  m.reason = observationDefect(m.observation);
  m.ok = m.reason.empty();
  return m;
}

/// Sample i of `dataset` measured: its centre for a centres-only dataset, else its scan (a
/// 3D cloud's sphere for `sensor: cloud`).
Measured measureSample(const Dataset& dataset, std::size_t i, const ScanSource& source, const ProfileFitOptions& fit) {
  if (dataset.centres_only) return measureCentre(dataset.samples[i]);
  if (dataset.sensor == SensorKind::Cloud) return measureCloudScan(source(i), dataset.sphere_radius, dataset.samples[i].T_BE);
  return measure(dataset.samples[i], source(i), fit);
}

bool statesCovariance(const Dataset& dataset) {
  for (const DatasetSample& s : dataset.samples)
    if (s.centre_covariance_given) return true;
  return false;
}

/// The manifest's section band as RadiusBand sees it, and the per-sample extras.
using SectionBand = RadiusBand<pcl::PointXYZI>;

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
std::vector<char> inBandSamples(SectionBand band,
                                const std::vector<ProfileMeasurement, Eigen::aligned_allocator<ProfileMeasurement>>& measured) {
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

/// Profiles from a caller's source (an empty cloud is measured as "no finite point").
ScanSource scansOf(const ProfileSource& source) {
  return [&source](std::size_t i) {
    ScanProfile scan;
    scan.cloud = source(i);
    SPHERECAL_ASSERT(scan.cloud != nullptr);
    return scan;
  };
}

/// The last run of digits in a file name's stem, or -1 when it has none.
long long nameNumber(const std::string& scan) {
  const std::string stem = std::filesystem::path(scan).stem().string();
  std::size_t end = stem.size();
  while (end > 0 && !std::isdigit(static_cast<unsigned char>(stem[end - 1]))) --end;
  std::size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  if (begin == end || end - begin > 15) return -1;
  return std::stoll(stem.substr(begin, end - begin));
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

/// What an implausible calibration's likely causes are, each checked where the data allow
/// it by solving again (rigid, method best) with the cause undone: the wording says which
/// change makes the residuals plausible, or that none of the checked ones does.
std::vector<std::string> likelyCauses(const Dataset& dataset,
                                      const std::vector<Measured, Eigen::aligned_allocator<Measured>>& measured,
                                      const AlignedVector<HandEyeObservation>& obs, HandEyeOptions opt) {
  opt.method = HandEyeMethod::Best;
  opt.leave_one_out = false;
  opt.covariance = false;
  const bool estimate_p = !opt.sphere_center.has_value();
  std::vector<std::string> found, checked;
  auto attempt = [&](const std::string& cause, const std::string& fix, const AlignedVector<HandEyeObservation>& alt) {
    checked.push_back(cause);
    try {
      const HandEyeSolution s = solveHandEye(alt, opt);
      const PlausibilityTest t = testPlausibility(alt, s, opt.setup, opt.max_robot_sigma, unknownsOf(false, "", estimate_p));
      if (t.plausible)
        found.push_back(cause + ": " + fix + " calibrates at rms " + formatSignificant(usedRms(s), 4) + " mm");
    } catch (const Error&) {
      // that alternative does not solve either: not the cause
    }
  };
  // Pairing: scans listed out of their names' numeric order (a shell glob puts 10_x before
  // 1_x), poses paired by position.
  // Re-paired: pose row j (with its role) goes with the scan whose name is j-th by number.
  const std::size_t n = dataset.samples.size();
  std::vector<long long> numbers;
  for (const DatasetSample& d : dataset.samples) numbers.push_back(nameNumber(d.scan));
  // A centres-only row holds its centre and its pose: they cannot be paired wrongly.
  const bool numbered = !dataset.centres_only && std::find(numbers.begin(), numbers.end(), -1) == numbers.end();
  if (numbered && !std::is_sorted(numbers.begin(), numbers.end())) {
    std::vector<std::size_t> order(n);
    for (std::size_t j = 0; j < n; ++j) order[j] = j;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return numbers[a] < numbers[b]; });
    AlignedVector<HandEyeObservation> alt;
    for (std::size_t j = 0; j < n; ++j) {
      const Measured& m = measured[order[j]];
      if (dataset.samples[j].role != Role::Calibrate || !m.ok) continue;
      alt.push_back(m.observation);
      alt.back().T_BE = dataset.samples[j].T_BE;  // the pose and the side of row j
      alt.back().side = dataset.samples[j].side;
    }
    attempt("pairing order (the scans are listed out of their names' numeric order)",
            "pairing the poses with the scans in name order", alt);
  }
  AlignedVector<HandEyeObservation> alt = obs;
  for (HandEyeObservation& o : alt) o.T_BE = o.T_BE.inverse();
  attempt("pose direction (the poses may be flange-from-base, or the convention's frame order reversed)",
          "inverting every pose", alt);
  alt = obs;
  for (HandEyeObservation& o : alt) o.T_BE.linear().transposeInPlace();
  attempt("pose convention (angle order or rotation sense: check poses.convention)",
          "transposing every pose's rotation", alt);
  for (const double k : {1000.0, 0.001}) {
    alt = obs;
    for (HandEyeObservation& o : alt) o.T_BE.translation() *= k;
    attempt(std::string("units (poses in ") + (k > 1 ? "m read as mm" : "mm read as m") + ": check units)",
            std::string("scaling the pose positions by ") + (k > 1 ? "1000" : "1/1000"), alt);
  }
  bool fixed_side = false;  // a measured centre's side is the sign of its y, not a setting
  for (const HandEyeObservation& o : obs) fixed_side |= o.side != kSideAuto && !measuresCentres(dataset);
  if (fixed_side) {
    alt = obs;
    for (HandEyeObservation& o : alt) o.side = kSideAuto;
    attempt("side (center_side fixes the sign of y)", "center_side: auto", alt);
  }
  checked.push_back("sphere radius");
  try {
    const HandEyeModelSolution s = solveHandEyeModel(obs, opt, HandEyeModel::RigidRadius);
    const PlausibilityTest t = testPlausibility(obs, s.solution, opt.setup, opt.max_robot_sigma,
                                                unknownsOf(false, "rigid+radius", estimate_p));
    if (t.plausible && s.sphere_radius_effective)
      found.push_back("sphere radius: the data fit a sphere of radius " + formatSignificant(*s.sphere_radius_effective, 4) +
                      " mm (model rigid+radius, rms " + formatSignificant(usedRms(s.solution), 4) + " mm): check sphere.radius");
  } catch (const Error&) {
  }
  if (found.empty()) {
    std::string list;
    for (const std::string& c : checked) {
      const std::string name = c.substr(0, c.find(" ("));
      if (list.find(name) == std::string::npos) list += (list.empty() ? "" : ", ") + name;
    }
    found.push_back("none of the checked causes (" + list +
                    ") alone explains it: check the robot convention, the pairing of scans with poses and the setup");
  }
  return found;
}

}  // namespace

ProfileFitMethod profileFitMethodFor(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::PaperBaseline: return ProfileFitMethod::LeastSquares;  // eq. (4)
    case HandEyeMethod::Paper: return ProfileFitMethod::PaperTukey;            // eq. (6)-(8)
    case HandEyeMethod::Best: break;
  }
  return ProfileFitMethod::Best;
}

void validateCalibrationOptions(const CalibrationOptions& options) {
  ProfileFitOptions fit;
  static_cast<ProfileFitSettings&>(fit) = options.profile_fit;
  fit.method = profileFitMethodFor(options.method);
  validateProfileFitOptions(fit);
  validateHandEyeSettings(options.hand_eye);
}

ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options,
                                       HandEyeMethod method) {
  ProfileFitOptions fit;
  static_cast<ProfileFitSettings&>(fit) = options.profile_fit;
  fit.method = profileFitMethodFor(method);
  fit.sphere_radius = dataset.sphere_radius;
  return fit;
}

ProfileFitOptions profileFitOptionsFor(const Dataset& dataset, const CalibrationOptions& options) {
  return profileFitOptionsFor(dataset, options, options.method);
}

HandEyeOptions handEyeOptionsFor(const Dataset& dataset, const CalibrationOptions& options) {
  HandEyeOptions solve;
  static_cast<HandEyeSettings&>(solve) = options.hand_eye;
  solve.setup = dataset.setup;
  solve.sphere_center = dataset.sphere_center;
  solve.method = options.method;
  solve.leave_one_out = options.leave_one_out;
  if (dataset.scanner) {
    const double half = dataset.scanner->fov_x_mm / 2;
    solve.bow_curvature_sd = std::max(solve.bow_curvature_sd, dataset.scanner->bow_mm / (half * half));
  }
  // Centres without a stated covariance: a centre's noise is one isotropic variance,
  // estimated as the robot's position component (isotropic in the sensor frame is isotropic
  // in the base frame: the two are one component); no fit covariance is there to scale.
  if (dataset.centres_only && !statesCovariance(dataset)) solve.estimate_profile_scale = false;
  return solve;
}

namespace {

CalibrationResult calibrateScans(const Dataset& dataset, const ScanSource& source, const CalibrationOptions& options) {
  validateCalibrationOptions(options);
  const std::size_t n = dataset.samples.size();
  const ProfileFitOptions fit = profileFitOptionsFor(dataset, options);
  validateProfileFitOptions(fit);

  std::vector<Measured, Eigen::aligned_allocator<Measured>> measured(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (options.progress) options.progress(i, n, dataset.samples[i].scan);
    measured[i] = measureSample(dataset, i, source, fit);
  }

  // The section band (RadiusBand, Liu 2021 sec. 2.1; manifest section_band): per sample
  // whether its fitted r lies in it. paper uses only calibrate samples inside, as the paper
  // collected only those; best keeps every sample, whose covariance weight already says how
  // much an equator-near (y ill-determined) or small (short arc) section is worth.
  const SectionBand band = sectionBandOf(dataset);
  const std::vector<char> in_band = inBandSamples(band, measured);
  // A measured centre has no section: the band does not apply to it.
  const bool band_drops = options.method == HandEyeMethod::Paper && !measuresCentres(dataset);

  // The solver sees the calibrate-role samples that gave a centre (paper: in the band).
  AlignedVector<HandEyeObservation> observations;
  std::vector<std::size_t> obs_sample;
  std::vector<char> out_of_band(n, 0);
  std::size_t n_calibrate = 0, n_out_of_band = 0;
  std::string first_failure;  // of a calibrate sample: the one worth quoting if all failed
  for (std::size_t i = 0; i < n; ++i) {
    if (dataset.samples[i].role != Role::Calibrate) continue;
    ++n_calibrate;
    if (!measured[i].ok) {
      if (first_failure.empty()) first_failure = dataset.samples[i].scan + ": " + measured[i].reason;
      continue;
    }
    if (!measuresCentres(dataset) && !in_band[i]) {
      out_of_band[i] = 1;
      ++n_out_of_band;
      if (band_drops) continue;
    }
    observations.push_back(measured[i].observation);
    obs_sample.push_back(i);
  }
  const std::string band_text =
      "section band [" + formatSignificant(band.getBandLow(), 4) + ", " + formatSignificant(band.getBandHigh(), 4) + "] R";
  if (observations.empty())
    throw DegenerateData(dataset.manifest_path.string() + ": none of the " +
                         std::to_string(n_calibrate) + " calibrate samples gave a sphere centre" +
                         (band_drops && n_out_of_band > 0
                              ? " inside the " + band_text + " (method paper uses only those; manifest key section_band)"
                              : std::string()) +
                         (first_failure.empty() ? "" : " (first: " + first_failure + ")"));
  // Redundancy: the paper's affine solve is refused unless its equations number
  // at least twice its unknowns (3 m >= 2 k: as many residual degrees of freedom as
  // unknowns, so that the fit has something to be checked against). With the sphere centre
  // estimated k = 15 (m >= 10), given k = 12 (m >= 8). Below that it returned errors of
  // 0.3-31 mm with exit 0 on the simulator (paper and hard presets, narrowed bands).
  if (options.method == HandEyeMethod::Paper) {
    const int k = unknownsOf(true, "", !dataset.sphere_center);
    const int need = (2 * k + 2) / 3;
    if (static_cast<int>(observations.size()) < need && dataset.centres_only)
      throw DegenerateData(dataset.manifest_path.string() + ": method paper has " +
                           std::to_string(observations.size()) + " calibrate centres, its affine solve (" +
                           std::to_string(k) + " unknowns) needs at least " + std::to_string(need) +
                           " (twice as many equations as unknowns); use method best");
    if (static_cast<int>(observations.size()) < need)
      throw DegenerateData(dataset.manifest_path.string() + ": method paper has " +
                           std::to_string(observations.size()) + " calibrate samples inside the " + band_text +
                           ", its affine solve (" + std::to_string(k) + " unknowns) needs at least " +
                           std::to_string(need) + " (twice as many equations as unknowns); " +
                           std::to_string(n_out_of_band) +
                           " are outside the band. Widen the manifest's section_band, plan poses with sections "
                           "in the band (spherecal plan), or use method best, which uses every sample");
  }

  const HandEyeOptions solve_options = handEyeOptionsFor(dataset, options);
  if (dataset.centres_only) {
    // Centres-only (docs/formats.md, "Measured centres"): no section radii, so neither the
    // effective radius (d_i = sqrt(R_eff^2 - r_i^2)) nor an unknown sphere radius exists.
    if (options.model == HandEyeModel::RigidRadius || dataset.sphere_radius_estimate)
      throw InvalidInput(dataset.manifest_path.string() + ": " +
                         (dataset.sphere_radius_estimate ? std::string("sphere.radius: estimate")
                                                         : std::string("model rigid+radius")) +
                         " needs sections (scans): a measured centre carries no section radius; use model "
                         "rigid, rigid+scale or affine");
  }
  if (options.method != HandEyeMethod::Best && (options.model || dataset.sphere_radius_estimate))
    throw InvalidInput(dataset.manifest_path.string() + ": " +
                       (options.model ? "model " + toString(*options.model)
                                      : std::string("sphere.radius: estimate")) +
                       " needs method best (method " + toString(options.method) +
                       " is the paper's affine solve)");
  HandEyeSolution solution;
  HandEyeModelSolution models;
  try {
    if (options.method == HandEyeMethod::Best) {
      HandEyeModelOptions model_options;
      model_options.model = options.model;
      model_options.estimate_radius = dataset.sphere_radius_estimate;
      models = solveHandEyeModels(observations, solve_options, model_options);
      solution = models.solution;
    } else {
      solution = solveHandEye(observations, solve_options);
    }
  } catch (const DegenerateData& e) {
    throw DegenerateData(dataset.manifest_path.string() + ": " + e.what() +
                         (band_drops && n_out_of_band > 0
                              ? " (method paper uses the " + std::to_string(observations.size()) +
                                    " calibrate samples inside the " + band_text + "; " +
                                    std::to_string(n_out_of_band) + " are outside: manifest key section_band)"
                              : std::string()));
  } catch (const InvalidInput& e) {
    // The solver says "observation k: ..."; name the scan behind observation k instead.
    std::string what = e.what();
    const std::string tag = "observation ";
    std::size_t k = 0, used = 0;
    if (what.rfind(tag, 0) == 0) {
      try {
        k = std::stoul(what.substr(tag.size()), &used);
      } catch (const std::exception&) {
        used = 0;
      }
    }
    if (used > 0 && k < obs_sample.size())
      what = (dataset.samples[obs_sample[k]].scan_path.string()) + what.substr(tag.size() + used);
    throw InvalidInput(dataset.manifest_path.string() + ": " + what);
  }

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
  result.dataset = dataset.manifest_path.string();
  result.sphere_radius = dataset.sphere_radius;
  result.pose_convention = toString(dataset.convention);
  result.acquired = dataset.acquired;
  result.pose_tool = dataset.pose_tool;
  result.pose_frame = dataset.pose_frame;
  result.notes = solution.notes;
  if (dataset.centres_only)  // the solver's reason names an observation; the dataset's is simpler
    for (std::string& note : result.notes)
      if (note.rfind("model rigid+radius not compared", 0) == 0)
        note = "model rigid+radius not compared: measured centres carry no section radius";
  result.centres_only = dataset.centres_only;
  if (!measuresCentres(dataset)) result.section_band = Eigen::Vector2d(dataset.section_band_low, dataset.section_band_high);
  if (n_out_of_band > 0)
    result.notes.push_back(std::to_string(n_out_of_band) + " calibrate sample(s) outside the " + band_text +
                           (band_drops ? ": not used (method paper uses only sections in the band, Liu 2021 sec. 2.1)"
                                       : ": kept with their covariance weight"));
  if (options.method == HandEyeMethod::Best) {
    result.model = toString(models.model);
    result.sphere_radius_effective = models.sphere_radius_effective;
    result.sphere_radius_effective_sigma = models.sigma_sphere_radius_effective;
    result.scanner_scale = models.scanner_scale;
    result.scanner_scale_sigma = models.sigma_scanner_scale;
    // The table is the leave-one-out's (docs/formats.md, `models`): without it no model was
    // scored, and a 0 mm error would read as a measured one.
    if (options.leave_one_out)
      for (const HandEyeModelScore& sc : models.scores) {
        if (!sc.available) continue;
        ModelScore m;
        m.name = toString(sc.model);
        m.loo_mean = sc.loo_mean;
        m.loo_max = sc.loo_max;
        m.chosen = sc.chosen;
        m.sphere_radius_effective = sc.sphere_radius_effective;
        m.scanner_scale = sc.scanner_scale;
        result.models.push_back(m);
      }
    // Every centre (verify samples, rows) as the chosen model sees it: d from R_eff.
    if (models.sphere_radius_effective)
      for (Measured& m : measured)
        if (m.ok) m.observation = withSphereRadius(m.observation, *models.sphere_radius_effective);
  }

  // Rows: the solver's figures for the samples it saw, an evaluation with its answer for
  // the rest (verify samples, and calibrate samples whose profile gave no centre).
  const Eigen::Matrix3d rotation = solution.transform.rigidPart().linear();
  std::vector<int> solver_index(n, -1);
  for (std::size_t k = 0; k < obs_sample.size(); ++k) solver_index[obs_sample[k]] = static_cast<int>(k);
  std::vector<double> calibrate_residuals, verify_residuals;
  result.samples.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int k = solver_index[i];
    if (k < 0) {
      result.samples.push_back(evaluate(dataset.setup, solution.transform, rotation, solution.sphere_center,
                                        dataset.samples[i], measured[i]));
      if (result.samples.back().role == Role::Verify && measured[i].ok)
        result.samples.back().reason = "verify sample";
      else if (out_of_band[i])
        result.samples.back().reason = "section radius " +
                                       formatSignificant(measured[i].section_radius / band.getSphereRadius(), 4) +
                                       " R outside the " + band_text + " (method paper)";
      markBand(band, result.samples.back(), measured[i].section_radius, in_band[i]);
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
    markBand(band, s, measured[i].section_radius, in_band[i]);
    result.samples.push_back(s);
  }
  for (const SampleResult& s : result.samples)
    if (s.role == Role::Verify && std::isfinite(s.residual)) verify_residuals.push_back(s.residual);
  result.calibrate = stats(calibrate_residuals);
  bool any_verify = false;
  for (const auto& s : dataset.samples) any_verify |= s.role == Role::Verify;
  if (any_verify) result.verify = stats(verify_residuals);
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
  // formats.md, "Limits": a solution holding NaN or inf is refused, never written.
  requireFiniteSolution(result, dataset.manifest_path.string());

  // Plausibility: residuals that no robot within max_robot_sigma explains mean
  // the inputs disagree (pairing, convention, side, units, radius), not a noisy cell.
  AlignedVector<HandEyeObservation> tested = observations;
  if (models.sphere_radius_effective)
    for (HandEyeObservation& o : tested) o = withSphereRadius(o, *models.sphere_radius_effective);
  const PlausibilityTest test =
      testPlausibility(tested, solution, dataset.setup, solve_options.max_robot_sigma,
                       unknownsOf(options.method != HandEyeMethod::Best, result.model, !dataset.sphere_center));
  result.plausibility = PlausibilityRecord{test.chi2, test.limit, test.bound_mm, std::max(test.dof, 0), test.plausible};
  if (!test.plausible && options.check_plausibility) {
    std::string causes;
    for (const std::string& c : likelyCauses(dataset, measured, observations, solve_options))
      causes += (causes.empty() ? "" : "; ") + c;
    result.status = "failed";
    result.failure = "implausible calibration (rms " + formatSignificant(result.calibrate.rms, 4) + " mm): " + test.reason +
                     ". Likely causes: " + causes;
    throw ImplausibleCalibration(dataset.manifest_path.string() + ": " + result.failure, result);
  }
  return result;
}

}  // namespace

CalibrationResult calibrate(const Dataset& dataset, const CalibrationOptions& options) {
  return calibrateScans(dataset, filesOf(dataset), options);
}

CalibrationResult calibrate(const Dataset& dataset, const ProfileSource& source,
                            const CalibrationOptions& options) {
  return calibrateScans(dataset, scansOf(source), options);
}

MeasuredCentres measureCentres(const Dataset& dataset, const ProfileSource& source, const CalibrationOptions& options) {
  validateCalibrationOptions(options);
  if (dataset.centres_only) return {dataset, {}};
  MeasuredCentres out;
  out.dataset = dataset;
  out.dataset.centres_only = true;
  out.dataset.samples.clear();
  const ScanSource scans = scansOf(source);
  const ProfileFitOptions fit = profileFitOptionsFor(dataset, options);
  validateProfileFitOptions(fit);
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

CalibrationResult verifyCalibration(const CalibrationResult& calibration, const Dataset& dataset,
                                    const CalibrationOptions& options) {
  validateCalibrationOptions(options);
  if (calibration.setup != dataset.setup)
    throw InvalidInput(dataset.manifest_path.string() + ": setup " + toString(dataset.setup) +
                       " does not match the calibration's " + toString(calibration.setup));
  HandEyeMethod method = options.method;
  try {
    method = parseHandEyeMethod(calibration.method);
  } catch (const InvalidInput&) {
    // A result from another tool: fit profiles with the default (best) method.
  }
  const ProfileFitOptions fit = profileFitOptionsFor(dataset, options, method);
  validateProfileFitOptions(fit);
  const Eigen::Vector3d p = dataset.sphere_center.value_or(calibration.sphere_center);
  // rigid+radius: the scanner sees the sphere R_eff - R off its certificate; that offset is
  // the scanner's, so it carries to this dataset's sphere (its estimate, when `estimate`).
  std::optional<double> effective;
  if (calibration.sphere_radius_effective) {
    effective = *calibration.sphere_radius_effective;
    if (calibration.sphere_radius && !dataset.sphere_radius_estimate)
      effective = dataset.sphere_radius + (*calibration.sphere_radius_effective - *calibration.sphere_radius);
  }

  CalibrationResult result = calibration;
  result.samples.clear();
  result.dataset = dataset.manifest_path.string();
  result.sphere_radius = dataset.sphere_radius;
  result.pose_convention = toString(dataset.convention);
  result.acquired = dataset.acquired;
  result.pose_tool = dataset.pose_tool;
  result.pose_frame = dataset.pose_frame;
  const ScanSource source = filesOf(dataset);
  const SectionBand band = sectionBandOf(dataset);
  result.centres_only = dataset.centres_only;
  result.section_band.reset();
  if (!measuresCentres(dataset)) result.section_band = Eigen::Vector2d(dataset.section_band_low, dataset.section_band_high);
  std::vector<double> residuals;
  const Eigen::Matrix3d rotation = calibration.transform.rigidPart().linear();
  const std::size_t n = dataset.samples.size();
  std::vector<Measured, Eigen::aligned_allocator<Measured>> measured(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (options.progress) options.progress(i, n, dataset.samples[i].scan);
    measured[i] = measureSample(dataset, i, source, fit);
    if (measured[i].ok && effective) measured[i].observation = withSphereRadius(measured[i].observation, *effective);
  }
  const std::vector<char> in_band = inBandSamples(band, measured);
  for (std::size_t i = 0; i < n; ++i) {
    const Measured& m = measured[i];
    result.samples.push_back(evaluate(dataset.setup, calibration.transform, rotation, p, dataset.samples[i], m));
    markBand(band, result.samples.back(), m.section_radius, in_band[i]);
    if (m.ok) residuals.push_back(result.samples.back().residual);
  }
  result.calibrate = ResidualStats{};
  result.verify = stats(residuals);
  return result;
}

}  // namespace spherecal
