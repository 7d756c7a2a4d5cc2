// SPDX-License-Identifier: BSD-3-Clause
// The module's calibration half: calibrate (from a manifest, as `spherecal calibrate` calls the
// library, or from in-memory samples), the Calibration result, load_result, apply, simulate and
// report.
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "common.h"
#include "spherecal/io/profile.h"
#include "spherecal/calibration/option_flags.h"
#include "spherecal/calibration/apply.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/result.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "spherecal/sim/simulator.h"
#include "spherecal/text.h"

namespace spherecal::python {

namespace {

using ResultPtr = std::shared_ptr<const CalibrationResult>;

/// A calibration result held by Python (immutable: every attribute is read from it).
struct Calibration {
  ResultPtr r;
};

ResultPtr share(CalibrationResult&& result) {
  return std::allocate_shared<CalibrationResult>(Eigen::aligned_allocator<CalibrationResult>(), std::move(result));
}

py::object optVec(const std::optional<Eigen::Vector3d>& v) {
  return v ? py::object(toVector(*v)) : py::object(py::none());
}
py::object optVec2(const std::optional<Eigen::Vector2d>& v) {
  if (!v) return py::none();
  py::array_t<double> a(2);
  a.mutable_data()[0] = v->x();
  a.mutable_data()[1] = v->y();
  return a;
}
template <typename T>
py::object opt(const std::optional<T>& v) {
  return v ? py::cast(*v) : py::object(py::none());
}

py::dict statsDict(const ResidualStats& s) {
  py::dict d;
  d["count"] = s.count;
  d["rms"] = s.rms;
  d["mean"] = s.mean;
  d["max"] = s.max;
  return d;
}

/// calibrate's options from the keyword arguments, with `spherecal calibrate`'s checks and
/// messages (tools/calibrate.cpp names the options as the command spells them).
CalibrationOptions makeOptions(const std::string& method, const std::optional<std::string>& model,
                               std::optional<double> robot_sigma, std::optional<double> max_robot_sigma,
                               std::optional<double> gate, bool leave_one_out, bool fast_loo,
                               bool estimate_robot_rotation) {
  CalibrationOptions options;
  try {
    options.method = parseHandEyeMethod(method);
  } catch (const InvalidInput& e) {  // named as the CLI's option, as --model below
    throw InvalidInput(std::string("--method: ") + e.what());
  }
  if (fast_loo && !leave_one_out)  // as the CLI's --no-loo and --fast-loo
    throw InvalidInput("fast_loo: needs the leave-one-out (leave_one_out=False skips it)");
  options.leave_one_out = leave_one_out;
  options.fast_leave_one_out = fast_loo;
  options.hand_eye.estimate_robot_rotation = estimate_robot_rotation;  // --estimate-robot-rotation
  if (model) {
    try {
      options.model = parseHandEyeModel(*model);
    } catch (const InvalidInput& e) {
      throw InvalidInput(std::string("--model: ") + e.what());
    }
  }
  if (robot_sigma) {  // an override: the dataset's own estimate is not used
    options.hand_eye.robot_sigma = *robot_sigma;
    options.hand_eye.estimate_robot_sigma = false;
  }
  if (max_robot_sigma) options.hand_eye.max_robot_sigma = *max_robot_sigma;
  if (gate) options.hand_eye.outlier_gate = *gate;
  try {
    if (gate) requireMethodBest(options.method, "outlier_gate", "a gate");
    validateCalibrationOptions(options);
  } catch (const InvalidOption& e) {
    const std::string& f = e.field();
    const char* flag = calibrateOptionFlag(f);
    if (!flag) throw;
    throw InvalidInput(std::string(flag) + ": " + e.what());
  }
  return options;
}

/// Runs calibrate() without the GIL; an implausible calibration raises
/// ImplausibleCalibrationError carrying the (failed) Calibration, as the CLI still writes it.
Calibration runCalibration(const Dataset& dataset, const ProfileSource* source, const CalibrationOptions& options,
                           const std::string& dataset_name) {
  CalibrationResult result;
  std::string refused;
  {
    py::gil_scoped_release nogil;
    try {
      result = source ? calibrate(dataset, *source, options) : calibrate(dataset, options);
    } catch (const ImplausibleCalibration& e) {
      result = e.result();
      refused = e.what();
    }
  }
  result.dataset = dataset_name;
  Calibration c{share(std::move(result))};
  if (!refused.empty()) {
    py::object cls = py::reinterpret_borrow<py::object>(exceptions().implausible);
    py::object err = cls(cliMessage(refused));
    err.attr("calibration") = py::cast(c);
    PyErr_SetObject(exceptions().implausible, err.ptr());
    throw py::error_already_set();
  }
  return c;
}

Calibration calibrateManifest(py::object manifest, const std::string& method, std::optional<std::string> model,
                              std::optional<double> robot_sigma, std::optional<double> max_robot_sigma,
                              std::optional<double> gate, bool leave_one_out, bool fast_loo, bool estimate_robot_rotation) {
  const std::string shown = fspath(manifest);
  Dataset dataset;
  {
    py::gil_scoped_release nogil;
    dataset = loadDataset(shown);
  }
  const CalibrationOptions options = makeOptions(method, model, robot_sigma, max_robot_sigma, gate, leave_one_out, fast_loo,
                                                 estimate_robot_rotation);
  return runCalibration(dataset, nullptr, options, shown);
}

/// A dataset in memory: the manifest's fields as arguments, one (points, pose[, extras]) per
/// sample. Errors name the argument (`samples[3]: ...`).
struct MemoryDataset {
  Dataset dataset;
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> clouds;
};

MemoryDataset memoryDataset(py::sequence samples, const std::string& setup, double radius,
                            const std::string& convention, std::optional<Eigen::Vector3d> sphere_center,
                            const std::string& center_side, const std::string& units,
                            const std::string& dataset_name, const std::string& sensor) {
  MemoryDataset md;
  Dataset& ds = md.dataset;
  ds.setup = parseSetup(setup, "setup");
  ds.sensor = parseSensorKind(sensor, "sensor");
  if (units != "mm" && units != "m") throw InvalidInput("units: unknown units " + quoteInput(units) + ", expected mm or m");
  ds.units = units;
  ds.unit_scale = units == "m" ? 1000.0 : 1.0;
  ds.sphere_radius = radius * ds.unit_scale;
  if (!(ds.sphere_radius > 0) || !(ds.sphere_radius <= 1000))
    throw InvalidInput("radius: must be > 0 and at most 1000 mm, got " + messageNumber(ds.sphere_radius) + " mm");
  if (sphere_center) {
    ds.sphere_center = *sphere_center * ds.unit_scale;
    if (!(ds.sphere_center->cwiseAbs().maxCoeff() <= kMaxLengthMm))
      throw InvalidInput("sphere_center: outside the plausible range +-" + messageNumber(kMaxLengthMm) + " mm");
  }
  ds.center_side = parseSide(center_side, "center_side", true);
  ds.convention = parsePoseConvention(convention, "convention");
  // Messages name the dataset as `dataset` gives it, else as this function (not ": ...").
  ds.manifest_path = dataset_name.empty() ? "calibrate_samples" : dataset_name;
  const std::size_t n = py::len(samples);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string where = "samples[" + std::to_string(i) + "]";
    py::object item = samples[i];
    py::object points, pose;
    py::dict extra;
    if (py::isinstance<py::dict>(item)) {
      extra = item.cast<py::dict>();
      if (!extra.contains("points") || !extra.contains("pose"))
        throw InvalidInput(where + ": a dict needs the keys 'points' and 'pose'");
      points = extra["points"];
      pose = extra["pose"];
    } else {
      const std::string type = py::str(py::type::of(item).attr("__name__"));
      if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item))
        throw InvalidInput(where + ": expected (points, pose), (points, pose, {scan, role, side}) or a dict, got " + type);
      py::sequence t = item.cast<py::sequence>();
      if (py::len(t) < 2 || py::len(t) > 3)
        throw InvalidInput(where + ": expected (points, pose) or (points, pose, {scan, role, side})");
      points = t[0];
      pose = t[1];
      if (py::len(t) == 3) {
        if (!py::isinstance<py::dict>(t[2]))
          throw InvalidInput(where + ": the third item must be a dict {scan, role, side}, got " +
                             std::string(py::str(py::type::of(t[2]).attr("__name__"))));
        extra = t[2].cast<py::dict>();
      }
    }
    for (const auto& kv : extra) {
      const std::string k = py::str(kv.first);
      if (k != "points" && k != "pose" && k != "scan" && k != "role" && k != "side")
        throw InvalidInput(where + ": unknown key " + quoteInput(k) + " (expected one of points, pose, role, scan, side)");
    }
    DatasetSample s;
    s.line = static_cast<int>(i) + 1;
    char name[32];
    std::snprintf(name, sizeof name, "sample %03zu", i);
    s.scan = extra.contains("scan") ? py::str(extra["scan"]).cast<std::string>() : std::string(name);
    s.scan_path = s.scan;
    s.T_BE = poseFromObject(pose, ds.convention, ds.unit_scale, where + ": pose");
    if (extra.contains("role")) s.role = parseRole(py::str(extra["role"]), where + ": role");
    s.side = extra.contains("side") ? parseSide(py::str(extra["side"]), where + ": side", false) : ds.center_side;
    try {
      const std::string shown = where + ": points";
      const bool cloud = ds.sensor == SensorKind::Cloud;
      InputPoints in = inputPointsScaled(points, shown, ds.unit_scale, cloud ? YColumn::Keep : YColumn::Report);
      if (cloud && in.columns != 3)
        throw InvalidInput(shown + ": a 3D cloud (sensor \"cloud\") needs an (N, 3) array of x, y, z, got (N, 2)");
      // A 3D cloud given as a profile was fitted as its projection on the laser plane: an
      // "implausible calibration" with residuals of 200 mm, not a reason.
      if (!cloud && spreadsOutOfPlane(in))
        throw InvalidInput(shown + ": a 3D cloud (its y spreads over at least a tenth of its x or z spread), "
                                   "not a laser profile: pass sensor=\"cloud\"");
      md.clouds.push_back(std::move(in.cloud));
    } catch (const EmptyProfile&) {
      // As a scan without a finite point in calibrate(manifest): a rejected sample with its
      // reason, not an invalid dataset.
      md.clouds.push_back(pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>());
    }
    ds.samples.push_back(s);
  }
  if (ds.samples.empty()) throw InvalidInput("samples: no samples");
  return md;
}

