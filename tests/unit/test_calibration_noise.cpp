// SPDX-License-Identifier: BSD-3-Clause
// Nuisance parameters estimated from the data, and the plausibility refusal: the
// robot's position noise recovered as a variance component on the simulator; wrongly paired
// poses, a wrong pose convention, a wrong side and a wrong sphere radius refused as
// implausible, with the cause named.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/registration/observation.h"
#include "spherecal/error.h"
#include "spherecal/sim/simulator.h"
#include "support/sim_profiles.h"

namespace spherecal {
namespace {

using test::finiteProfiles;

CalibrationResult calibrateSim(const SimulatedDataset& sim, const Dataset& dataset, CalibrationOptions o = {}) {
  const auto finite = finiteProfiles(sim);
  o.leave_one_out = false;
  return calibrate(dataset, [&](std::size_t i) { return finite[i]; }, o);
}

/// The implausibility message of calibrating `dataset` (fails the test when it calibrates).
std::string refusal(const SimulatedDataset& sim, const Dataset& dataset, const CalibrationOptions& o = {}) {
  try {
    const CalibrationResult r = calibrateSim(sim, dataset, o);
    ADD_FAILURE() << "calibrated at rms " << r.calibrate.rms << " mm";
  } catch (const ImplausibleCalibration& e) {
    EXPECT_EQ(e.result().status, "failed");
    EXPECT_FALSE(e.result().failure.empty());
    EXPECT_TRUE(e.result().plausibility && !e.result().plausibility->passed);
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The paper preset with its robot's repeatability set to sigma (orientation noise off, so
// that the isotropic position model is the truth), 30 calibrate samples. The variance
// component has 3 x 30 - 9 = 81 degrees of freedom; with the centres' own noise small
// beside the robot's, sd(sigma_hat) / sigma ~ 1 / sqrt(2 x 81) = 0.079, and the mean of S
// seeds has standard error 0.079 / sqrt(S). Bound: 4 standard errors plus 3 % for the
// gate's truncation of the tails and the linearisation.
TEST(RobotNoise, VarianceComponentRecoversTheSimulatorsRobotSigma) {
  const int seeds = 12;
  for (const double sigma : {0.05, 0.2, 0.5}) {
    for (const char* preset : {"paper", "eye-in-hand"}) {
      SCOPED_TRACE(std::string(preset) + " robot sigma " + std::to_string(sigma));
      double sum = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        SimConfig cfg = simPreset(preset);
        cfg.robot.position_sigma = sigma;
        cfg.robot.rotation_sigma_deg = 0;
        cfg.n_calibrate = 30;
        cfg.n_verify = 0;
        const SimulatedDataset sim = simulate(cfg, 500 + seed);
        const CalibrationResult r = calibrateSim(sim, sim.dataset);
        ASSERT_TRUE(r.robot_noise);
        EXPECT_TRUE(r.robot_noise->estimated);
        EXPECT_EQ(r.robot_noise->prior_mm, 0.05);
        sum += r.robot_noise->sigma_mm / sigma;
      }
      const double mean = sum / seeds;
      std::printf("[ info     ] %s sigma %.2f: estimate / truth %.3f\n", preset, sigma, mean);
      EXPECT_NEAR(mean, 1.0, 4 * 0.079 / std::sqrt(seeds) + 0.03);
    }
  }
}

// The robot's orientation noise as a third component (HandEyeOptions::estimate_robot_rotation):
// eye-to-hand with the sphere ~147 mm off the flange, orientation noise 0.02 deg (0.05 mm at
// the lever) beside 0.01 mm of position noise. 30 samples give 81 degrees of freedom shared by
// three components, so one seed's estimate scatters by ~0.15 relative; the mean of 12 seeds
// by ~0.045. Bound: 4 standard errors plus 5 % for the gate and the linearisation. Off (the
// default), the component is not estimated and nothing is reported.
TEST(RobotNoise, OrientationComponentRecoversTheSimulatorsRotationSigma) {
  const int seeds = 12;
  const double rot = 0.02;
  double sum = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    SimConfig cfg = simPreset("paper");
    cfg.robot.position_sigma = 0.01;
    cfg.robot.rotation_sigma_deg = rot;
    cfg.n_calibrate = 30;
    cfg.n_verify = 0;
    const SimulatedDataset sim = simulate(cfg, 900 + seed);
    CalibrationOptions o;
    o.hand_eye.estimate_robot_rotation = true;
    const CalibrationResult r = calibrateSim(sim, sim.dataset, o);
    ASSERT_TRUE(r.robot_noise && r.robot_noise->rotation_sigma_deg) << "seed " << seed;
    sum += *r.robot_noise->rotation_sigma_deg / rot;
    if (seed == 1) {
      const CalibrationResult off = calibrateSim(sim, sim.dataset);
      ASSERT_TRUE(off.robot_noise);
      EXPECT_FALSE(off.robot_noise->rotation_sigma_deg);
    }
  }
  const double mean = sum / seeds;
  std::printf("[ info     ] orientation estimate / truth %.3f\n", mean);
  EXPECT_NEAR(mean, 1.0, 4 * 0.15 / std::sqrt(seeds) + 0.05);
}

TEST(RobotNoise, AGivenRobotSigmaIsUsedAsGiven) {
  SimConfig cfg = simPreset("paper");
  cfg.robot.position_sigma = 0.2;
  const SimulatedDataset sim = simulate(cfg, 7);
  CalibrationOptions o;
  o.hand_eye.robot_sigma = 0.07;
  o.hand_eye.estimate_robot_sigma = false;
  const CalibrationResult r = calibrateSim(sim, sim.dataset, o);
  ASSERT_TRUE(r.robot_noise);
  EXPECT_FALSE(r.robot_noise->estimated);
  EXPECT_EQ(r.robot_noise->sigma_mm, 0.07);
  EXPECT_TRUE(std::any_of(r.notes.begin(), r.notes.end(), [](const std::string& n) { return contains(n, "as given"); }));
}

// bowResponse's model of a laser-line bow against the simulator's bowed sheet (SimScanner::
// bow: a ray's y grows as bow x^2 / (z_ref z tan^2 half-fan)), noise-free, for sections on
// both sides and off the field's middle: the measured centre moves by kappa (C_y / r f_x,
// -f_r, C_y / r f_z), kappa = bow / (z_ref z tan^2 half-fan) at the arc's mean range. The
// model drops the range factor's variation along the arc (+-r / z ~ 15 %): tolerance 25 %.
TEST(Bow, TheCircleFitsResponsePredictsTheSimulatorsBowShift) {
  SimScanner s;
  s.noise_sigma = 0;
  s.dropout_prob = 0;
  s.dropout_end_prob = 0;
  s.ramp_amplitude = 0;
  s.spike_prob = 0;
  s.end_cluster_prob = 0;
  const double R = 15, tan_h = s.fov_x / 2 / s.reference_distance;
  ProfileFitOptions fo;
  fo.sphere_radius = R;
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(0, 6, 90), Eigen::Vector3d(5, -8, 88), Eigen::Vector3d(-4, 3, 92)}) {
    SCOPED_TRACE("centre " + std::to_string(c.x()) + " " + std::to_string(c.y()) + " " + std::to_string(c.z()));
    const Side side = c.y() > 0 ? Side::Plus : Side::Minus;
    SimScanner flat = s, bowed = s;
    bowed.bow = 0.2;
    const ProfileMeasurement m0 = measureProfile(*simulateProfile(flat, c, R, 7), fo, Eigen::Isometry3d::Identity(), side);
    const ProfileMeasurement m1 = measureProfile(*simulateProfile(bowed, c, R, 7), fo, Eigen::Isometry3d::Identity(), side);
    ASSERT_TRUE(m0.ok && m1.ok) << m0.reason << m1.reason;
    const double sy = c.y() > 0 ? 1.0 : -1.0;
    const Eigen::Vector3d moved(m1.observation.x - m0.observation.x, sy * (m1.observation.d - m0.observation.d),
                                m1.observation.z - m0.observation.z);
    const Eigen::Vector3d f = m0.observation.bow_response;
    const double r = m0.observation.r, kappa = bowed.bow / (s.reference_distance * (c.z() - r) * tan_h * tan_h);
    const Eigen::Vector3d predicted = kappa * Eigen::Vector3d(c.y() / r * f(0), -f(2), c.y() / r * f(1));
    EXPECT_GT(moved.norm(), 1e-3);  // the bow moves the centre measurably (0.2 mm bow)
    EXPECT_LT((moved - predicted).norm(), 0.25 * moved.norm()) << "moved " << moved.transpose() << ", predicted "
                                                                << predicted.transpose();
  }
}

