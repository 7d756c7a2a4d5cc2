// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Hand-eye solve from sphere centres (Liu 2021 eq. 1-2, 9-13) for both setups.
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "spherecal/geometry/scanner_transform.h"
#include "spherecal/types.h"

namespace spherecal {

/// One sample for the solver: a measured section and the robot pose.
struct HandEyeObservation {
  double x = 0, z = 0;  ///< circle centre in the laser plane (scanner x, z), mm
  double d = 0;         ///< |y| of the sphere centre, sqrt(R^2 - r^2) >= 0, mm
  /// Covariance of (x, d, z) (i.e. of the centre with side +1). The y part grows as r -> R.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 1e-4;
  Side side = Side::Plus;  ///< Plus, Minus, or Auto (solver chooses)
  /// The section circle's radius r_i, its standard deviation, and the sphere radius R that
  /// gave d (mm). Only the rigid+radius model (hand_eye_models.h) reads them, to recompute
  /// d = sqrt(R_eff^2 - r^2); 0 = not known (that model is then unavailable).
  double r = 0, sigma_r = 0, sphere_radius = 0;
  /// How this section's circle fit answers a laser-line bow: the change of (x_c, z_c, r) when
  /// each inlier moves radially by x_j^2 (mm per mm^-1 of bow curvature; bowResponse in
  /// observation.h). Zero = not known (centres-only input): the uncertainty then carries no
  /// bow term for the sample. Only the uncertainty reads it.
  Eigen::Vector3d bow_response = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

enum class HandEyeMethod {
  PaperBaseline,  ///< affine 3x4 least squares (eq. 9-10)
  Paper,          ///< affine 3x4 with the reweighting of eq. 11-13
  Best,           ///< rigid, covariance-weighted, robust, joint sphere centre
};
HandEyeMethod parseHandEyeMethod(const std::string& name);  ///< throws InvalidInput
std::string toString(HandEyeMethod method);

/// The solver's knobs: what a user tunes. The problem's facts (setup, a known sphere centre)
/// and the choices made per call (method, leave-one-out) are HandEyeOptions' own fields, so
/// that a front end that holds only settings (CalibrationOptions::hand_eye) has no fact to be
/// overwritten: calibrate() takes those from the dataset (docs/architecture.md, "Who owns a fact").
/// The most observations one solve takes: its honest covariance (hand_eye_covariance.cpp)
/// holds dense (3m)^2 matrices: 999 samples took 615 MB and 19 s, 2,000 2.4 GB and 92 s
/// (`calibrate --no-loo`, 2026-12-25), and 10,000 ran out of memory as an internal error (a
/// hostile-input review). Sphere calibrations take 20-30 poses; more are refused with
/// InvalidInput (validate), and `check` says the same.
inline constexpr std::size_t kMaxHandEyeObservations = 1000;
/// The fewest observations one solve takes (checkObservability; `check` applies it too): 3
/// with the sphere centre given (6 unknowns; Umeyama needs 3), 5 with it estimated (9 unknowns,
/// but the closed-form start solves R relaxed to a 3x3 with t and p, 15 unknowns at 3
/// equations a sample: with 4 it was underdetermined and its start arbitrary, and 4 of 48
/// simulated 4-sample sets ended 63-114 deg off with status ok, a review of hard datasets,
/// 2026-12-25).
inline constexpr int minHandEyeObservations(bool estimate_center) { return estimate_center ? 5 : 3; }

struct HandEyeSettings {
  /// Isotropic robot position noise (standard deviation, same length unit as the
  /// observations; 0.05 = a 0.05 mm class robot). Added to every centre's covariance.
  /// With estimate_robot_sigma (method best) it is only the starting value.
  double robot_sigma = 0.05;
  /// Method best: estimate the noise model from the dataset's own residuals (the robot's
  /// position sigma and the circle fits' covariance scale as variance components,
  /// estimateRobotNoise) instead of trusting robot_sigma. false: robot_sigma is used as
  /// given and the fits' covariances as they are (an override).
  bool estimate_robot_sigma = true;
  /// With estimate_robot_sigma: also estimate the scale of the circle fits' centre
  /// covariances (RobotNoiseEstimate::profile_scale); false keeps them as the fits say.
  bool estimate_profile_scale = true;
  /// With estimate_robot_sigma: also estimate the robot's orientation noise as a third
  /// component where the pose set separates it (RobotNoiseEstimate::rotation_sigma_deg).
  /// Off by default: on HandEyeSync it made the honest leave-one-out worse (bench/README.md,
  /// "Orientation noise"); it helps where orientation noise dominates a long lever arm.
  bool estimate_robot_rotation = false;
  /// Standard uncertainty of the laser line's bow curvature kappa (mm^-1; the sheet lies
  /// kappa x^2 out of the plane the head reports): the uncertainty then carries the bias a
  /// bow of that size leaves in the transform, the part the rigid unknowns absorb included,
  /// which no residual shows. 0: only what the residuals show of a bow. calibrate() solves
  /// with the larger of this and the manifest's `scanner: {bow, fov_x}` (bow / (fov_x / 2)^2).
  double bow_curvature_sd = 0;
  /// Plausibility bound (mm, per axis): the largest robot position error sd a calibration
  /// may need. testPlausibility() refuses residuals that need more (robot_error_bound).
  double max_robot_sigma = 1.0;
  /// Best: a sample is rejected when its whitened residual exceeds gate x robust scale
  /// (4.03 = sqrt of the 99.9 % quantile of chi-square with 3 dof).
  double outlier_gate = 4.03;
  /// Sphere centre estimated: the rotations must spread by at least this (RMS, degrees)
  /// about every axis, else DegenerateData.
  double min_rotation_spread_deg = 1.0;
  /// The scanner-frame centres must not be nearly collinear: second over first principal
  /// standard deviation of their spread at least this, else DegenerateData.
  double min_spread_ratio = 0.01;
  int max_iterations = 100;  ///< Levenberg-Marquardt iterations per solve
  /// Best: compute the covariance and sigma_* (leave-one-out folds turn it off: its
  /// correlated-error part costs ~0.3 ms per solve).
  bool covariance = true;
};

/// One solve's options: the settings, the problem's facts and the call's choices.
struct HandEyeOptions : HandEyeSettings {
  Setup setup = Setup::EyeToHand;                ///< fact: which frame the sphere is fixed in
  std::optional<Eigen::Vector3d> sphere_center;  ///< fact: p_E / p_B when known; else estimated
  HandEyeMethod method = HandEyeMethod::Best;
  bool leave_one_out = true;  ///< compute the LOO error
  /// The models' leave-one-out from the full solutions: a fold solves only its last stage from
  /// the full solution, and the whole solve runs where that cannot stand for it (FastFolds).
  /// Faster, and within 1e-6 of the cold folds on the presets and real sets at their sizes,
  /// but not in general: on sets of 6-20 samples the cold fold's robust start can reach
  /// another solution, and the figures differed by up to 88 % (bench/README.md, "Folds from
  /// the full solution"). Off (the default): every fold is the whole solve from scratch.
  bool fast_leave_one_out = false;
  /// How messages name the frame of the robot rotations' axes (the TCP of a tool, a user
  /// frame); empty: the flange eye-to-hand, the base eye-in-hand.
  std::string rotation_frame;
};

/// \throws InvalidOption naming the setting (robot_sigma < 0, outlier_gate <= 0, ...).
void validateHandEyeSettings(const HandEyeSettings& settings);

/// validateHandEyeSettings, and a given sphere centre finite. solveHandEye and
/// solveHandEyeModels call it. \throws InvalidOption naming the field.
void validateHandEyeOptions(const HandEyeOptions& options);

/// The robot position noise the solve used, and how it was found (HandEyeSolution::robot_noise).
struct RobotNoiseEstimate {
  double sigma_mm = 0;     ///< sigma_r used in the final solve, mm per axis
  bool estimated = false;  ///< from the residuals (false: HandEyeOptions::robot_sigma as given)
  double prior_mm = 0;     ///< HandEyeOptions::robot_sigma (the start or the override)
  int samples = 0;         ///< inliers the estimate rests on
  int dof = 0;             ///< 3 x samples - unknowns
  int iterations = 0;      ///< estimate / re-solve rounds
  /// The profile fits alone explain the residuals (the estimate hit 0; sigma_mm is then 0).
  bool at_zero = false;
  /// The second variance component: the factor on the circle fits' own centre standard
  /// deviations (C_i -> scale^2 C_i) that the residuals call for. Real arcs' residuals
  /// correlate along the arc, so a white-noise fit covariance reads low (scale > 1).
  double profile_scale = 1;
  /// The third variance component: the robot's orientation noise (deg per axis, about the
  /// flange), which moves the sphere centre by its lever arm. 0 when not observable.
  double rotation_sigma_deg = 0;
  /// Did the pose set separate orientation from position noise? Observable when the
  /// correlation of the two components' estimates (Fisher information) is at most 0.9.
  bool rotation_observable = false;
  /// Each observation's lever arm, mm, scanner frame, side +1 convention (the sphere centre
  /// minus the flange origin): the orientation component adds rotation_sigma^2 (|l|^2 I -
  /// l l^T) to its centre covariance. Empty when rotation_sigma_deg is 0.
  AlignedVector<Eigen::Vector3d> lever_mm;
};

/// Is a solution explained by plausible noise? (testPlausibility.)
struct PlausibilityTest {
  double bound_mm = 0;  ///< robot error sd allowed (HandEyeOptions::max_robot_sigma)
  double chi2 = 0;      ///< sum of e_i' (C_i + bound^2 I)^-1 e_i over the used samples
  int dof = 0;          ///< 3 x used - unknowns
  double limit = 0;     ///< chi-square 99.9 % quantile for dof
  int used = 0, total = 0;
  bool plausible = true;
  std::string reason;  ///< why not, in words (empty when plausible)
};

struct HandEyeSolution {
  /// Scanner into base (eye-to-hand) or flange (eye-in-hand): rigid for best, affine for
  /// the paper methods (and models rigid+scale, affine: hand_eye_models.h).
  ScannerTransform transform;
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();
  bool sphere_center_estimated = false;
  std::vector<Side> sides;           ///< sign chosen per observation
  std::vector<double> weights;       ///< final weight per observation (0 = rejected)
  std::vector<double> residuals;     ///< e_i per observation, mm
  std::vector<std::string> reasons;  ///< non-empty where weight == 0
  /// The rejection threshold each residual was held against, mm (best: the chi-square gate
  /// times the robust scale mapped through that sample's whitening; paper: 2 x mean of
  /// eq. 12; NaN where none applies: paper-baseline, or a zero residual under best).
  std::vector<double> thresholds_mm;
  /// Observability: condition number of the Jacobi-scaled normal matrix of the solve at the
  /// solution (best: the linearised whitened problem in rotation, translation[, centre];
  /// paper methods: the weighted design [c_i^T 1]). Scale-free; large = weakly determined.
  double condition_number = 0;
  std::optional<double> loo_mean, loo_max;
  std::optional<Eigen::Vector3d> sigma_translation_mm, sigma_rotation_deg, sigma_sphere_center_mm;
  int iterations = 0;
  /// Best only (covariance_valid): covariance of (rotation vector in rad about the parent
  /// frame's axes, translation, sphere centre) at the solution: s^2 (J^T J)^-1, or the sandwich
  /// with the residuals' excess fitted as smooth robot error (hand_eye_covariance.cpp);
  /// the sphere-centre block is zero when the centre was given. The sigma_* above are the
  /// square roots of its diagonal (rotation in degrees).
  Eigen::Matrix<double, 9, 9> covariance = Eigen::Matrix<double, 9, 9>::Zero();
  bool covariance_valid = false;
  /// Best: robust scale of the whitened residuals (>= 1; 1 means the residuals are as small
  /// as the centre covariances + robot noise predict).
  double robust_scale = 1;
  std::vector<std::string> notes;  ///< what the solver decided on its own (estimated p, sides)
  /// The robot noise behind the whitening (method best; absent for the paper methods).
  std::optional<RobotNoiseEstimate> robot_noise;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Solve. \throws DegenerateData (too few samples, rotations about one axis only or all
/// equal when the sphere centre is unknown, nearly collinear positions), InvalidInput.
HandEyeSolution solveHandEye(const AlignedVector<HandEyeObservation>& observations,
                             const HandEyeOptions& options);

/// Method best's noise model from the dataset (options.estimate_robot_sigma), or
/// options.robot_sigma as given. Two variance components, cov(e_i) = kappa^2 C_i + sigma_r^2 I
/// (C_i the circle fit's centre covariance, sigma_r the robot's position noise), estimated by
/// iterated maximum likelihood with a REML-style degrees-of-freedom correction over the m
/// inliers of the robust solve (k unknowns): at the estimate the whitened residuals sum to
/// 3 m - k. The solve and its gate are redone with the new components until they settle.
/// \throws as solveHandEye.
RobotNoiseEstimate estimateRobotNoise(const AlignedVector<HandEyeObservation>& observations,
                                      const HandEyeOptions& options);

/// Chi-square test of a solution against the largest plausible robot noise: the used
/// samples' residual vectors e_i (scanner frame: R_total^T e_i) whitened by
/// C_i + max_robot_sigma^2 I must stay below the 99.9 % quantile of chi-square with
/// 3 m - unknowns degrees of freedom, and at least half of all samples must agree with the
/// solution (each one's own statistic within the 3-dof 99.9 % quantile). A failure
/// means no robot within the bound explains the residuals: wrong pairing, convention, side,
/// units or radius. `unknowns` counts the solved parameters (6 + 3 with p estimated + extras).
PlausibilityTest testPlausibility(const AlignedVector<HandEyeObservation>& observations,
                                  const HandEyeSolution& solution, Setup setup, double max_robot_sigma,
                                  int unknowns);

/// e_i of formats.md for a given transform/sphere centre; side from obs.side, and for
/// kSideAuto the smaller residual of the two signs.
double handEyeResidual(Setup setup, const ScannerTransform& transform,
                       const Eigen::Vector3d& sphere_center, const HandEyeObservation& obs);

}  // namespace spherecal
