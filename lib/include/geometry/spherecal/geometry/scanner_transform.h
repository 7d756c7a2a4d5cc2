// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The calibration: the scanner frame into base (eye-to-hand) or flange (eye-in-hand),
/// a rigid motion or a general affine 3x4, and which of the two it is (header-only).
///
/// Which kind each solve gives (hand_eye_models.h):
///
/// | method / model                   | kind   | why                                        |
/// |----------------------------------|--------|--------------------------------------------|
/// | best: `rigid`, `rigid+radius`    | rigid  | the solver's R in SO(3), t                 |
/// | best: `rigid+scale`              | affine | `R diag(s_x, 1, s_z)` is not orthonormal   |
/// | best: `affine`; paper, baseline  | affine | the fitted 3x4 of Liu 2021 eq. 9-13        |
///
/// rigid+scale is affine because its 3x3 block is not a rotation: calling it rigid would
/// hand a scaled matrix to code that assumes R^T R = I (inverse by transpose, quaternions).
/// Its factors stay available: the rotation R is rigidPart() (the polar factor of R diag(s)
/// with s > 0), and (s_x, s_z) are the result's `scanner_scale`.
///
/// The 4x4 is stored as the solver produced it and returned bit for bit by matrix(): a rigid
/// result is never re-orthonormalised. Convert with matrix() only at the boundaries (the
/// result YAML, PCL cloud transforms); inside, use apply(), isometry() or asAffine().
///
/// \code
///   const spherecal::ScannerTransform T = spherecal::ScannerTransform::rigid(T_BC);
///   const Eigen::Vector3d q = T.apply(c);                  // R c + t
///   if (T.isRigid()) use(T.isometry());                   // exact; throws when affine
///   const Eigen::Isometry3d near = T.rigidPart();         // any kind: nearest rotation
///   pcl::transformPointCloud(in, out, T.matrix());         // the PCL boundary
/// \endcode
///
/// Thread safety: a value type; const member functions may be called concurrently.
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"

namespace spherecal {

class ScannerTransform {
public:
  enum class Kind {
    Rigid,   ///< [R | t], R in SO(3)
    Affine,  ///< [A | t], A any 3x3 (scale, shear)
  };

  /// Largest max |R^T R - I| (and |det R - 1|) fromMatrix accepts for Kind::Rigid: far
  /// above the rounding of a written rotation (~1e-16 with round-trip numbers; ~1e-6 would be
  /// a 6-digit writer), far below a scale error worth modelling (rigid+scale fits ~1e-4).
  static constexpr double kRigidTolerance = 1e-6;

  /// The identity, rigid.
  ScannerTransform() = default;

  /// A rigid motion, its matrix kept as it is (not checked, not re-orthonormalised: the
  /// caller's type says rigid).
  static ScannerTransform rigid(const Eigen::Isometry3d& T) { return {T.matrix(), Kind::Rigid}; }
  /// A general affine map (rigid motions included, but then the kind is Affine).
  static ScannerTransform affine(const Eigen::Affine3d& A) { return {A.matrix(), Kind::Affine}; }
  /// The boundary (a 4x4 from a file, or from a solver that returns one): `m` as it stands,
  /// of the kind the caller knows (a result's method and model say which). Kind::Rigid
  /// checks that `m` is [R | t; 0 0 0 1] with R a rotation within kRigidTolerance. A matrix
  /// with a NaN or an infinity is kept as it is, unchecked: finiteness is the consumers'
  /// check (requireFiniteSolution, applyCalibration), with their own messages.
  /// \throws InvalidInput naming `what` (e.g. "result.yaml: transform.matrix") and the
  /// deviation when Kind::Rigid and a finite `m` is not a rigid motion.
  static ScannerTransform fromMatrix(const Eigen::Matrix4d& m, Kind kind, const std::string& what) {
    if (kind == Kind::Rigid && m.allFinite()) {
      const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
      const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      const double det = std::abs(R.determinant() - 1.0);
      const double last_row = (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
      if (!(orthogonality <= kRigidTolerance) || !(det <= kRigidTolerance) || last_row != 0)
        throw InvalidInput(what + ": expected a rigid motion [R | t; 0 0 0 1], got max |R^T R - I| " +
                           messageNumber(orthogonality) + ", |det R - 1| " + messageNumber(det) +
                           ", last row off by " + messageNumber(last_row) + " (tolerance " +
                           messageNumber(kRigidTolerance) + ")");
    }
    return {m, kind};
  }

  Kind kind() const { return kind_; }
  bool isRigid() const { return kind_ == Kind::Rigid; }

  /// The rigid motion, bit for bit. \throws InvalidInput when the transform is affine (the
  /// result of a paper method or of model rigid+scale / affine): use rigidPart() for the
  /// nearest rigid motion, or asAffine().
  Eigen::Isometry3d isometry() const {
    if (kind_ != Kind::Rigid)
      throw InvalidInput("the calibration is affine (its 3x3 block is not a rotation), not a rigid motion; "
                         "rigidPart() gives the nearest rigid motion");
    Eigen::Isometry3d T;
    T.matrix() = matrix_;
    return T;
  }
  /// The transform as an affine map: always valid, exact.
  Eigen::Affine3d asAffine() const {
    Eigen::Affine3d A;
    A.matrix() = matrix_;
    return A;
  }
  /// The 4x4, exactly as stored: for the boundaries (YAML, PCL).
  const Eigen::Matrix4d& matrix() const { return matrix_; }

  /// A c + t for a point c in the scanner frame (A = R when rigid).
  Eigen::Vector3d apply(const Eigen::Vector3d& c) const {
    return matrix_.topLeftCorner<3, 3>() * c + matrix_.topRightCorner<3, 1>();
  }

  /// The parent frame into the scanner frame, of the same kind: [R^T | -R^T t] when rigid,
  /// the inverse 3x3 otherwise (undefined when that block is singular).
  ScannerTransform inverse() const {
    if (kind_ == Kind::Rigid) return rigid(isometry().inverse(Eigen::Isometry));
    return affine(asAffine().inverse(Eigen::Affine));
  }

  /// The nearest rigid motion for any kind: the SVD projection of the 3x3 block onto SO(3)
  /// (so3.h) and the translation. For a rigid transform it equals isometry() up to rounding
  /// (not bit for bit); it is what the result's quaternion, the reports and the residual
  /// vectors' frame use, the same way for every kind.
  Eigen::Isometry3d rigidPart() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = nearestRotation(matrix_.topLeftCorner<3, 3>());
    T.translation() = matrix_.topRightCorner<3, 1>();
    return T;
  }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

private:
  ScannerTransform(const Eigen::Matrix4d& m, Kind kind) : matrix_(m), kind_(kind) {}

  Eigen::Matrix4d matrix_ = Eigen::Matrix4d::Identity();
  Kind kind_ = Kind::Rigid;
};

/// "rigid" | "affine".
inline std::string toString(ScannerTransform::Kind kind) {
  return kind == ScannerTransform::Kind::Rigid ? "rigid" : "affine";
}

}  // namespace spherecal