Calibration calibrateSamples(py::sequence samples, const std::string& setup, double radius,
                             const std::string& convention, std::optional<Eigen::Vector3d> sphere_center,
                             const std::string& center_side, const std::string& units, const std::string& method,
                             std::optional<std::string> model, std::optional<double> robot_sigma,
                             std::optional<double> max_robot_sigma, std::optional<double> gate, bool leave_one_out,
                             bool fast_loo, bool estimate_robot_rotation, const std::string& dataset_name, const std::string& sensor) {
  const MemoryDataset md =
      memoryDataset(samples, setup, radius, convention, sphere_center, center_side, units, dataset_name, sensor);
  const CalibrationOptions options = makeOptions(method, model, robot_sigma, max_robot_sigma, gate, leave_one_out, fast_loo,
                                                 estimate_robot_rotation);
  const ProfileSource source = [&md](std::size_t i) { return md.clouds.at(i); };
  return runCalibration(md.dataset, &source, options, dataset_name);
}

// --- simulate --------------------------------------------------------------------------------

struct SimData {
  std::shared_ptr<const SimulatedDataset> sim;
};

py::dict truthDict(const SimTruth& t) {
  py::dict d;
  d["setup"] = toString(t.setup);
  d["preset"] = t.preset;
  d["seed"] = t.seed;
  d["transform"] = toArray(t.T_true.matrix());
  d["sphere_center"] = toVector(t.sphere_center);
  d["sphere_radius_true"] = t.sphere_radius_true;
  d["sphere_radius_nominal"] = t.sphere_radius_nominal;
  py::list samples;
  for (const SimTruth::Sample& s : t.samples) {
    py::dict e;
    e["scan"] = s.scan;
    e["role"] = toString(s.role);
    e["pose"] = toArray(s.T_BE_true.matrix());
    e["center_scanner"] = toVector(s.center_scanner);
    e["section_radius"] = s.section_radius;
    e["side"] = sideToString(s.side);
    e["gross_pose_error"] = s.gross_pose_error;
    samples.append(e);
  }
  d["samples"] = samples;
  return d;
}

