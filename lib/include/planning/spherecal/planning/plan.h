// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file `spherecal plan`: design a feasible pose set that minimises the predicted
/// working-volume error (docs/planning.md, "The optimisation"), write it for the robot, and
/// simulate given poses for evidence.
///
/// \code
///   spherecal::CellDescription cell = spherecal::loadCell("cell.yaml");
///   spherecal::PosePlan plan = spherecal::planPoses(cell, 42);
///   spherecal::writePlan(cell, plan, "plan-out", false);
/// \endcode
#include <cstdint>
#include <filesystem>
#include <vector>

#include "spherecal/planning/predict.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {

struct PlanOptions {
  int candidates = 3000;  ///< feasible candidate poses drawn before the selection
  int exchange_passes = 4;
  int random_sets = 50;   ///< random feasible sets the plan is compared with (0: none)
};

struct PosePlan {
  AlignedVector<PoseGeometry> poses;
  AccuracyPrediction prediction;
  int candidates_drawn = 0, candidates_feasible = 0;
  std::uint64_t seed = 0;
  /// Predicted working-volume RMS error (mm) of random sets of as many poses drawn from the
  /// same feasible candidates (the same rules), ascending: what planning bought.
  std::vector<double> random_rms_mm;
};

/// The q-quantile (0..1, linear between order statistics) of sorted `v`; NaN when empty.
double sortedQuantile(const std::vector<double>& v, double q);

/// `count` random feasible poses of the cell (uniform over its tilt box and its field of
/// view, section offsets over the band): the baseline the planner must beat.
/// \throws DegenerateData when fewer feasible poses exist than asked after many draws.
AlignedVector<PoseGeometry> randomFeasiblePoses(const CellDescription& cell, int count,
                                                std::uint64_t seed);
/// Plan cell.poses poses. Deterministic for (cell, seed, options).
/// \throws InvalidInput (cell), DegenerateData (too few feasible candidates).
PosePlan planPoses(const CellDescription& cell, std::uint64_t seed, const PlanOptions& options = {});

/// Write DIR/poses.csv (cell.convention), DIR/dataset.yaml (ready for `calibrate` once
/// DIR/scans/NNN.pcd exist), the robot program (DIR/plan.ls, DIR/Plan.mod or
/// DIR/plan.src + DIR/plan_poses.dat, + DIR/plan_frames.dat with the cell's KUKA tool / base)
/// and DIR/prediction.yaml. The folder is written under a
/// temporary name and renamed into place: never partial. An existing non-empty DIR is an
/// error unless `force` (then replaced). \throws IoError, InvalidInput.
void writePlan(const CellDescription& cell, const PosePlan& plan, const std::filesystem::path& dir,
               bool force);
/// The KUKA .src that moves through the .dat's positions (self-contained: it declares them).
std::string formatKukaSrc(const std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& poses,
                          const std::string& module);
/// The ABB module with its robtargets and a main PROC moving through them.
std::string formatAbbProgram(const AlignedVector<Eigen::Isometry3d>& poses, const std::string& module);
/// The same with the cell's tool and user frame (CellDescription::tool_name, frame_name): the
/// positions are the TCP of that tool in that frame, T_frame^-1 T_BE T_tool, and the comments
/// (ABB: the tooldata / wobjdata declarations and the moves' tool and \WObj; KUKA: the FDATs and
/// $TOOL / $BASE) say so. `poses` are flange in base.
std::string formatKukaSrc(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                          const std::string& module);
std::string formatAbbProgram(const CellDescription& cell, const AlignedVector<Eigen::Isometry3d>& poses,
                             const std::string& module);

/// Simulate an acquisition at the given (true) flange poses with the simulator's scanner
/// and robot models of `config` (its transform, sphere, noise): the reported poses carry
/// the robot's repeatability noise. Deterministic for the seed.
SimulatedDataset simulateAtPoses(const SimConfig& config, const AlignedVector<Eigen::Isometry3d>& poses,
                                 std::uint64_t seed);

/// The finite points of each simulated profile (what a ProfileSource hands `calibrate`).
std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> finiteProfiles(const SimulatedDataset& sim);

}  // namespace spherecal