// The head's stated bow (manifest scanner: {bow, fov_x}) is the floor of the bow term's scale:
// the sigmas never narrow, and widen where the residuals saw less of the bow than stated (on
// some seeds they see more, and the stated bow then changes nothing); the result says so.
TEST(Bow, AStatedBowWidensTheSigmasAndIsNoted) {
  int widened = 0;
  for (std::uint64_t seed = 11; seed <= 14; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SimulatedDataset sim = simulate(simPreset("paper-cell"), seed);
    ASSERT_TRUE(sim.dataset.scanner);
    EXPECT_DOUBLE_EQ(sim.dataset.scanner->bow_mm, simPreset("paper-cell").scanner.bow);
    Dataset without = sim.dataset;
    without.scanner.reset();
    const CalibrationResult with_bow = calibrateSim(sim, sim.dataset);
    const CalibrationResult plain = calibrateSim(sim, without);
    EXPECT_EQ(with_bow.transform.matrix(), plain.transform.matrix());  // the estimate is untouched
    ASSERT_TRUE(with_bow.sigma_translation_mm && plain.sigma_translation_mm);
    const Eigen::Vector3d sw = *with_bow.sigma_translation_mm, sp = *plain.sigma_translation_mm;
    for (int a = 0; a < 3; ++a) EXPECT_GE(sw(a), sp(a) * (1 - 1e-9));
    widened += sw.norm() > (1 + 1e-6) * sp.norm();
    bool noted = false;
    for (const std::string& n : with_bow.notes) noted |= contains(n, "stated laser-line bow: 0.05 mm over a 32 mm field");
    EXPECT_TRUE(noted);
    for (const std::string& n : plain.notes) EXPECT_FALSE(contains(n, "laser-line bow")) << n;
  }
  EXPECT_GE(widened, 1);  // seed 12: the residuals saw no bow
}