void registerSample(py::module_& m) {
  py::class_<SampleResult>(m, "Sample", "One row of a result's `samples:` (docs/formats.md): a profile's residual and fate.")
      .def_readonly("scan", &SampleResult::scan, "the scan as written in the poses CSV (or the sample's name)")
      .def_property_readonly("role", [](const SampleResult& s) { return toString(s.role); }, "calibrate or verify")
      .def_readonly("used", &SampleResult::used, "took part in the solve")
      .def_readonly("reason", &SampleResult::reason, "why not used ('' when used)")
      .def_readonly("section_radius", &SampleResult::section_radius, "r, mm (nan: no circle)")
      .def_property_readonly("center_scanner", [](const SampleResult& s) { return toVector(s.center_scanner); }, "c_i, mm")
      .def_property_readonly("side", [](const SampleResult& s) { return sideToString(s.side); }, "+y or -y: the sign used for c_i.y")
      .def_readonly("residual", &SampleResult::residual, "e_i, mm (nan when not computed)")
      .def_readonly("weight", &SampleResult::weight, "final solver weight (0 when rejected)")
      .def_property_readonly("residual_vector", [](const SampleResult& s) { return optVec(s.residual_vector); },
                             "e_i as a vector in the scanner frame, mm (None without a centre)")
      .def_property_readonly("threshold", [](const SampleResult& s) { return opt(s.threshold); },
                             "the rejection threshold the residual was held against, mm")
      .def_property_readonly("r_over_R", [](const SampleResult& s) { return opt(s.r_over_R); }, "the section radius as a fraction of the sphere radius")
      .def_property_readonly("in_band", [](const SampleResult& s) { return opt(s.in_band); }, "r / R lies in the section band")
      .def("__repr__", [](const SampleResult& s) {
        return "<spherecal.Sample " + s.scan + " " + toString(s.role) + (s.used ? " used" : " unused") +
               " residual " + formatFixed(s.residual, 4) + (s.reason.empty() ? "" : " (" + s.reason + ")") + ">";
      });
}

