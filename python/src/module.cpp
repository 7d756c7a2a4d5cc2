// SPDX-License-Identifier: BSD-3-Clause
// `import spherecal`: the module's entry point, its exceptions, points and poses from Python,
// and fit_profile (the per-profile step of `calibrate`, as `spherecal fit` runs it).
// calibration.cpp holds calibrate, results, apply, simulate and report.
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pcl/console/print.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "common.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/geometry/scanner_transform.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/profile.h"
#include "spherecal/json/fit_json.h"
#include "spherecal/text.h"

namespace spherecal::python {

namespace {

Exceptions g_exceptions;

PyObject* newException(const char* name, const char* doc, std::initializer_list<PyObject*> bases) {
  py::tuple t(bases.size());
  std::size_t i = 0;
  for (PyObject* b : bases) t[i++] = py::reinterpret_borrow<py::object>(b);
  PyObject* cls = PyErr_NewExceptionWithDoc(name, doc, t.ptr(), nullptr);
  if (!cls) throw py::error_already_set();
  return cls;  // owned for the life of the process (module state is never torn down)
}

/// A numpy buffer format we read in place: native float32 or float64.
int floatSize(const py::buffer_info& info) {
  std::string f = info.format;
  if (!f.empty() && (f[0] == '<' || f[0] == '=' || f[0] == '@')) f.erase(0, 1);
  if (f == "f" && info.itemsize == 4) return 4;
  if (f == "d" && info.itemsize == 8) return 8;
  return 0;
}

std::string shapeText(const py::buffer_info& info) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < info.ndim; ++i) s += (i ? ", " : "") + std::to_string(info.shape[i]);
  return s + (info.ndim == 1 ? ",)" : ")");
}

bool isPath(py::handle obj) {
  return py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__");
}

std::string fspath(py::handle obj) {
  return py::str(py::module_::import("os").attr("fspath")(obj)).cast<std::string>();
}

// --- points ---------------------------------------------------------------------------------

/// Reads rows of a 2-D float buffer into `out` (mm), as io/profile.cpp's emit does for a PCD's
/// points: non-finite x or z skipped, beyond kMaxLengthMm refused, y = 0, intensity 0.
template <typename T>
void readRows(const py::buffer_info& info, double unit_scale, const std::string& shown, InputPoints& out) {
  const auto* base = static_cast<const char*>(info.ptr);
  const py::ssize_t n = info.shape[0], s0 = info.strides[0], s1 = info.strides[1];
  const py::ssize_t zcol = info.shape[1] == 3 ? 2 : 1;
  // Written in place (resized once, trimmed at the end): push_back per point cost more than
  // the reading.
  auto& pts = out.cloud->points;
  pts.resize(static_cast<std::size_t>(n));
  std::size_t k = 0;
  bool identity = true;
  for (py::ssize_t i = 0; i < n; ++i) {
    const char* row = base + i * s0;
    T xv, zv;
    std::memcpy(&xv, row, sizeof(T));
    std::memcpy(&zv, row + zcol * s1, sizeof(T));
    double x = static_cast<double>(xv), z = static_cast<double>(zv);
    if (!std::isfinite(x) || !std::isfinite(z)) {
      if (identity) {  // from here on the cloud's points and the rows differ
        identity = false;
        out.index.resize(k);
        for (std::size_t j = 0; j < k; ++j) out.index[j] = static_cast<std::uint32_t>(j);
      }
      continue;
    }
    x *= unit_scale;
    z *= unit_scale;
    if (!(std::abs(x) <= kMaxLengthMm && std::abs(z) <= kMaxLengthMm))
      throw InvalidInput(shown + ": point " + std::to_string(i) + ": (x, z) = (" + messageNumber(x) + ", " +
                         messageNumber(z) + ") mm, outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                         " mm (docs/formats.md, \"Limits\")");
    pcl::PointXYZI& q = pts[k++];
    q.x = static_cast<float>(x);
    q.y = 0.0f;  // formats.md: points are in the laser plane, y is ignored
    q.z = static_cast<float>(z);
    q.intensity = 0.0f;
    if (!identity) out.index.push_back(static_cast<std::uint32_t>(i));
  }
  pts.resize(k);
}

}  // namespace