TEST(Plausibility, ACorrectDatasetPassesEvenWithANoisyRobot) {
  for (const double sigma : {0.02, 0.5}) {
    SimConfig cfg = simPreset("hard");  // gross poses, background: rejected, not refused
    cfg.robot.position_sigma = sigma;
    const SimulatedDataset sim = simulate(cfg, 11);
    const CalibrationResult r = calibrateSim(sim, sim.dataset);
    ASSERT_TRUE(r.plausibility);
    EXPECT_TRUE(r.plausibility->passed) << "chi2 " << r.plausibility->chi2 << " limit " << r.plausibility->limit;
    EXPECT_EQ(r.status, "ok");
  }
}

TEST(Plausibility, WronglyPairedPosesAreRefusedAndThePairingNamed) {
  // Scans named 1..30 listed in the shell's lexical order (1, 10, 11, ..., 2, 20, ...) while
  // the poses stay in acquisition order: what `import --pair index` did with a glob.
  SimConfig cfg = simPreset("paper");
  const SimulatedDataset sim = simulate(cfg, 3);
  const std::size_t n = sim.dataset.samples.size();
  std::vector<std::string> names;
  for (std::size_t i = 0; i < n; ++i) names.push_back("scans/" + std::to_string(i + 1) + "_line.pcd");
  std::vector<std::size_t> lexical(n);
  for (std::size_t i = 0; i < n; ++i) lexical[i] = i;
  std::sort(lexical.begin(), lexical.end(), [&](std::size_t a, std::size_t b) { return names[a] < names[b]; });
  Dataset wrong = sim.dataset;
  SimulatedDataset shuffled = sim;
  for (std::size_t j = 0; j < n; ++j) {
    wrong.samples[j].scan = names[lexical[j]];
    shuffled.profiles[j] = sim.profiles[lexical[j]];  // row j shows scan lexical[j]
  }
  const std::string what = refusal(shuffled, wrong);
  EXPECT_TRUE(contains(what, "implausible calibration")) << what;
  EXPECT_TRUE(contains(what, "pairing order")) << what;
  EXPECT_TRUE(contains(what, "calibrates at rms")) << what;
  // The control of the radius test below: the manifest's radius is right, so it is not named.
  EXPECT_FALSE(contains(what, "sphere radius")) << what;
  EXPECT_FALSE(contains(what, "sphere.radius")) << what;
}