/// The calibration's solution: transform, setup, method, sphere centre and their uncertainty.
void registerCalibrationSolution(py::class_<Calibration>& cls) {
  cls.def_property_readonly("matrix", [](const Calibration& c) { return toArray(c.r->transform.matrix()); },
                             "4x4: scanner into base (eye-to-hand) or flange (eye-in-hand), with any scale")
      .def_property_readonly("rigid", [](const Calibration& c) { return c.r->transform.isRigid(); },
                             "True when matrix is a rigid motion (method best, models rigid / rigid+radius)")
      .def_property_readonly("rigid_matrix", [](const Calibration& c) { return toArray(c.r->transform.rigidPart().matrix()); },
                             "4x4: the nearest rigid motion (the matrix itself when rigid)")
      .def_property_readonly("setup", [](const Calibration& c) { return toString(c.r->setup); }, "eye-to-hand or eye-in-hand")
      .def_property_readonly("method", [](const Calibration& c) { return c.r->method; }, "best, paper or paper-baseline")
      .def_property_readonly("model", [](const Calibration& c) { return c.r->model; }, "best's model ('' for paper)")
      .def_property_readonly("status", [](const Calibration& c) { return c.r->status; }, "ok or failed")
      .def_property_readonly("failure", [](const Calibration& c) { return c.r->failure; }, "why a calibration was refused ('' when ok)")
      .def_property_readonly("dataset", [](const Calibration& c) { return c.r->dataset; }, "the manifest path as given (the result's dataset:)")
      .def_property_readonly("notes", [](const Calibration& c) { return c.r->notes; }, "what the solver decided on its own, in words")
      .def_property_readonly("sphere_center", [](const Calibration& c) { return toVector(c.r->sphere_center); },
                             "p_E (eye-to-hand) or p_B (eye-in-hand), mm")
      .def_property_readonly("sphere_center_estimated", [](const Calibration& c) { return c.r->sphere_center_estimated; }, "True when the manifest gave no sphere.center")
      .def_property_readonly("sigmas", [](const Calibration& c) {
        py::dict d;
        d["translation_mm"] = optVec(c.r->sigma_translation_mm);
        d["rotation_deg"] = optVec(c.r->sigma_rotation_deg);
        d["sphere_center_mm"] = optVec(c.r->sigma_sphere_center_mm);
        return d;
      }, "one-sigma uncertainty: translation_mm, rotation_deg (about the parent's x, y, z), sphere_center_mm")
      .def_property_readonly("covariance", [](const Calibration& c) -> py::object {
        const CalibrationResult& r = *c.r;
        if (r.covariance) {  // the solve's own, rotation rows and columns turned into degrees
          Eigen::Matrix<double, 9, 9> cov = *r.covariance;
          const double deg = 180.0 / 3.14159265358979323846;
          cov.topRows<3>() *= deg;
          cov.leftCols<3>() *= deg;
          return toArray(cov);
        }
        if (!r.sigma_translation_mm || !r.sigma_rotation_deg || !r.sigma_sphere_center_mm) return py::none();
        Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();
        for (int i = 0; i < 3; ++i) {
          cov(i, i) = std::pow((*r.sigma_rotation_deg)[i], 2);
          cov(3 + i, 3 + i) = std::pow((*r.sigma_translation_mm)[i], 2);
          cov(6 + i, 6 + i) = std::pow((*r.sigma_sphere_center_mm)[i], 2);
        }
        return toArray(cov);
      }, "9x9 covariance of (rotation deg about the parent's x, y, z; translation mm; sphere\n"
         "centre mm), the solve's own with its off-diagonal terms. A result read back with\n"
         "load_result carries standard deviations only: then the squares of `sigmas` on the\n"
         "diagonal (off-diagonal zero, not estimated). None without sigmas.");
}

