// SPDX-License-Identifier: BSD-3-Clause
// fit_profile and load_profile: one profile's fit as `spherecal fit --json` reports it
// (FitResult), from a PCD path or points in memory.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "common.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/json/fit_json.h"
#include "spherecal/text.h"

namespace spherecal::python {

namespace {

/// The result of fit_profile: the library's measurement, kept whole, and what maps its point
/// indices back to the caller's rows. Attributes are read from it on access (nothing is
/// converted that the caller does not ask for).
struct FitResult {
  ProfileMeasurement m;
  FitJsonContext ctx;
  std::size_t rows = 0;
  std::vector<std::uint32_t> index;  ///< empty: cloud point i is input row i
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

  std::size_t row(int cloud_index) const {
    return index.empty() ? static_cast<std::size_t>(cloud_index) : index[static_cast<std::size_t>(cloud_index)];
  }
  py::array_t<bool> mask(const pcl::Indices& ids) const {
    py::array_t<bool> a(static_cast<py::ssize_t>(rows));
    bool* p = a.mutable_data();
    std::fill(p, p + rows, false);
    for (const int i : ids) p[row(i)] = true;
    return a;
  }
  py::array_t<std::int64_t> rowsOf(const pcl::Indices& ids) const {
    py::array_t<std::int64_t> a(static_cast<py::ssize_t>(ids.size()));
    std::int64_t* p = a.mutable_data();
    for (std::size_t k = 0; k < ids.size(); ++k) p[k] = static_cast<std::int64_t>(row(ids[k]));
    return a;
  }
  Eigen::Matrix3d centerCovariance() const {
    return ctx.side == Side::Auto ? m.section.covariance : covarianceWithSide(m.observation, ctx.side);
  }
};

ProfileFitMethod parseFitMethod(const std::string& text) {
  if (text == "least-squares") return ProfileFitMethod::LeastSquares;
  if (text == "paper") return ProfileFitMethod::PaperTukey;
  if (text == "best") return ProfileFitMethod::Best;
  throw InvalidInput("--method: unknown method '" + text + "', expected least-squares, paper or best");
}

std::unique_ptr<FitResult> fitProfilePy(py::object points, double radius, const std::string& side_text,
                                        const std::string& method, std::optional<double> final_tuning,
                                        std::optional<std::string> name) {
  // The CLI's checks, in its order and with its words (tools/fit.cpp).
  if (!(radius > 0) || !std::isfinite(radius))
    throw InvalidInput("--radius: " + formatFixed(radius, 4) + ", expected a sphere radius > 0");
  const Side side = parseSide(side_text, "--side", true);
  ProfileFitOptions o;
  o.method = parseFitMethod(method);
  o.sphere_radius = radius;
  if (final_tuning) o.final_tuning = *final_tuning;
  auto out = std::make_unique<FitResult>();
  out->ctx = {"", method, radius, side};
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr cloud;
  std::string shown;
  if (isPath(points)) {  // a PCD file, read as `spherecal fit` reads it
    shown = fspath(points);
    out->ctx.scan = name ? *name : shown;
    py::gil_scoped_release nogil;
    // `spherecal fit` takes a scan whose y spreads for a 3D cloud (looksLikeCloud); this fits
    // profiles only, so such a scan is refused rather than fitted as its projection.
    if (looksLikeCloud(loadCloud(shown)))
      throw InvalidInput(shown + ": a 3D cloud (its y spreads over at least a tenth of its x or z spread), not a "
                         "laser profile: fit it with `spherecal fit " + shown + " --sensor cloud`, or calibrate "
                         "a manifest with sensor: cloud");
    Profile p = loadProfile(shown);
    out->rows = p.cloud->size();
    cloud = p.cloud;
  } else {
    shown = name ? *name : std::string("points");
    if (name) out->ctx.scan = *name;
    InputPoints in = inputPointsScaled(points, shown, 1.0, YColumn::Report);
    // As a PCD path above: an array whose y spreads is a 3D cloud (a depth camera's, an
    // Open3D scene), and its projection on the laser plane fits a circle that means nothing.
    if (spreadsOutOfPlane(in))
      throw InvalidInput(shown + ": a 3D cloud (its y spreads over at least a tenth of its x or z spread), not a "
                         "laser profile (a profile's y is 0): give its x and z as an (N, 2) array to fit the "
                         "projection, or fit the cloud with `spherecal fit FILE --sensor cloud` or "
                         "calibrate_samples(..., sensor=\"cloud\")");
    out->rows = in.rows;
    out->index = std::move(in.index);
    cloud = in.cloud;
  }
  {
    py::gil_scoped_release nogil;
    out->m = measureProfile(*cloud, o, Eigen::Isometry3d::Identity(), side);
  }
  if (!out->m.ok) throw DegenerateData(shown + ": " + out->m.reason);
  return out;
}

py::object orNone(double v) { return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none()); }

py::array_t<double> vec(std::initializer_list<double> v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

/// FitResult's attributes named as the keys of `spherecal fit --json`, each read from the
/// measurement on access.
void registerFitResultKeys(py::class_<FitResult>& cls) {
  cls.def_property_readonly("scan", [](const FitResult& f) -> py::object {
        return f.ctx.scan.empty() ? py::object(py::none()) : py::object(py::str(f.ctx.scan));
      }, "the profile's name: the PCD path, the `name` given, or None")
      .def_property_readonly("method", [](const FitResult& f) { return f.ctx.method; }, "least-squares, paper or best")
      .def_property_readonly("points", [](const FitResult& f) { return f.m.fit.points; }, "finite points fitted")
      .def_property_readonly("used_points", [](const FitResult& f) { return f.m.fit.used_points; },
                             "points entering the final fit (after trimming and segmentation)")
      .def_property_readonly("inliers", [](const FitResult& f) { return f.m.fit.fit.inliers; },
                             "number of inliers (weight > 0); inlier_mask says which")
      .def_property_readonly("outliers", [](const FitResult& f) { return f.m.fit.outliers; }, "points - inliers")
      .def_property_readonly("section_radius", [](const FitResult& f) { return f.m.fit.fit.circle.r; },
                             "r, the fitted circle's radius")
      .def_property_readonly("section_radius_sigma", [](const FitResult& f) {
        return std::sqrt(std::max(f.m.fit.fit.covariance(2, 2), 0.0));
      }, "standard deviation of r")
      .def_property_readonly("circle_center", [](const FitResult& f) {
        return vec({f.m.fit.fit.circle.x, f.m.fit.fit.circle.z});
      }, "[x_c, z_c] in the laser plane")
      .def_property_readonly("rms", [](const FitResult& f) { return f.m.fit.fit.rms; },
                             "RMS of the inliers' distances to the circle")
      .def_property_readonly("sigma", [](const FitResult& f) { return f.m.fit.fit.sigma; },
                             "the robust noise estimate of the last iteration")
      .def_property_readonly("iterations", [](const FitResult& f) { return f.m.fit.fit.iterations; }, "iterations of the final fit")
      .def_property_readonly("converged", [](const FitResult& f) { return f.m.fit.fit.converged; }, "the final fit converged")
      .def_property_readonly("residual_correlation", [](const FitResult& f) { return orNone(f.m.fit.residual_correlation); },
                             "best: the residuals' correlation along the arc that set the final tuning (None otherwise)")
      .def_property_readonly("final_tuning", [](const FitResult& f) { return orNone(f.m.fit.final_tuning); },
                             "best: the Tukey tuning of the final fit (None for the paper's methods)")
      .def_property_readonly("sphere_radius", [](const FitResult& f) { return f.ctx.sphere_radius; }, "R as given")
      .def_property_readonly("side", [](const FitResult& f) { return sideToString(f.ctx.side); }, "+y, -y or auto")
      .def_property_readonly("plane_distance", [](const FitResult& f) { return f.m.section.d; },
                             "d = sqrt(R^2 - r^2), the laser plane's distance from the sphere centre")
      .def_property_readonly("clipped", [](const FitResult& f) { return f.m.section.clipped; },
                             "r exceeded R within noise: d set to 0")
      .def_property_readonly("center_scanner", [](const FitResult& f) -> py::object {
        if (f.ctx.side == Side::Auto) return py::none();
        return toVector(Eigen::Vector3d(centerWithSide(f.m.observation, f.ctx.side)));
      }, "the sphere centre (x_c, +-d, z_c) in the scanner frame; None for side auto (see centers)")
      .def_property_readonly("center_sigma", [](const FitResult& f) {
        return toVector(Eigen::Vector3d(f.m.section.covariance.diagonal().cwiseMax(0.0).cwiseSqrt()));
      }, "standard deviations of the centre's x, y, z");
}

/// Beyond the JSON object: covariances, the arrays over the input rows, to_json / to_dict.
void registerFitResultArrays(py::class_<FitResult>& cls) {
  cls.def_property_readonly("circle", [](const FitResult& f) {
        const Circle& c = f.m.fit.fit.circle;
        return vec({c.x, c.z, c.r});
      }, "[x_c, z_c, r]")
      .def_property_readonly("circle_covariance", [](const FitResult& f) { return toArray(f.m.fit.fit.covariance); },
                             "3x3 covariance of (x_c, z_c, r)")
      .def_property_readonly("covariance", [](const FitResult& f) { return toArray(f.centerCovariance()); },
                             "3x3 covariance of center_scanner (side auto: of (x_c, d, z_c))")
      .def_property_readonly("centers", [](const FitResult& f) {
        Eigen::Matrix<double, 2, 3> c;
        c.row(0) = centerWithSide(f.m.observation, Side::Plus).transpose();
        c.row(1) = centerWithSide(f.m.observation, Side::Minus).transpose();
        return toArray(c);
      }, "2x3: the centre for side +y (row 0) and -y (row 1)")
      .def_property_readonly("kept_mask", [](const FitResult& f) { return f.mask(f.m.fit.kept); },
                             "bool array over the input rows: the points the final fit saw")
      .def_property_readonly("inlier_mask", [](const FitResult& f) { return f.mask(f.m.fit.inliers); },
                             "bool array over the input rows: the inliers")
      .def_property_readonly("kept", [](const FitResult& f) { return f.rowsOf(f.m.fit.kept); },
                             "input row numbers of the kept points (the order of weights)")
      .def_property_readonly("weights", [](const FitResult& f) {
        const std::vector<double>& w = f.m.fit.fit.weights;
        py::array_t<double> a(static_cast<py::ssize_t>(w.size()));
        std::copy(w.begin(), w.end(), a.mutable_data());
        return a;
      }, "the final fit's weights in [0, 1], one per kept point")
      .def("to_json", [](const FitResult& f, int indent) { return fitJson(f.m, f.ctx, indent); },
           py::arg("indent") = 2,
           "The object `spherecal fit --json` prints, as text (the library's one serialiser).")
      .def("to_dict", [](const FitResult& f) {
        return py::module_::import("json").attr("loads")(fitJson(f.m, f.ctx, -1));
      }, "The `spherecal fit --json` object as a dict, key for key and value for value.")
      .def("__repr__", [](const FitResult& f) {
        const Circle& c = f.m.fit.fit.circle;
        return "<spherecal.FitResult " + f.ctx.method + ": circle (" + formatFixed(c.x, 4) + ", " +
               formatFixed(c.z, 4) + ") r " + formatFixed(c.r, 4) + ", " + std::to_string(f.m.fit.fit.inliers) +
               " of " + std::to_string(f.m.fit.points) + " points inliers, rms " + formatFixed(f.m.fit.fit.rms, 5) + ">";
      });
}

void registerFitResult(py::module_& m) {
  py::class_<FitResult> cls(m, "FitResult",
                        "One profile's fit, as `spherecal fit --json` reports it (each key of that\n"
                        "object is an attribute here; to_dict() is the object itself), plus the\n"
                        "circle's and centre's covariances and boolean masks over the input rows.\n"
                        "Lengths in the points' units (mm).");
  registerFitResultKeys(cls);
  registerFitResultArrays(cls);
}

}  // namespace

void registerFit(py::module_& m) {
  registerFitResult(m);
  m.def("fit_profile", &fitProfilePy, py::arg("points"), py::arg("radius"), py::arg("side") = "+y",
        py::arg("method") = "best", py::arg("final_tuning") = py::none(), py::arg("name") = py::none(),
        R"doc(Fit one laser profile: circle, section radius, sphere centre, outliers.

points: an (N, 3) array (x, y, z in the scanner frame; a profile's y, 0 or nearly, is
  ignored) or (N, 2) array (x, z),
  float32 or float64 (read in place, any strides), an open3d.geometry.PointCloud, or the path
  of a PCD file (read as `spherecal fit` reads it). Points that `spherecal fit` takes for a 3D
  cloud (y spreading over at least a tenth of the x or z spread) are refused, as an array or
  a file: this fits profiles (an (N, 2) array of x, z fits a projection on purpose). Rows
  with a non-finite x or z are skipped.
  Points are held as float32, as a PCD stores them.
radius: the sphere radius R (> 0, the points' units).
side: "+y", "-y" (the side of the laser plane holding the centre) or "auto" (center_scanner
  is then None; `centers` holds both candidates).
method: "best" (default), "paper" or "least-squares" (docs/methods-fit.md).
final_tuning: best's wider final tuning (default 5).
name: the profile's name in messages and in `scan`.

Returns a FitResult whose attributes are the keys of `spherecal fit --json` (to_dict() gives
that object), plus covariances and masks over the input rows. The GIL is released while the
points are read and fitted.
Raises InvalidInputError (a ValueError) for bad arguments or points, DegenerateDataError (a
ValueError) when the profile gives no circle, IoError for an unreadable file; messages are the
CLI's.)doc");

  m.def("load_profile", [](py::object path, double unit_scale) {
        const std::string shown = fspath(path);
        pcl::PointCloud<pcl::PointXYZI>::ConstPtr cloud;
        {
          py::gil_scoped_release nogil;
          cloud = loadProfile(shown, unit_scale).cloud;
        }
        return cloudView(cloud);
      }, py::arg("path"), py::arg("unit_scale") = 1.0,
        R"doc(Read a PCD profile as spherecal does: the finite points, in mm (times unit_scale; 1000 for a
`units: m` dataset), y = 0. Returns a read-only (N, 3) float32 array viewing the loaded cloud
(no copy). Raises IoError / InvalidInputError naming the file, as the CLI.)doc");
}

}  // namespace spherecal::python
