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


// --- points ---------------------------------------------------------------------------------

/// Reads rows of a 2-D float buffer into `out` (mm), as io/profile.cpp's emit does for a PCD's
/// points: non-finite x or z skipped, beyond kMaxLengthMm refused, y = 0, intensity 0.
template <typename T>
void readRows(const py::buffer_info& info, double unit_scale, YColumn y_column, const std::string& shown,
              InputPoints& out) {
  const auto* base = static_cast<const char*>(info.ptr);
  const py::ssize_t n = info.shape[0], s0 = info.strides[0], s1 = info.strides[1];
  const py::ssize_t zcol = info.shape[1] == 3 ? 2 : 1;
  const bool has_y = info.shape[1] == 3;
  const bool keep_y = has_y && y_column == YColumn::Keep, report_y = has_y && y_column == YColumn::Report;
  // Written in place (resized once, trimmed at the end): push_back per point cost more than
  // the reading.
  auto& pts = out.cloud->points;
  pts.resize(static_cast<std::size_t>(n));
  std::size_t k = 0;
  bool identity = true;
  for (py::ssize_t i = 0; i < n; ++i) {
    const char* row = base + i * s0;
    T xv, yv = 0, zv;
    std::memcpy(&xv, row, sizeof(T));
    if (keep_y || report_y) std::memcpy(&yv, row + s1, sizeof(T));
    std::memcpy(&zv, row + zcol * s1, sizeof(T));
    double x = static_cast<double>(xv), y = keep_y ? static_cast<double>(yv) : 0.0, z = static_cast<double>(zv);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      if (identity) {  // from here on the cloud's points and the rows differ
        identity = false;
        out.index.resize(k);
        for (std::size_t j = 0; j < k; ++j) out.index[j] = static_cast<std::uint32_t>(j);
      }
      continue;
    }
    x *= unit_scale;
    y *= unit_scale;
    z *= unit_scale;
    if (!(std::abs(x) <= kMaxLengthMm && std::abs(z) <= kMaxLengthMm))
      throw InvalidInput(shown + ": point " + std::to_string(i) + ": (x, z) = (" + messageNumber(x) + ", " +
                         messageNumber(z) + ") mm, outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                         " mm (docs/formats.md, \"Limits\")");
    if (!(std::abs(y) <= kMaxLengthMm))
      throw InvalidInput(shown + ": point " + std::to_string(i) + ": y = " + messageNumber(y) +
                         " mm, outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                         " mm (docs/formats.md, \"Limits\")");
    pcl::PointXYZI& q = pts[k++];
    q.x = static_cast<float>(x);
    q.y = static_cast<float>(y);  // 0 unless keep_y (formats.md: a profile's y is ignored)
    q.z = static_cast<float>(z);
    q.intensity = 0.0f;
    if (report_y) out.y.push_back(static_cast<double>(yv) * unit_scale);
    if (!identity) out.index.push_back(static_cast<std::uint32_t>(i));
  }
  pts.resize(k);
}

}  // namespace

const Exceptions& exceptions() { return g_exceptions; }

bool isPath(py::handle obj) {
  return py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__");
}

std::string fspath(py::handle obj) {
  return py::str(py::module_::import("os").attr("fspath")(obj)).cast<std::string>();
}

std::string cliMessage(const std::string& what) {
  constexpr std::size_t kMaxChars = 2000;  // the CLI's cap on its one stderr line
  std::string out;
  for (const char c : what) {
    if (out.size() >= kMaxChars) return out + "...";
    out += c == '\n' ? std::string("\\n") : c == '\r' ? std::string("\\r") : std::string(1, c);
  }
  return out;
}

InputPoints inputPointsScaled(py::handle points, const std::string& shown, double unit_scale, YColumn y_column) {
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
  out.columns = static_cast<int>(info.shape[1]);
  out.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  {
    py::gil_scoped_release nogil;  // `obj` and `info` keep the buffer alive
    if (floatSize(info) == 4)
      readRows<float>(info, unit_scale, y_column, shown, out);
    else
      readRows<double>(info, unit_scale, y_column, shown, out);
  }
  if (out.cloud->empty())
    throw EmptyProfile(shown + ": no finite point (" + std::to_string(out.rows) + " points" +
                       (out.rows ? ", all NaN or inf)" : ")"));
  out.cloud->width = static_cast<std::uint32_t>(out.cloud->size());
  out.cloud->height = 1;
  out.cloud->is_dense = true;
  return out;
}

InputPoints inputPoints(py::handle points, const std::string& shown) {
  return inputPointsScaled(points, shown, 1.0);
}

bool spreadsOutOfPlane(const InputPoints& in) {
  if (in.y.size() != in.cloud->size()) return false;  // an (N, 2) array: no y
  std::vector<double> x, z;
  for (const pcl::PointXYZI& p : *in.cloud) x.push_back(p.x), z.push_back(p.z);
  return ySpreadsOutOfPlane(x, in.y, z);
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
    // The value form's checks (the CSV reader's): finite, and the position within the limits.
    if (!m.allFinite()) throw InvalidInput(shown + ": the 4x4 matrix has a non-finite entry");
    const char* names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i)
      if (!(std::abs(m(i, 3)) <= kMaxLengthMm))
        throw InvalidInput(shown + ": " + names[i] + ": " + messageNumber(m(i, 3)) + " mm is outside the plausible range +-" +
                           messageNumber(kMaxLengthMm) + " mm (docs/formats.md, \"Limits\")");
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
        if (!T.allFinite()) throw InvalidInput("matrix: the 4x4 matrix has a non-finite entry");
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