/// The residuals, leave-one-out figures and models, and the result's methods (to_yaml, ...).
void registerCalibrationResiduals(py::class_<Calibration>& cls) {
  cls.def_property_readonly("residuals", [](const Calibration& c) { return c.r->samples; },
                             "per sample (the result's samples:, in CSV order): Sample objects with the\n"
                             "residual, weight, used and the reason a sample was not used")
      .def_property_readonly("residual_array", [](const Calibration& c) {
        py::array_t<double> a(static_cast<py::ssize_t>(c.r->samples.size()));
        for (std::size_t i = 0; i < c.r->samples.size(); ++i) a.mutable_data()[i] = c.r->samples[i].residual;
        return a;
      }, "e_i of every sample, mm (nan where not computed)")
      .def_property_readonly("residual_stats", [](const Calibration& c) {
        py::dict d;
        d["calibrate"] = statsDict(c.r->calibrate);
        if (c.r->verify) d["verify"] = statsDict(*c.r->verify);
        return d;
      }, "the result's residuals: {calibrate: {count, rms, mean, max}, verify: ...}")
      .def_property_readonly("leave_one_out", [](const Calibration& c) -> py::object {
        if (!c.r->loo_mean) return py::none();
        py::dict d;
        d["mean"] = *c.r->loo_mean;
        d["max"] = opt(c.r->loo_max);
        d["folds"] = c.r->loo_folds_from_full ? "from-full" : "cold";
        return d;
      }, "{mean, max, folds}: each sample's prediction error when left out of the solve, mm (None: not\n"
         "run); folds: \"cold\" (each fold solved from scratch) or \"from-full\" (fast_loo)")
      .def_property_readonly("models", [](const Calibration& c) {
        py::list l;
        for (const ModelScore& s : c.r->models) {
          py::dict d;
          d["name"] = s.name;
          d["loo_mean"] = s.loo_mean;
          d["loo_max"] = s.loo_max;
          d["chosen"] = s.chosen;
          d["sphere_radius_effective"] = opt(s.sphere_radius_effective);
          d["scanner_scale"] = optVec2(s.scanner_scale);
          l.append(d);
        }
        return l;
      }, "best's candidate models with their honest leave-one-out (mm) and which was chosen")
      .def_property_readonly("condition_number", [](const Calibration& c) { return c.r->condition_number; }, "observability figure of the solve (large: poorly conditioned poses)")
      .def_property_readonly("sphere_radius", [](const Calibration& c) { return opt(c.r->sphere_radius); }, "the manifest's sphere radius R, mm")
      .def_property_readonly("sphere_radius_estimated", [](const Calibration& c) { return c.r->sphere_radius_estimated; }, "True when the manifest's sphere.radius was estimate (sphere_radius is then its nominal)")
      .def_property_readonly("sphere_radius_solved_at", [](const Calibration& c) { return opt(c.r->sphere_radius_solved_at); }, "after a radius estimate that ran again at its estimate: the radius of the last run, mm (None otherwise)")
      .def_property_readonly("sphere_radius_effective_sigma", [](const Calibration& c) { return opt(c.r->sphere_radius_effective_sigma); }, "model rigid+radius: the standard deviation of R_eff, mm (None otherwise)")
      .def_property_readonly("sphere_radius_effective", [](const Calibration& c) { return opt(c.r->sphere_radius_effective); }, "model rigid+radius: the effective radius R_eff, mm (None otherwise)")
      .def_property_readonly("scanner_scale", [](const Calibration& c) { return optVec2(c.r->scanner_scale); }, "model rigid+scale: [s_x, s_z] (None otherwise)")
      .def_property_readonly("robot_noise", [](const Calibration& c) -> py::object {
        if (!c.r->robot_noise) return py::none();
        const RobotNoiseRecord& n = *c.r->robot_noise;
        py::dict d;
        d["sigma"] = n.sigma_mm;
        d["estimated"] = n.estimated;
        d["prior"] = n.prior_mm;
        d["samples"] = n.samples;
        d["dof"] = n.dof;
        d["profile_scale"] = n.profile_scale;
        d["rotation_sigma"] = opt(n.rotation_sigma_deg);  // deg; None unless estimated
        return d;
      }, "best: the robot noise model the solve's whitening used (docs/formats.md, robot_noise)")
      .def_property_readonly("plausibility", [](const Calibration& c) -> py::object {
        if (!c.r->plausibility) return py::none();
        const PlausibilityRecord& p = *c.r->plausibility;
        py::dict d;
        d["chi2"] = p.chi2;
        d["dof"] = p.dof;
        d["limit"] = p.limit;
        d["bound"] = p.bound_mm;
        d["passed"] = p.passed;
        return d;
      }, "best: the plausibility test {chi2, dof, limit, bound, passed} (docs/formats.md)")
      .def("to_yaml", [](const Calibration& c, py::object path) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        writeResult(*c.r, p);
      }, py::arg("path"), "Write the result file, atomically, exactly as `spherecal calibrate -o` writes it.")
      .def("yaml", [](const Calibration& c) { return resultToYaml(*c.r); }, "The result file's text.")
      .def("__repr__", [](const Calibration& c) {
        const CalibrationResult& r = *c.r;
        return "<spherecal.Calibration " + toString(r.setup) + " " + r.method + (r.model.empty() ? "" : " " + r.model) +
               ", calibrate rms " + formatFixed(r.calibrate.rms, 4) + " mm over " + std::to_string(r.calibrate.count) +
               " samples, status " + r.status + ">";
      });
}

