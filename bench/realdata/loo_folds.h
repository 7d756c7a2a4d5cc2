// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The honest leave-one-out of calibrate() shared by the real-data benches on measured centres.
#include <cstddef>
#include <vector>

#include "../accuracy/plain_pipeline.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/io/dataset.h"
#include "spherecal/registration/observation.h"

namespace spherecal::bench {

/// Per sample k of the centres-only `ds`: calibrate() (method best, model rigid, no
/// plausibility refusal: a fold is judged by its prediction) without k, and the distance in the
/// base (eye-in-hand) or flange frame between k's predicted sphere centre and the fold's,
/// |T_BE,k T c_k - p| (eye-in-hand), mm.
inline std::vector<double> looCalibrateRigid(const Dataset& ds) {
  CalibrationOptions o;
  o.model = HandEyeModel::Rigid;
  o.leave_one_out = false;
  o.check_plausibility = false;
  std::vector<double> e;
  for (std::size_t k = 0; k < ds.samples.size(); ++k) {
    Dataset fold = ds;
    fold.samples.erase(fold.samples.begin() + static_cast<std::ptrdiff_t>(k));
    const DatasetSample& out = ds.samples[k];
    const CalibrationResult r = calibrate(fold, o);
    e.push_back(ds.setup == Setup::EyeInHand ? (out.T_BE * r.transform.apply(out.centre) - r.sphere_center).norm()
                                             : (r.transform.apply(out.centre) - out.T_BE * r.sphere_center).norm());
  }
  return e;
}

/// The same folds for the plain floor (plain_pipeline.h: unweighted SE(3) least squares with
/// the sphere centre estimated; the rows' covariances are not read), eye-in-hand.
inline std::vector<double> looPlainEyeInHand(const Dataset& ds) {
  std::vector<double> e;
  for (std::size_t k = 0; k < ds.samples.size(); ++k) {
    AlignedVector<HandEyeObservation> obs;
    for (std::size_t i = 0; i < ds.samples.size(); ++i)
      if (i != k) obs.push_back(makeCentreObservation(ds.samples[i].centre, Eigen::Matrix3d::Zero(), ds.samples[i].T_BE));
    const PlainSolution p = plainSolve(Setup::EyeInHand, obs);
    const DatasetSample& out = ds.samples[k];
    e.push_back((out.T_BE * (p.transform * out.centre) - p.sphere_center).norm());
  }
  return e;
}

}  // namespace spherecal::bench