/// The number that follows `marker` in `what` (NaN when the marker is missing).
double numberAfter(const std::string& what, const std::string& marker) {
  const std::size_t at = what.find(marker);
  return at == std::string::npos ? std::nan("") : std::stod(what.substr(at + marker.size()));
}

TEST(Plausibility, AWrongSphereRadiusIsRefusedAndTheRadiusNamed) {
  // The manifest's radius 10 % over the sphere's (16.5 mm for 15): every centre's d_i =
  // sqrt(R^2 - r_i^2) is off by a different amount, which model rigid cannot absorb. The
  // likely cause's rigid+radius solve, tested on the centres at its own R_eff, explains it,
  // and its R_eff is the sphere's: within 5 of the standard deviations the message reports,
  // plus half a unit of the last of the 4 significant digits it prints.
  for (const unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("paper seed " + std::to_string(seed));
    const SimulatedDataset sim = simulate(simPreset("paper"), seed);
    const double truth = sim.dataset.sphere_radius;
    Dataset wrong = sim.dataset;
    wrong.sphere_radius = 1.1 * truth;
    CalibrationOptions o;
    o.model = HandEyeModel::Rigid;
    const std::string what = refusal(sim, wrong, o);
    EXPECT_TRUE(contains(what, "sphere radius (the manifest's sphere.radius, 16.5 mm, looks wrong")) << what;
    EXPECT_TRUE(contains(what, "model rigid+radius calibrates at rms")) << what;
    const double r_eff = numberAfter(what, "the data fit a sphere of radius ");
    const double sd = numberAfter(what, " mm (sd ");
    ASSERT_TRUE(std::isfinite(r_eff) && std::isfinite(sd) && sd > 0) << what;
    const double printed = 0.5 * std::pow(10.0, std::floor(std::log10(r_eff)) - 3);
    EXPECT_NEAR(r_eff, truth, 5 * sd + printed) << what;
    EXPECT_FALSE(contains(what, "none of the checked causes")) << what;
  }
}

TEST(Plausibility, AWrongPoseConventionIsRefused) {
  // Euler angles read in the wrong order: the rotation of each pose is transposed (an
  // extrinsic sequence read as intrinsic reverses it), translations untouched.
  const SimulatedDataset sim = simulate(simPreset("paper"), 4);
  Dataset wrong = sim.dataset;
  for (DatasetSample& s : wrong.samples) s.T_BE.linear().transposeInPlace();
  const std::string what = refusal(sim, wrong);
  EXPECT_TRUE(contains(what, "pose convention")) << what;
}

TEST(Plausibility, AWrongSideIsRefusedAndCenterSideAutoSuggested) {
  const SimulatedDataset sim = simulate(simPreset("paper"), 5);
  Dataset wrong = sim.dataset;
  int flipped = 0;
  for (DatasetSample& s : wrong.samples) {
    if (s.side == Side::Minus) ++flipped;
    s.side = Side::Plus;
  }
  ASSERT_GE(flipped, 5);
  const std::string what = refusal(sim, wrong);
  EXPECT_TRUE(contains(what, "center_side: auto")) << what;
}

TEST(Plausibility, TheCheckCanBeSwitchedOffForExperiments) {
  const SimulatedDataset sim = simulate(simPreset("paper"), 5);
  Dataset wrong = sim.dataset;
  for (DatasetSample& s : wrong.samples) s.side = Side::Plus;
  CalibrationOptions o;
  o.check_plausibility = false;
  const CalibrationResult r = calibrateSim(sim, wrong, o);
  ASSERT_TRUE(r.plausibility);
  EXPECT_FALSE(r.plausibility->passed);
  EXPECT_EQ(r.status, "ok");
}

}  // namespace
}  // namespace spherecal