void registerCalibrationClass(py::module_& m) {
  py::class_<Calibration> cls(m, "Calibration",
                          "A calibration result: what `spherecal calibrate` writes (docs/formats.md,\n"
                          "\"Calibration result\"). Lengths in mm. to_yaml() writes the CLI's file.");
  registerCalibrationSolution(cls);
  registerCalibrationResiduals(cls);
  m.def("load_result", [](py::object path) {
        const std::string p = fspath(path);
        CalibrationResult r;
        {
          py::gil_scoped_release nogil;
          r = readResult(p);
        }
        return Calibration{share(std::move(r))};
      }, py::arg("path"), "Read a result file (`spherecal calibrate -o`, Calibration.to_yaml) back into a Calibration.");
}

py::array_t<double> applyPy(const Calibration& c, py::handle points, py::handle pose, const std::string& convention) {
  const PoseConvention conv = parsePoseConvention(convention, "convention");
  const Eigen::Isometry3d T_BE = poseFromObject(pose, conv, 1.0, "pose");
  const Eigen::Matrix4d M = scannerToTarget(c.r->setup, c.r->transform, T_BE);
  const InputPoints in = inputPoints(points, "points");
  py::array_t<double> out({static_cast<py::ssize_t>(in.rows), py::ssize_t(3)});
  double* o = out.mutable_data();
  {
    py::gil_scoped_release nogil;
    std::fill(o, o + 3 * in.rows, std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < in.cloud->size(); ++k) {
      const pcl::PointXYZI& p = (*in.cloud)[k];
      const Eigen::Vector4d q = M * Eigen::Vector4d(p.x, 0.0, p.z, 1.0);
      const std::size_t row = in.index.empty() ? k : in.index[k];
      o[3 * row] = q.x();
      o[3 * row + 1] = q.y();
      o[3 * row + 2] = q.z();
    }
  }
  return out;
}

/// The simulated dataset's manifest facts, poses, profiles and labels.
void registerSimulatedData(py::class_<SimData>& cls) {
  cls.def_property_readonly("setup", [](const SimData& s) { return toString(s.sim->dataset.setup); }, "eye-to-hand or eye-in-hand")
      .def_property_readonly("sphere_radius", [](const SimData& s) { return s.sim->dataset.sphere_radius; }, "the nominal radius written to the manifest, mm")
      .def_property_readonly("sphere_center", [](const SimData& s) -> py::object {
        return s.sim->dataset.sphere_center ? py::object(toVector(*s.sim->dataset.sphere_center)) : py::object(py::none());
      }, "the manifest's sphere centre (None: estimated)")
      .def_property_readonly("scans", [](const SimData& s) {
        std::vector<std::string> v;
        for (const DatasetSample& d : s.sim->dataset.samples) v.push_back(d.scan);
        return v;
      }, "the scans' names as in the poses CSV")
      .def_property_readonly("roles", [](const SimData& s) {
        std::vector<std::string> v;
        for (const DatasetSample& d : s.sim->dataset.samples) v.push_back(toString(d.role));
        return v;
      }, "calibrate or verify, per sample")
      .def_property_readonly("sides", [](const SimData& s) {
        std::vector<std::string> v;
        for (const DatasetSample& d : s.sim->dataset.samples) v.push_back(sideToString(d.side));
        return v;
      }, "+y, -y or auto, per sample")
      .def_property_readonly("poses", [](const SimData& s) {
        py::list l;
        for (const DatasetSample& d : s.sim->dataset.samples) l.append(toArray(d.T_BE.matrix()));
        return l;
      }, "the reported robot poses T_BE, 4x4 (mm)")
      .def_property_readonly("profiles", [](const SimData& s) {
        py::list l;
        for (const auto& c : s.sim->profiles) l.append(cloudView(c));
        return l;
      }, "one read-only (N, 3) float32 view per sample (finite points, mm)")
      .def_property_readonly("labels", [](const SimData& s) {
        py::list l;
        for (const auto& v : s.sim->labels) {
          py::array_t<std::uint8_t> a(static_cast<py::ssize_t>(v.size()));
          for (std::size_t i = 0; i < v.size(); ++i) a.mutable_data()[i] = static_cast<std::uint8_t>(v[i]);
          l.append(a);
        }
        return l;
      }, "per profile, per pixel: 0 none, 1 sphere, 2 spike, 3 end cluster, 4 end bump, 5 background, 6 clutter");
}

