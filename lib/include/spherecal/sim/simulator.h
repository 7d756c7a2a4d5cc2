// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Simulator of the whole acquisition with ground truth (robot, sphere, line scanner).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"

namespace spherecal {

/// Every knob of the simulation, in mm / degrees. Presets fill it; see simPreset().
struct SimConfig {
  std::string preset = "paper";
  Setup setup = Setup::EyeToHand;
  int n_calibrate = 20, n_verify = 10;
  // Scene, scanner and robot parameters are added by the simulator's implementation.
};

/// Presets: "paper", "clean", "hard", "eye-in-hand" (at least). \throws InvalidInput.
SimConfig simPreset(const std::string& name);
std::vector<std::string> simPresetNames();

/// Ground truth of one simulated dataset.
struct SimTruth {
  Setup setup = Setup::EyeToHand;
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();  ///< T_BC or T_EC
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();   ///< p_E or p_B
  double sphere_radius_true = 0, sphere_radius_nominal = 0;
  struct Sample {
    Eigen::Isometry3d T_BE_true = Eigen::Isometry3d::Identity();
    Eigen::Vector3d center_scanner = Eigen::Vector3d::Zero();  ///< true c_i
    double section_radius = 0;
    Side side = +1;
    bool gross_pose_error = false;
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };
  AlignedVector<Sample> samples;
};

struct SimulatedDataset {
  Dataset dataset;  ///< reported poses, scan names "scans/NNN.pcd" (relative)
  std::vector<pcl::PointCloud<pcl::PointXYZI>::Ptr> profiles;  ///< one per sample, mm
  SimTruth truth;
};

/// Deterministic for a given (config, seed).
SimulatedDataset simulate(const SimConfig& config, std::uint64_t seed);

/// Write dataset.yaml, poses.csv, scans/*.pcd and truth.yaml into `dir`.
void writeSimulatedDataset(const SimulatedDataset& sim, const std::filesystem::path& dir,
                           PoseConvention convention, PcdEncoding encoding,
                           const std::string& units = "mm");
void writeTruth(const SimTruth& truth, const std::filesystem::path& path);
SimTruth readTruth(const std::filesystem::path& path);

}  // namespace spherecal
