// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Held-out measures shared by the accuracy benches: the true error of a
// calibration over fresh simulated poses, and the nested leave-one-out of a whole calibration
// (every calibrate sample held out in turn, the calibration with all its decisions rerun on
// the rest, that sample's residual).
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/sim/simulator.h"

namespace spherecal::bench {

/// True sphere centres in frame C for fresh TRUE poses of the cell of `cfg`.
inline std::vector<Eigen::Vector3d> freshCentres(const SimConfig& cfg, std::size_t count, std::uint64_t seed) {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Isometry3d& T_BE : simulateFreshPoses(cfg, count, seed))
    out.push_back(cfg.setup == Setup::EyeToHand ? Eigen::Vector3d(cfg.transform.inverse() * (T_BE * cfg.sphere_center))
                                                : Eigen::Vector3d((T_BE * cfg.transform).inverse() * cfg.sphere_center));
  return out;
}

/// Mean distance between the sphere centre the calibration and the truth predict at `fresh`.
inline double freshTrueError(const CalibrationResult& r, const SimTruth& truth, const std::vector<Eigen::Vector3d>& fresh) {
  double sum = 0;
  for (const Eigen::Vector3d& c : fresh) sum += (r.transform.apply(c) - truth.T_true * c).norm();
  return sum / static_cast<double>(fresh.size());
}

/// One fold of a nested leave-one-out: the held-out sample's residual under the calibration
/// of the rest (NaN where the fold gave none) and the model that calibration chose.
struct HeldOut {
  double residual = std::nan("");
  std::string model;
};

/// Per sample of `ds` (NaN residual for verify samples and failed folds): each calibrate
/// sample made a verify sample in turn, the rest calibrated with `options`.
inline std::vector<HeldOut> nestedLeaveOneOut(const Dataset& ds, const ProfileSource& source,
                                              const CalibrationOptions& options) {
  std::vector<HeldOut> out(ds.samples.size());
  for (std::size_t k = 0; k < ds.samples.size(); ++k) {
    if (ds.samples[k].role != Role::Calibrate) continue;
    Dataset fold = ds;
    fold.samples[k].role = Role::Verify;
    try {
      const CalibrationResult r = calibrate(fold, source, options);
      out[k] = {r.samples[k].residual, r.model};
    } catch (const std::exception&) {
    }
  }
  return out;
}

/// The residuals of nestedLeaveOneOut.
inline std::vector<double> heldOutResiduals(const std::vector<HeldOut>& folds) {
  std::vector<double> out;
  for (const HeldOut& f : folds) out.push_back(f.residual);
  return out;
}

}  // namespace spherecal::bench
