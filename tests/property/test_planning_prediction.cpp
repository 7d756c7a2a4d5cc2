// SPDX-License-Identifier: BSD-3-Clause
// planning: the predicted working-volume error matches the true error of whole-pipeline
// calibrations on the simulator (profiles, fits, best solver) over noise seeds.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/planning/plan.h"

namespace spherecal {
namespace {

class PredictionVsSimulator : public ::testing::TestWithParam<const char*> {};

TEST_P(PredictionVsSimulator, WorkingVolumeErrorMatchesThePrediction) {
  const SimConfig cfg = simPreset(GetParam());
  CellDescription cell = cellFromSimConfig(cfg);
  cell.poses = 12;
  PlanOptions quick;
  quick.candidates = 800;
  const PosePlan plan = planPoses(cell, 2, quick);
  AlignedVector<Eigen::Isometry3d> poses;
  for (const PoseGeometry& g : plan.poses) poses.push_back(g.T_BE);
  const int n = 40;
  double sum2 = 0;
  int done = 0;
  for (int seed = 1; seed <= n; ++seed) {
    SCOPED_TRACE(seed);
    const SimulatedDataset sim = simulateAtPoses(cfg, poses, 1000 + seed);
    const auto finite = finiteProfiles(sim);
    CalibrationOptions options;
    options.leave_one_out = false;
    const CalibrationResult res = calibrate(sim.dataset, [&](std::size_t i) { return finite[i]; }, options);
    const double e = workingVolumeError(cell, res.transform.rigidPart(), cfg.transform);
    sum2 += e * e;
    ++done;
  }
  const double measured = std::sqrt(sum2 / done), predicted = plan.prediction.working_volume_rms_mm;
  std::cout << "[ info ] " << GetParam() << ": working-volume RMS error over " << done << " seeds " << measured
            << " mm, predicted " << predicted << " mm, ratio " << measured / predicted << "\n";
  // The squared error is a Gaussian quadratic form: its mean over n seeds has a relative
  // standard error of at most sqrt(2 / n), the RMS at most 1 / sqrt(2 n); tolerance 5 x that.
  EXPECT_NEAR(measured / predicted, 1.0, 5.0 / std::sqrt(2.0 * done));
}

INSTANTIATE_TEST_SUITE_P(BothSetups, PredictionVsSimulator, ::testing::Values("paper", "eye-in-hand"),
                         [](const auto& info) { return std::string(info.param) == "paper" ? "EyeToHand" : "EyeInHand"; });

}  // namespace
}  // namespace spherecal
