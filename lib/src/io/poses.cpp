// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/poses.h"

#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/io/input_file.h"

namespace spherecal {
namespace {

// Not so3.h's degToRad / radToDeg: this file divides and multiplies by 180 / pi (rounding
// differs in the last bit), and pose files round-trip through these two.
constexpr double kDegPerRad = 180.0 / kPi;
/// formats.md: a quaternion whose norm is off by more than this is an error.
constexpr double kQuaternionNormTolerance = 1e-3;
/// formats.md: a rotation matrix must be orthonormal within this (max |R^T R - I|).
constexpr double kOrthonormalTolerance = 1e-6;
/// Below this, |cos| of the middle Euler angle is treated as gimbal lock and the first angle
/// is set to 0 (the third then carries the whole rotation about the locked axis). Any value
/// works for the round trip because the second step recomputes the rest from the first.
constexpr double kGimbalLockCos = 1e-12;

double rad(double deg) { return deg / kDegPerRad; }
double deg(double rad) { return rad * kDegPerRad; }

Eigen::Matrix3d rotX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d rotY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rotZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

/// R = Rz(a) Ry(b) Rx(c); returns (a, b, c) in radians, a, c in (-pi, pi], b in [-pi/2, pi/2].
/// Two steps: a from the first column, then (b, c) from Rz(a)^T R = Ry(b) Rx(c). Near gimbal
/// lock an inaccurate a is absorbed by c, so the triple always maps back to R.
Eigen::Vector3d eulerZyx(const Eigen::Matrix3d& r) {
  const double a = std::hypot(r(0, 0), r(1, 0)) < kGimbalLockCos ? 0.0 : std::atan2(r(1, 0), r(0, 0));
  const Eigen::Matrix3d m = rotZ(a).transpose() * r;
  // Ry(b) Rx(c) = [[cb, sb sc, sb cc], [0, cc, -sc], [-sb, cb sc, cb cc]]
  const double b = std::atan2(-m(2, 0), m(0, 0));
  const double c = std::atan2(-m(1, 2), m(1, 1));
  return {a, b, c};
}

/// R = Rx(a) Ry(b) Rz(c); returns (a, b, c) in radians, same ranges and method as eulerZyx.
Eigen::Vector3d eulerXyz(const Eigen::Matrix3d& r) {
  // Third column of Rx(a) Ry(b) Rz(c) = (sb, -sa cb, ca cb).
  const double a = std::hypot(r(1, 2), r(2, 2)) < kGimbalLockCos ? 0.0 : std::atan2(-r(1, 2), r(2, 2));
  const Eigen::Matrix3d m = rotX(a).transpose() * r;
  // Ry(b) Rz(c) = [[cb cc, -cb sc, sb], [sc, cc, 0], [-sb cc, sb sc, cb]]
  const double b = std::atan2(m(0, 2), m(2, 2));
  const double c = std::atan2(m(1, 0), m(1, 1));
  return {a, b, c};
}

const char* conventionNameList() {
  return "quaternion, abb, quaternion-xyzw, kuka, fanuc, yaskawa, staubli, ur, matrix";
}

}  // namespace

PoseConvention parsePoseConvention(const std::string& name, const std::string& what) {
  if (name == "quaternion" || name == "abb") return PoseConvention::Quaternion;
  if (name == "quaternion-xyzw") return PoseConvention::QuaternionXyzw;
  if (name == "kuka") return PoseConvention::Kuka;
  if (name == "fanuc" || name == "yaskawa") return PoseConvention::Fanuc;
  if (name == "staubli") return PoseConvention::Staubli;
  if (name == "ur") return PoseConvention::Ur;
  if (name == "matrix") return PoseConvention::Matrix;
  throw InvalidInput(what + ": unknown convention " + quoteInput(name) + ", expected one of " +
                     conventionNameList());
}

std::string toString(PoseConvention convention) {
  switch (convention) {
    case PoseConvention::Quaternion: return "quaternion";
    case PoseConvention::QuaternionXyzw: return "quaternion-xyzw";
    case PoseConvention::Kuka: return "kuka";
    case PoseConvention::Fanuc: return "fanuc";
    case PoseConvention::Staubli: return "staubli";
    case PoseConvention::Ur: return "ur";
    case PoseConvention::Matrix: return "matrix";
  }
  SPHERECAL_ASSERT(false);
}

std::vector<PoseConvention> allPoseConventions() {
  return {PoseConvention::Quaternion, PoseConvention::QuaternionXyzw, PoseConvention::Kuka,
          PoseConvention::Fanuc,      PoseConvention::Staubli,        PoseConvention::Ur,
          PoseConvention::Matrix};
}

std::vector<std::string> rotationColumns(PoseConvention convention) {
  switch (convention) {
    case PoseConvention::Quaternion: return {"qw", "qx", "qy", "qz"};
    case PoseConvention::QuaternionXyzw: return {"qx", "qy", "qz", "qw"};
    case PoseConvention::Kuka: return {"a", "b", "c"};
    case PoseConvention::Fanuc: return {"w", "p", "r"};
    case PoseConvention::Staubli: return {"rx", "ry", "rz"};
    case PoseConvention::Ur: return {"rx", "ry", "rz"};
    case PoseConvention::Matrix:
      return {"r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"};
  }
  SPHERECAL_ASSERT(false);
}

Eigen::Matrix3d rotationFromValues(PoseConvention convention, const std::vector<double>& values) {
  const std::vector<std::string> columns = rotationColumns(convention);
  if (values.size() != columns.size())
    throw InvalidInput(toString(convention) + ": expected " + std::to_string(columns.size()) +
                       " rotation values, got " + std::to_string(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      throw InvalidInput("column " + quoteInput(columns[i]) + ": " + messageNumber(values[i]) + " is not finite");
  // Angles beyond ten turns are garbage, and lose all precision in sin/cos (docs/formats.md,
  // "Limits"); quaternions and matrices are bounded by their norm/orthonormality checks.
  const bool degrees = convention == PoseConvention::Kuka || convention == PoseConvention::Fanuc ||
                       convention == PoseConvention::Staubli;
  if (degrees || convention == PoseConvention::Ur) {
    const double limit = degrees ? kMaxAngleDeg : kMaxRotationVectorRad;
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!(std::abs(values[i]) <= limit))
        throw InvalidInput("column " + quoteInput(columns[i]) + ": " + messageNumber(values[i]) +
                           " is outside the plausible range +-" + messageNumber(limit) +
                           (degrees ? " deg" : " rad"));
  }
  const auto& v = values;
  switch (convention) {
    case PoseConvention::Quaternion:
    case PoseConvention::QuaternionXyzw: {
      const bool scalar_first = convention == PoseConvention::Quaternion;
      Eigen::Quaterniond q = scalar_first ? Eigen::Quaterniond(v[0], v[1], v[2], v[3])
                                          : Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
      const double norm = q.norm();
      if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance))
        throw InvalidInput("quaternion norm " + messageNumber(norm) + ", expected 1");
      q.normalize();
      return q.toRotationMatrix();
    }
    case PoseConvention::Kuka:  // R = Rz(a) Ry(b) Rx(c), columns a, b, c
      return rotZ(rad(v[0])) * rotY(rad(v[1])) * rotX(rad(v[2]));
    case PoseConvention::Fanuc:  // R = Rz(r) Ry(p) Rx(w), columns w, p, r
      return rotZ(rad(v[2])) * rotY(rad(v[1])) * rotX(rad(v[0]));
    case PoseConvention::Staubli:  // R = Rx(rx) Ry(ry) Rz(rz)
      return rotX(rad(v[0])) * rotY(rad(v[1])) * rotZ(rad(v[2]));
    case PoseConvention::Ur: {
      const Eigen::Vector3d rv(v[0], v[1], v[2]);
      const double angle = rv.norm();
      if (angle == 0.0) return Eigen::Matrix3d::Identity();
      return Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
    }
    case PoseConvention::Matrix: {
      Eigen::Matrix3d r;
      r << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
      const double off = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (!(off <= kOrthonormalTolerance))
        throw InvalidInput("rotation matrix not orthonormal: max |R^T R - I| = " +
                           messageNumber(off) + ", expected <= 1e-06");
      if (r.determinant() < 0)
        throw InvalidInput("rotation matrix has determinant " + messageNumber(r.determinant()) +
                           ", expected +1 (a reflection, not a rotation)");
      // Project onto the nearest rotation so that downstream math sees an exact one.
      return nearestRotation(r);
    }
  }
  SPHERECAL_ASSERT(false);
}