const Exceptions& exceptions() { return g_exceptions; }

std::string cliMessage(const std::string& what) {
  constexpr std::size_t kMaxChars = 2000;  // the CLI's cap on its one stderr line
  std::string out;
  for (const char c : what) {
    if (out.size() >= kMaxChars) return out + "...";
    out += c == '\n' ? std::string("\\n") : c == '\r' ? std::string("\\r") : std::string(1, c);
  }
  return out;
}

InputPoints inputPointsScaled(py::handle points, const std::string& shown, double unit_scale) {
  py::object obj = py::reinterpret_borrow<py::object>(points);
  // open3d.geometry.PointCloud: its `points` (Vector3dVector) exports a float64 N x 3 buffer.
  if (!py::isinstance<py::buffer>(obj) && py::hasattr(obj, "points")) obj = obj.attr("points");
  py::buffer_info info;
  bool direct = false;
  if (py::isinstance<py::buffer>(obj)) {
    info = py::reinterpret_borrow<py::buffer>(obj).request();  // a view, never a copy
    direct = floatSize(info) != 0;
  }
  if (!direct) {  // lists, integer arrays, ...: numpy converts (a copy, of what was no float array)
    py::object arr;
    try {
      arr = py::array_t<double, py::array::forcecast>::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    if (!arr) {
      PyErr_Clear();
      throw InvalidInput(shown + ": expected an array of shape (N, 3) or (N, 2) of numbers, got " +
                         std::string(py::str(py::type::of(points).attr("__name__"))));
    }
    obj = arr;
    info = py::reinterpret_borrow<py::buffer>(obj).request();
  }
  if (info.ndim != 2 || (info.shape[1] != 2 && info.shape[1] != 3))
    throw InvalidInput(shown + ": expected an array of shape (N, 3) (x, y, z) or (N, 2) (x, z), got shape " +
                       shapeText(info));
  InputPoints out;
  out.rows = static_cast<std::size_t>(info.shape[0]);
  out.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  {
    py::gil_scoped_release nogil;  // `obj` and `info` keep the buffer alive
    if (floatSize(info) == 4)
      readRows<float>(info, unit_scale, shown, out);
    else
      readRows<double>(info, unit_scale, shown, out);
  }
  if (out.cloud->empty())
    throw InvalidInput(shown + ": no finite point (" + std::to_string(out.rows) + " points" +
                       (out.rows ? ", all NaN or inf)" : ")"));
  out.cloud->width = static_cast<std::uint32_t>(out.cloud->size());
  out.cloud->height = 1;
  out.cloud->is_dense = true;
  return out;
}

InputPoints inputPoints(py::handle points, const std::string& shown) {
  return inputPointsScaled(points, shown, 1.0);
}

Eigen::Isometry3d poseFromObject(py::handle pose, PoseConvention convention, double unit_scale,
                                 const std::string& shown) {
  py::array_t<double, py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::forcecast>::ensure(pose);
  } catch (const py::error_already_set&) {
  }
  if (!a) {
    PyErr_Clear();
    throw InvalidInput(shown + ": expected a 4x4 matrix or [x, y, z, rotation values...], got " +
                       std::string(py::str(py::type::of(pose).attr("__name__"))));
  }
  if (a.ndim() == 2 && a.shape(0) == 4 && a.shape(1) == 4) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = a.at(r, c);
    m.topRightCorner<3, 1>() *= unit_scale;
    return ScannerTransform::fromMatrix(m, ScannerTransform::Kind::Rigid, shown).isometry();
  }
  const std::vector<std::string> columns = rotationColumns(convention);
  if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != 3 + columns.size()) {
    std::string expected = "x, y, z";
    for (const std::string& c : columns) expected += ", " + c;
    throw InvalidInput(shown + ": expected a 4x4 matrix or the " + std::to_string(3 + columns.size()) +
                       " values " + expected + " (convention " + toString(convention) + ")");
  }
  Eigen::Vector3d t;
  const char* names[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    t[i] = unit_scale * a.at(i);
    if (!(std::abs(t[i]) <= kMaxLengthMm))
      throw InvalidInput(shown + ": " + names[i] + ": " + messageNumber(t[i]) + " mm is outside the plausible range +-" +
                         messageNumber(kMaxLengthMm) + " mm (docs/formats.md, \"Limits\")");
  }
  std::vector<double> values;
  for (std::size_t i = 0; i < columns.size(); ++i) values.push_back(a.at(3 + i));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  try {
    T.linear() = rotationFromValues(convention, values);
  } catch (const InvalidInput& e) {
    throw InvalidInput(shown + ": " + e.what());
  }
  T.translation() = t;
  return T;
}