/// Its truth, and the dataset as samples or calibrated in memory.
void registerSimulatedUse(py::class_<SimData>& cls) {
  cls.def_property_readonly("truth", [](const SimData& s) { return truthDict(s.sim->truth); },
                             "the ground truth: transform (4x4), sphere_center, radii, per-sample true poses and centres")
      .def("samples", [](const SimData& s) {
        py::list l;
        const Dataset& ds = s.sim->dataset;
        for (std::size_t i = 0; i < ds.samples.size(); ++i) {
          py::dict extra;
          extra["scan"] = ds.samples[i].scan;
          extra["role"] = toString(ds.samples[i].role);
          if (ds.samples[i].side != Side::Auto) extra["side"] = sideToString(ds.samples[i].side);
          l.append(py::make_tuple(cloudView(s.sim->profiles[i]), toArray(ds.samples[i].T_BE.matrix()), extra));
        }
        return l;
      }, "[(points, pose 4x4, {scan, role, side}), ...]: what calibrate_samples takes")
      .def("calibrate", [](const SimData& s, const std::string& method, std::optional<std::string> model,
                           std::optional<double> robot_sigma, std::optional<double> max_robot_sigma,
                           std::optional<double> gate, bool leave_one_out, bool fast_loo, bool estimate_robot_rotation) {
        const CalibrationOptions o = makeOptions(method, model, robot_sigma, max_robot_sigma, gate, leave_one_out,
                                                 fast_loo, estimate_robot_rotation);
        const auto sim = s.sim;
        const ProfileSource source = [sim](std::size_t i) -> pcl::PointCloud<pcl::PointXYZI>::ConstPtr {
          return sim->profiles.at(i);
        };
        return runCalibration(sim->dataset, &source, o, "");
      }, py::arg("method") = "best", py::arg("model") = py::none(), py::arg("robot_sigma") = py::none(),
         py::arg("max_robot_sigma") = py::none(), py::arg("gate") = py::none(), py::arg("leave_one_out") = true, py::arg("fast_loo") = false,
         py::arg("estimate_robot_rotation") = false,
         "Calibrate from the profiles in memory (the poses as simulated, not rounded to a CSV).")
      .def("write", [](const SimData& s, py::object dir, const std::string& convention, const std::string& encoding,
                       const std::string& units) {
        const std::string d = fspath(dir);
        const PoseConvention c = parsePoseConvention(convention, "--convention");
        PcdEncoding e;
        if (encoding == "ascii") e = PcdEncoding::Ascii;
        else if (encoding == "binary") e = PcdEncoding::Binary;
        else if (encoding == "binary_compressed") e = PcdEncoding::BinaryCompressed;
        else throw InvalidInput("--encoding: unknown encoding '" + encoding + "', expected ascii, binary or binary_compressed");
        if (units != "mm" && units != "m") throw InvalidInput("--units: unknown unit '" + units + "', expected mm or m");
        py::gil_scoped_release nogil;
        writeSimulatedDataset(*s.sim, d, c, e, units);
      }, py::arg("dir"), py::arg("convention") = "quaternion", py::arg("encoding") = "binary", py::arg("units") = "mm",
         "Write dataset.yaml, poses.csv, scans/ and truth.yaml into `dir`, as `spherecal simulate` does.");
}

void registerSimulate(py::module_& m) {
  py::class_<SimData> cls(m, "SimulatedDataset",
                      "A simulated dataset in memory (`spherecal simulate`): reported poses, profiles,\n"
                      "per-point labels and the ground truth.");
  registerSimulatedData(cls);
  registerSimulatedUse(cls);
  m.def("simulate", [](const std::string& preset, std::uint64_t seed, std::optional<int> n_calibrate,
                       std::optional<int> n_verify, bool given_center) {
        SimConfig cfg = simPreset(preset);
        if (n_calibrate) cfg.n_calibrate = *n_calibrate;
        if (n_verify) cfg.n_verify = *n_verify;
        cfg.robot.gross_errors = std::min(cfg.robot.gross_errors, cfg.n_calibrate);
        cfg.write_sphere_center = given_center;
        SimData out;
        {
          py::gil_scoped_release nogil;
          out.sim = std::make_shared<const SimulatedDataset>(simulate(cfg, seed));
        }
        return out;
      }, py::arg("preset") = "paper", py::arg("seed") = 1, py::arg("n_calibrate") = py::none(),
        py::arg("n_verify") = py::none(), py::arg("given_center") = false,
        "A simulated dataset with its truth, in memory; the arguments are `spherecal simulate`'s\n"
        "(--preset, --seed, --calibrate, --verify, --given-center). simulate_presets() lists presets.");
  m.def("simulate_presets", [] {
    std::vector<std::string> names = simPresetNames();
    for (const std::string& n : simCloudPresetNames()) names.push_back(n);
    return names;
  }, "The simulator's preset names: the laser-profile presets, then the depth-camera ones.");
}

}  // namespace