std::vector<double> rotationToValues(PoseConvention convention, const Eigen::Matrix3d& rotation) {
  switch (convention) {
    case PoseConvention::Quaternion:
    case PoseConvention::QuaternionXyzw: {
      Eigen::Quaterniond q(rotation);
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();  // canonical sign: qw >= 0
      if (convention == PoseConvention::Quaternion) return {q.w(), q.x(), q.y(), q.z()};
      return {q.x(), q.y(), q.z(), q.w()};
    }
    case PoseConvention::Kuka: {
      const Eigen::Vector3d e = eulerZyx(rotation);  // (a, b, c)
      return {deg(e[0]), deg(e[1]), deg(e[2])};
    }
    case PoseConvention::Fanuc: {
      const Eigen::Vector3d e = eulerZyx(rotation);  // (r, p, w)
      return {deg(e[2]), deg(e[1]), deg(e[0])};
    }
    case PoseConvention::Staubli: {
      const Eigen::Vector3d e = eulerXyz(rotation);
      return {deg(e[0]), deg(e[1]), deg(e[2])};
    }
    case PoseConvention::Ur: {
      const Eigen::AngleAxisd aa(rotation);
      const Eigen::Vector3d rv = aa.angle() * aa.axis();
      return {rv[0], rv[1], rv[2]};
    }
    case PoseConvention::Matrix: {
      const Eigen::Matrix3d& r = rotation;
      return {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
    }
  }
  SPHERECAL_ASSERT(false);
}

}  // namespace spherecal