py::array_t<double> toArray(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) w(r, c) = m(r, c);
  return a;
}

py::array_t<double> toVector(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  auto w = a.mutable_unchecked<1>();
  for (int i = 0; i < 3; ++i) w(i) = v[i];
  return a;
}

py::array_t<float> cloudView(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud) {
  // x, y, z of each PCL point, in place: a strided view that keeps the cloud alive.
  auto* keep = new pcl::PointCloud<pcl::PointXYZI>::ConstPtr(cloud);
  py::capsule owner(keep, [](void* p) { delete static_cast<pcl::PointCloud<pcl::PointXYZI>::ConstPtr*>(p); });
  const auto n = static_cast<py::ssize_t>(cloud->size());
  const float* data = n ? &cloud->points[0].x : nullptr;
  py::array_t<float> a({n, py::ssize_t(3)}, {py::ssize_t(sizeof(pcl::PointXYZI)), py::ssize_t(sizeof(float))},
                       data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

namespace {

// --- fit_profile -----------------------------------------------------------------------------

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
    Profile p = loadProfile(shown);
    out->rows = p.cloud->size();
    cloud = p.cloud;
  } else {
    shown = name ? *name : std::string("points");
    if (name) out->ctx.scan = *name;
    InputPoints in = inputPoints(points, shown);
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

void registerFit(py::module_& m) {
  py::class_<FitResult>(m, "FitResult",
                        "One profile's fit, as `spherecal fit --json` reports it (each key of that\n"
                        "object is an attribute here; to_dict() is the object itself), plus the\n"
                        "circle's and centre's covariances and boolean masks over the input rows.\n"
                        "Lengths in the points' units (mm).")
      .def_property_readonly("scan", [](const FitResult& f) -> py::object {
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
      }, "standard deviations of the centre's x, y, z")
      // Beyond the JSON object.
      .def_property_readonly("circle", [](const FitResult& f) {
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

  m.def("fit_profile", &fitProfilePy, py::arg("points"), py::arg("radius"), py::arg("side") = "+y",
        py::arg("method") = "best", py::arg("final_tuning") = py::none(), py::arg("name") = py::none(),
        R"doc(Fit one laser profile: circle, section radius, sphere centre, outliers.

points: an (N, 3) array (x, y, z in the scanner frame; y is ignored) or (N, 2) array (x, z),
  float32 or float64 (read in place, any strides), an open3d.geometry.PointCloud, or the path
  of a PCD file (read as `spherecal fit` reads it). Rows with a non-finite x or z are skipped.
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

void registerPoses(py::module_& m) {
  m.def("pose_from", [](py::object values, const std::string& convention, double unit_scale) {
        const PoseConvention c = parsePoseConvention(convention, "convention");
        return toArray(poseFromObject(values, c, unit_scale, "pose").matrix());
      }, py::arg("values"), py::arg("convention") = "quaternion", py::arg("unit_scale") = 1.0,
        R"doc(A robot pose T_BE (flange into base) as a 4x4 float64 array, from the values of one poses-CSV
row: [x, y, z, rotation values...] in `convention` (quaternion|abb: qw,qx,qy,qz;
quaternion-xyzw; kuka: a,b,c deg; fanuc|yaskawa: w,p,r deg; staubli: rx,ry,rz deg; ur: rotation
vector rad; matrix: r11..r33), with the CSV reader's checks (quaternion norm within 1e-3,
orthonormal matrix, angle limits). x, y, z are multiplied by unit_scale (1000 for metres).
A 4x4 rigid matrix is accepted as it is. docs/formats.md, "Robot pose conventions".)doc");
  m.def("pose_to", [](const Eigen::Matrix4d& T, const std::string& convention) {
        const PoseConvention c = parsePoseConvention(convention, "convention");
        const Eigen::Isometry3d iso = ScannerTransform::fromMatrix(T, ScannerTransform::Kind::Rigid, "pose").isometry();
        std::vector<double> v = {iso.translation().x(), iso.translation().y(), iso.translation().z()};
        for (const double r : rotationToValues(c, iso.linear())) v.push_back(r);
        return v;
      }, py::arg("matrix"), py::arg("convention") = "quaternion",
        "The inverse of pose_from: [x, y, z, rotation values...] of a rigid 4x4 in `convention`,\n"
        "written as the simulator writes poses (qw >= 0, Euler middle angle in [-90, 90] deg).");
  m.def("pose_conventions", [] {
        std::vector<std::string> names;
        for (const PoseConvention c : allPoseConventions()) names.push_back(toString(c));
        return names;
      }, "The pose conventions' names (aliases abb, yaskawa are accepted too).");
  m.def("rotation_columns", [](const std::string& convention) {
        return rotationColumns(parsePoseConvention(convention, "convention"));
      }, py::arg("convention"), "The poses CSV's rotation columns of `convention`, in order.");
}

}  // namespace

}  // namespace spherecal::python

PYBIND11_MODULE(_spherecal, m) {
  namespace sp = spherecal::python;
  namespace py = pybind11;
  // PCL's console messages would print beside the exceptions (the CLI silences them too).
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  m.doc() = "spherecal's C++ library, bound with pybind11 (import spherecal, not this module).";
  m.attr("__version__") = spherecal::version();
  sp::Exceptions& ex = sp::g_exceptions;
  ex.error = sp::newException("spherecal.Error", "A spherecal call could not do its job.", {PyExc_Exception});
  ex.invalid_input = sp::newException("spherecal.InvalidInputError",
                                      "Invalid input (the CLI's exit 2): the message names the file, row or key.",
                                      {ex.error, PyExc_ValueError});
  ex.degenerate = sp::newException("spherecal.DegenerateDataError",
                                   "The data cannot determine the answer (no circle, degenerate poses).",
                                   {ex.error, PyExc_ValueError});
  ex.io = sp::newException("spherecal.IoError", "A file is missing or unreadable.", {ex.error, PyExc_OSError});
  ex.implausible = sp::newException(
      "spherecal.ImplausibleCalibrationError",
      "The calibration fails the plausibility test (the CLI's exit 5); .calibration holds it, status failed.",
      {ex.error});
  m.attr("Error") = py::handle(ex.error);
  m.attr("InvalidInputError") = py::handle(ex.invalid_input);
  m.attr("DegenerateDataError") = py::handle(ex.degenerate);
  m.attr("IoError") = py::handle(ex.io);
  m.attr("ImplausibleCalibrationError") = py::handle(ex.implausible);
  py::register_exception_translator([](std::exception_ptr p) {
    const sp::Exceptions& e = sp::exceptions();
    try {
      if (p) std::rethrow_exception(p);
    } catch (const spherecal::InvalidInput& x) {
      PyErr_SetString(e.invalid_input, sp::cliMessage(x.what()).c_str());
    } catch (const spherecal::DegenerateData& x) {
      PyErr_SetString(e.degenerate, sp::cliMessage(x.what()).c_str());
    } catch (const spherecal::IoError& x) {
      PyErr_SetString(e.io, sp::cliMessage(x.what()).c_str());
    } catch (const spherecal::Error& x) {
      PyErr_SetString(e.error, sp::cliMessage(x.what()).c_str());
    }
  });
  sp::registerFit(m);
  sp::registerPoses(m);
  sp::registerCalibration(m);
}
