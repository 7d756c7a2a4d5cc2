// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file What the module's translation units (module.cpp, fit.cpp, calibration.cpp) share:
/// numpy/Open3D points into a PCL cloud, poses from Python objects, and the module's exceptions.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "spherecal/io/poses.h"

namespace spherecal::python {

namespace py = pybind11;

/// Points given by a Python caller, as the library's profile cloud (float, mm, y = 0, finite
/// rows only, as loadProfile makes it from a PCD file).
struct InputPoints {
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud;
  std::size_t rows = 0;              ///< rows of the input (masks have this length)
  int columns = 3;                   ///< 3 (x, y, z) or 2 (x, z)
  std::vector<std::uint32_t> index;  ///< input row of each cloud point; empty: the identity
  std::vector<double> y;             ///< YColumn::Report: each cloud point's y (mm, any value)
};

/// What inputPointsScaled does with an N x 3 array's y (an N x 2 array has none: y = 0).
enum class YColumn {
  Ignore,  ///< y = 0 (formats.md: a profile's y is ignored)
  Keep,    ///< the cloud's y (a 3D cloud): finite and within the limits, else the row is skipped or refused as x and z are
  Report,  ///< y = 0 in the cloud, and each point's y as given in InputPoints::y (telling a cloud from a profile)
};

/// `points`: an N x 3 (x, y, z; y ignored) or N x 2 (x, z) array of float32 / float64 (read in
/// place through the buffer protocol, any strides), anything numpy turns into one, or an
/// open3d.geometry.PointCloud (its `points`, viewed without a copy). Rows whose x or z is not
/// finite are skipped (as a PCD's NaN points); coordinates beyond +-1e6 mm are refused.
/// Call with the GIL held; the conversion itself runs without it.
/// \throws InvalidInput naming `shown`.
InputPoints inputPoints(py::handle points, const std::string& shown);
/// The same with lengths times `unit_scale` (1000 for metres) and `y` as YColumn says.
InputPoints inputPointsScaled(py::handle points, const std::string& shown, double unit_scale,
                              YColumn y = YColumn::Ignore);
/// Whether points read with YColumn::Report spread out of the laser plane (ySpreadsOutOfPlane,
/// io/profile.h: the rule `spherecal fit` tells a 3D cloud by); an (N, 2) array never does.
bool spreadsOutOfPlane(const InputPoints& in);

/// A read-only (N, 3) float32 view of a cloud's x, y, z (strided over PCL's points, no copy);
/// the array keeps the cloud alive.
py::array_t<float> cloudView(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud);

/// A pose T_BE from a 4x4 array (a rigid motion) or from [x, y, z, rotation values...] in
/// `convention` (docs/formats.md, "Robot pose conventions"), lengths times `unit_scale`.
/// \throws InvalidInput naming `shown`.
Eigen::Isometry3d poseFromObject(py::handle pose, PoseConvention convention, double unit_scale,
                                 const std::string& shown);

/// A 4x4 (or any) Eigen matrix as a new float64 numpy array (row-major, owned by numpy).
py::array_t<double> toArray(const Eigen::Ref<const Eigen::MatrixXd>& m);
py::array_t<double> toVector(const Eigen::Vector3d& v);

/// The module's exception classes (spherecal.Error and its subclasses), created once.
struct Exceptions {
  PyObject* error = nullptr;          ///< spherecal.Error(Exception)
  PyObject* invalid_input = nullptr;  ///< InvalidInputError(Error, ValueError)
  PyObject* degenerate = nullptr;     ///< DegenerateDataError(Error, ValueError)
  PyObject* io = nullptr;             ///< IoError(Error, OSError)
  PyObject* implausible = nullptr;    ///< ImplausibleCalibrationError(Error)
};
const Exceptions& exceptions();

/// The text of the CLI's one stderr line after `spherecal: error: `: newlines escaped, capped
/// at 2000 characters (tools/main.cpp's oneLine).
std::string cliMessage(const std::string& what);

/// A str or os.PathLike (a file to read), and its os.fspath.
bool isPath(py::handle obj);
std::string fspath(py::handle obj);

void registerFit(py::module_& m);  // fit.cpp
void registerCalibration(py::module_& m);

}  // namespace spherecal::python