void registerCalibration(py::module_& m) {
  registerSample(m);
  registerCalibrationClass(m);
  registerSimulate(m);
  m.def("calibrate", &calibrateManifest, py::arg("manifest"), py::arg("method") = "best",
        py::arg("model") = py::none(), py::arg("robot_sigma") = py::none(), py::arg("max_robot_sigma") = py::none(),
        py::arg("gate") = py::none(), py::arg("leave_one_out") = true, py::arg("fast_loo") = false, py::arg("estimate_robot_rotation") = false,
        R"doc(Calibrate a dataset manifest, as `spherecal calibrate MANIFEST` does (the same library calls,
so to_yaml() writes the CLI's result file byte for byte).

method: "best" (default), "paper" or "paper-baseline". model (best): "rigid", "rigid+radius",
"rigid+scale" or "affine" (default: chosen by leave-one-out). robot_sigma: the robot's position
noise in mm (default: estimated from the data). max_robot_sigma: the plausibility bound (default
1 mm). gate: best's outlier gate (default 4.03). leave_one_out=False is `--no-loo`,
fast_loo=True `--fast-loo` (the models' folds from the full solutions: faster, but up to 88 %
off on sets of 6-20 samples; to_yaml() then writes leave_one_out.folds: from-full).
estimate_robot_rotation=True is `--estimate-robot-rotation` (the robot's orientation noise as its
own component; robot_noise["rotation_sigma"] then gives it in deg when the poses separate it).
The GIL is released during the fits and the solve.
Raises InvalidInputError / IoError / DegenerateDataError with the CLI's message, and
ImplausibleCalibrationError (the CLI's exit 5) whose .calibration is the failed result.)doc");
  m.def("calibrate_samples", &calibrateSamples, py::arg("samples"), py::arg("setup"), py::arg("radius"),
        py::arg("convention") = "quaternion", py::arg("sphere_center") = py::none(), py::arg("center_side") = "+y",
        py::arg("units") = "mm", py::arg("method") = "best", py::arg("model") = py::none(),
        py::arg("robot_sigma") = py::none(), py::arg("max_robot_sigma") = py::none(), py::arg("gate") = py::none(),
        py::arg("leave_one_out") = true, py::arg("fast_loo") = false, py::arg("estimate_robot_rotation") = false, py::arg("dataset") = "",
        py::arg("sensor") = "profile",
        R"doc(Calibrate from samples in memory, for scans that never touch disk: the manifest's fields as
arguments and one (points, pose) or (points, pose, {"scan", "role", "side"}) per sample (or a
dict with those keys and "points", "pose"). points as for fit_profile; pose a 4x4 T_BE or
[x, y, z, rotation values...] in `convention`. setup: "eye-to-hand" or "eye-in-hand"; radius
the sphere's (units); sphere_center None: estimated; center_side "+y", "-y" or "auto"; units
"mm" or "m". sensor: "profile" (line-laser profiles in the laser plane, y ignored; a sample
whose y spreads over a tenth of its x or z spread is refused as a 3D cloud) or "cloud" (depth
camera clouds, (N, 3) x, y, z: the sphere fitted in 3D, as a manifest with sensor: cloud).
Other arguments as calibrate(); `dataset` is written as the result's dataset.
With the scans' points and the CSV's poses this equals calibrate(manifest).)doc");
  m.def("apply", &applyPy, py::arg("calibration"), py::arg("points"), py::arg("pose"),
        py::arg("convention") = "quaternion",
        "One profile into the flange (eye-to-hand) or base (eye-in-hand) frame, as `spherecal apply`:\n"
        "points as for fit_profile (in the laser plane, y = 0), pose the sample's T_BE (4x4 or values\n"
        "in `convention`). Returns (N, 3) float64, computed in double; rows skipped as non-finite are nan\n"
        "(points without any finite row raise InvalidInputError, as fit_profile does).");
  m.def("report", [](const Calibration& c, py::object path, py::object dataset) {
        const std::string out = fspath(path);
        std::optional<Dataset> ds;
        ReportOptions options;
        options.dataset_hint = "--dataset MANIFEST";
        std::optional<std::string> manifest;
        if (!dataset.is_none()) manifest = fspath(dataset);
        py::gil_scoped_release nogil;
        if (manifest) ds = loadDataset(*manifest);
        // As `spherecal report`: a transform with a NaN is refused, and so is a path that is one
        // of the dataset's files (report(cal, "dataset.yaml") replaced the manifest).
        requireFiniteSolution(*c.r, "calibration");
        refuseInputAsOutput("path", out, ds ? datasetInputs(*ds) : NamedInputs{});
        writeCalibrationReport(*c.r, ds ? &*ds : nullptr, out, options);
      }, py::arg("calibration"), py::arg("path"), py::arg("dataset") = py::none(),
        "Write the HTML calibration report (`spherecal report RESULT --dataset MANIFEST -o PATH`);\n"
        "with `dataset` (the manifest) it shows every profile with its fitted circle. The dataset\n"
        "must be the one calibrated: the same samples with the same scan names (a calibration\n"
        "of calibrate_samples names its samples \"sample 000\", ... unless each gives its \"scan\").");
}

}  // namespace spherecal::python
