// SPDX-License-Identifier: BSD-3-Clause
// The pipeline with hand-eye models: a scanner that sees the sphere larger than
// its certificate gets rigid+radius, the result carries R_eff, verify uses it, apply uses the
// chosen matrix (scale included), and `sphere.radius: estimate` estimates the radius.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "support/sim_profiles.h"
#include "support/temp_dir.h"
#include "spherecal/calibration/apply.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"

namespace {

using spherecal::CalibrationResult;
namespace fs = std::filesystem;

/// The clean preset with a radius the scanner sees `offset` mm off its certificate.
spherecal::SimulatedDataset simulateOffset(double offset, unsigned seed, const fs::path& dir) {
  spherecal::SimConfig c = spherecal::simPreset("clean");
  c.radius_certificate_error = offset;
  spherecal::SimulatedDataset sim = spherecal::simulate(c, seed);
  spherecal::writeSimulatedDataset(sim, dir, spherecal::PoseConvention::Quaternion,
                                   spherecal::PcdEncoding::Binary);
  return sim;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The `radius: R` line of a written dataset manifest.
const std::regex& radiusLine() {
  static const std::regex line("radius: [0-9.eE+-]+");
  return line;
}

/// DIR/NAME: DIR/dataset.yaml with its radius line replaced by `replacement`.
fs::path withRadius(const fs::path& dir, const std::string& name, const std::string& replacement) {
  std::ofstream(dir / name) << std::regex_replace(readAll(dir / "dataset.yaml"), radiusLine(), replacement);
  return dir / name;
}

std::string estimateFrom(double nominal) { return "radius: estimate\n  nominal: " + std::to_string(nominal); }

TEST(CalibrationModels, RadiusOffsetGivesRigidRadiusAndVerifyUsesIt) {
  spherecal::test::TempDir dir;
  const double offset = 0.3;
  const spherecal::SimulatedDataset sim = simulateOffset(offset, 3, dir.path());
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  const CalibrationResult res = spherecal::calibrate(ds, {});
  EXPECT_EQ(res.model, "rigid+radius");
  ASSERT_TRUE(res.sphere_radius_effective && res.sphere_radius_effective_sigma);
  EXPECT_NEAR(*res.sphere_radius_effective, sim.truth.sphere_radius_true, 5 * *res.sphere_radius_effective_sigma);
  ASSERT_EQ(res.models.size(), 4u);
  int chosen = 0;
  for (const spherecal::ModelScore& m : res.models) chosen += m.chosen;
  EXPECT_EQ(chosen, 1);
  ASSERT_TRUE(res.loo_mean);
  // Rows use d = sqrt(R_eff^2 - r^2).
  for (const spherecal::SampleResult& s : res.samples) {
    if (!s.used) continue;
    const double R = *res.sphere_radius_effective;
    EXPECT_NEAR(std::abs(s.center_scanner.y()), std::sqrt(R * R - s.section_radius * s.section_radius), 1e-9);
  }
  // Every row's residual is the one at R_eff: the solver's e_i (calibrate samples, gated ones
  // included) and the evaluation's (verify samples) equal the residual vector recomputed from
  // the row's centre, whose d comes from R_eff (centresAtSolvedRadius). Samples whose section
  // exceeds the manifest's radius gave no centre (the fit refuses them before R_eff exists).
  std::size_t rows = 0;
  for (const spherecal::SampleResult& s : res.samples) {
    if (!s.center_scanner.allFinite()) continue;  // no centre: a section above the manifest's R
    ASSERT_TRUE(s.residual_vector) << s.scan;
    EXPECT_NEAR(s.residual, s.residual_vector->norm(), 1e-9) << s.scan;
    ++rows;
  }
  ASSERT_TRUE(res.verify);
  EXPECT_GE(rows, res.calibrate.count + res.verify->count);
  // Written and read back, verify computes the centres with R_eff: its residuals are those
  // of calibrate; without R_eff (the certificate) they are larger.
  spherecal::writeResult(res, dir / "result.yaml");
  const CalibrationResult read = spherecal::readResult(dir / "result.yaml");
  const CalibrationResult ver = spherecal::verifyCalibration(read, ds, {});
  CalibrationResult certificate = read;
  certificate.sphere_radius_effective.reset();
  const CalibrationResult ver_nominal = spherecal::verifyCalibration(certificate, ds, {});
  ASSERT_TRUE(ver.verify && ver_nominal.verify);
  EXPECT_LT(ver.verify->mean, ver_nominal.verify->mean);
  for (std::size_t i = 0; i < res.samples.size(); ++i)
    if (res.samples[i].used) {
      EXPECT_NEAR(ver.samples[i].residual, res.samples[i].residual, 1e-9);
    }
}

// Found by a review of hard datasets: with the model choice on, the affine absorbed poses in m
// read as mm (2315 mm and 31 deg off, status ok) and rigid+scale absorbed every side given
// wrongly as a mirror (s_x -0.998, 180 deg off, status ok), where the rigid solve alone is
// refused with the cause. The choice now keeps rigid when the rigid solution is implausible
// (the caller then refuses it with its likely causes), and a mirrored model is no candidate.
TEST(CalibrationModels, TheChoiceDoesNotRescueAnImplausibleRigidSolution) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = spherecal::simulate(spherecal::simPreset("paper"), 1);
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  auto refusal = [](const spherecal::Dataset& d) -> std::pair<std::string, CalibrationResult> {
    try {
      spherecal::calibrate(d, spherecal::CalibrationOptions{});
    } catch (const spherecal::ImplausibleCalibration& e) {
      return {e.what(), e.result()};
    }
    return {"accepted", {}};
  };
  spherecal::Dataset metres = ds;
  for (spherecal::DatasetSample& smp : metres.samples) smp.T_BE.translation() /= 1000.0;
  const auto [why_m, failed_m] = refusal(metres);
  EXPECT_NE(why_m.find("units (poses in m read as mm"), std::string::npos) << why_m;
  EXPECT_EQ(failed_m.model, "rigid");
  bool noted = false;
  for (const std::string& n : failed_m.notes) noted |= n.rfind("no model but rigid is chosen: the rigid solution is implausible", 0) == 0;
  EXPECT_TRUE(noted);
  spherecal::Dataset mirrored = ds;
  for (spherecal::DatasetSample& smp : mirrored.samples)
    smp.side = smp.side == spherecal::Side::Plus ? spherecal::Side::Minus : spherecal::Side::Plus;
  const auto [why_s, failed_s] = refusal(mirrored);
  EXPECT_NE(why_s.find("side (center_side fixes the sign of y)"), std::string::npos) << why_s;
  // The mirror itself, where a bound no robot has lets the rigid solution pass (the choice then
  // runs): rigid+scale's s_x < 0 is refused as a candidate, with the reason, and not chosen.
  spherecal::CalibrationOptions lax;
  lax.hand_eye.max_robot_sigma = 1e3;
  const CalibrationResult chosen = spherecal::calibrate(mirrored, lax);
  EXPECT_NE(chosen.model, "rigid+scale");
  bool mirror_noted = false;
  for (const std::string& n : chosen.notes)
    mirror_noted |= n.find("model rigid+scale not compared: scanner scale s_x -") == 0 &&
                    n.find("the transform mirrors the scanner frame") != std::string::npos;
  EXPECT_TRUE(mirror_noted);
}

// Found by the same review: eye-in-hand data under `setup: eye-to-hand` was refused with
// "inverting every pose" as its only likely cause; the setup itself is now checked and named.
TEST(CalibrationModels, AMislabelledSetupIsNamedAsALikelyCause) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = spherecal::simulate(spherecal::simPreset("eye-in-hand"), 1);
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  ds.setup = spherecal::Setup::EyeToHand;
  try {
    spherecal::calibrate(ds, {});
    ADD_FAILURE() << "accepted";
  } catch (const spherecal::ImplausibleCalibration& e) {
    EXPECT_NE(std::string(e.what()).find("setup (the manifest says eye-to-hand): setup: eye-in-hand calibrates at rms"),
              std::string::npos)
        << e.what();
  }
}

// --fast-loo's folds start from the full solutions (FastFolds). On the eye-in-hand preset,
// seed 1, undamped Gauss-Newton overshot in a rigid+radius fold and the rising cost was taken
// for convergence: that model's leave-one-out read 0.0631 mm against the cold folds' 0.0624
// (1.1 %). A step that raises the cost now leaves the fold to the cold solve; every model's
// figure is the cold one's within 1e-6, as measured on every preset and real set.
TEST(CalibrationModels, FastFoldsMatchTheColdOnesOnTheEyeInHandPreset) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = spherecal::simulate(spherecal::simPreset("eye-in-hand"), 1);
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  spherecal::CalibrationOptions from_full;
  from_full.fast_leave_one_out = true;
  const CalibrationResult cold = spherecal::calibrate(ds, {});
  const CalibrationResult fast = spherecal::calibrate(ds, from_full);
  EXPECT_EQ(fast.model, cold.model);
  ASSERT_EQ(fast.models.size(), cold.models.size());
  ASSERT_FALSE(cold.models.empty());
  for (std::size_t m = 0; m < cold.models.size(); ++m) {
    SCOPED_TRACE(cold.models[m].name);
    EXPECT_NEAR(fast.models[m].loo_mean, cold.models[m].loo_mean, 1e-6 * cold.models[m].loo_mean);
    EXPECT_NEAR(fast.models[m].loo_max, cold.models[m].loo_max, 1e-6 * cold.models[m].loo_max);
  }
}

// Found by the same review: three samples with the sphere centre given leave folds of two,
// which no model solves; the result's model table then listed the chosen rigid with a
// leave-one-out of 0 mm (and calibrate printed "mean 0.0000 max 0.0000"), which reads as
// measured. A model no fold scored is left out of the table (formats.md, "Models").
TEST(CalibrationModels, AModelNoFoldScoredIsNotListedWithAZeroFigure) {
  spherecal::test::TempDir dir;
  spherecal::SimConfig c = spherecal::simPreset("paper");
  c.n_calibrate = 3;
  c.write_sphere_center = true;
  const spherecal::SimulatedDataset sim = spherecal::simulate(c, 6);
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  const CalibrationResult res = spherecal::calibrate(spherecal::loadDataset(dir / "dataset.yaml"), {});
  EXPECT_EQ(res.model, "rigid");
  for (const spherecal::ModelScore& m : res.models) {
    EXPECT_TRUE(std::isfinite(m.loo_mean) && m.loo_mean > 0) << m.name;
  }
  EXPECT_FALSE(res.loo_mean && *res.loo_mean == 0);
}

TEST(CalibrationModels, FixedModelAndPaperMethodsRefuseOne) {
  spherecal::test::TempDir dir;
  simulateOffset(0.0, 4, dir.path());
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "dataset.yaml");
  spherecal::CalibrationOptions o;
  o.model = spherecal::HandEyeModel::RigidScale;
  const CalibrationResult res = spherecal::calibrate(ds, o);
  EXPECT_EQ(res.model, "rigid+scale");
  ASSERT_TRUE(res.scanner_scale);
  EXPECT_FALSE(res.transform.isRigid()) << "R diag(s) is not a rotation";
  const Eigen::Matrix3d M = res.transform.matrix().topLeftCorner<3, 3>();
  EXPECT_NEAR(M.col(0).norm(), (*res.scanner_scale)(0), 1e-12);
  EXPECT_NEAR(M.col(2).norm(), (*res.scanner_scale)(1), 1e-12);
  // apply maps every point through the matrix as written (the scale included).
  const auto cloud = spherecal::applyCalibration(res, ds, spherecal::ApplyOptions{});
  ASSERT_FALSE(cloud.empty());
  const spherecal::Profile first = spherecal::loadProfile(ds.samples[cloud[0].sample].scan_path, 1.0);
  const pcl::PointXYZI& p0 = first.cloud->points.at(0);
  const Eigen::Vector4d expect = spherecal::scannerToTarget(ds.setup, res.transform, ds.samples[cloud[0].sample].T_BE) *
                                 Eigen::Vector4d(p0.x, p0.y, p0.z, 1);
  EXPECT_NEAR(cloud[0].x, expect.x(), 1e-3);
  EXPECT_NEAR(cloud[0].z, expect.z(), 1e-3);
  o.method = spherecal::HandEyeMethod::Paper;
  EXPECT_THROW(spherecal::calibrate(ds, o), spherecal::InvalidInput);
}

TEST(CalibrationModels, ManifestRadiusEstimate) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = simulateOffset(0.0, 5, dir.path());
  const std::string text = readAll(dir / "dataset.yaml");
  ASSERT_TRUE(std::regex_search(text, radiusLine())) << text;
  const double nominal = sim.truth.sphere_radius_true + 0.5;
  const spherecal::Dataset ds = spherecal::loadDataset(withRadius(dir.path(), "estimate.yaml", estimateFrom(nominal)));
  EXPECT_TRUE(ds.sphere_radius_estimate);
  EXPECT_DOUBLE_EQ(ds.sphere_radius, nominal);
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const CalibrationResult res = spherecal::calibrate(ds, o);
  EXPECT_EQ(res.model, "rigid+radius");
  ASSERT_TRUE(res.sphere_radius_effective);
  EXPECT_NEAR(*res.sphere_radius_effective, sim.truth.sphere_radius_true, 5 * *res.sphere_radius_effective_sigma);

  // Bad manifests name the key.
  const auto message = [&](const std::string& replacement) {
    try {
      spherecal::loadDataset(withRadius(dir.path(), "bad.yaml", replacement));
    } catch (const spherecal::InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("radius: estimate").find("sphere.nominal: required"), std::string::npos);
  EXPECT_NE(message("radius: 15\n  nominal: 15").find("sphere.nominal: only allowed"), std::string::npos);
  EXPECT_NE(message("radius: estimate\n  nominal: -2").find("sphere.nominal"), std::string::npos);
}

// A nominal below the radius the scanner sees (here 1 % below the truth, inside the fit's
// 3 % plausibility): the sections above the nominal are the equator's, the ones that tell
// R_eff best. They are kept (centre on the equator at the nominal, placed at R_eff by
// rigid+radius), not refused as sections wider than the sphere; refusing them biased R_eff
// low (bench/README.md, "A nominal radius below the sphere's").
TEST(CalibrationModels, RadiusEstimateKeepsSectionsAboveTheNominal) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = simulateOffset(0.0, 5, dir.path());
  const double nominal = 0.99 * sim.truth.sphere_radius_true;
  const spherecal::Dataset ds = spherecal::loadDataset(withRadius(dir.path(), "estimate.yaml", estimateFrom(nominal)));
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const CalibrationResult res = spherecal::calibrate(ds, o);
  int above = 0;
  for (const spherecal::SampleResult& s : res.samples) {
    EXPECT_EQ(s.reason.find("exceeds"), std::string::npos) << s.scan << ": " << s.reason;
    above += s.section_radius > nominal;
  }
  EXPECT_GT(above, 0) << "no section above the nominal: the case is not exercised";
  ASSERT_TRUE(res.sphere_radius_effective && res.sphere_radius_effective_sigma);
  EXPECT_NEAR(*res.sphere_radius_effective, sim.truth.sphere_radius_true, 5 * *res.sphere_radius_effective_sigma);
  // The same sections against a certified radius are still refused.
  const CalibrationResult given =
      spherecal::calibrate(spherecal::loadDataset(withRadius(dir.path(), "given.yaml", "radius: " + std::to_string(nominal))), o);
  int refused = 0;
  for (const spherecal::SampleResult& s : given.samples) refused += s.reason.find("exceeds sphere radius") != std::string::npos;
  EXPECT_GT(refused, 0);
}

// The sd of R_eff when a section lies where d's sd is floored (sectionToSphereCenter: at
// sqrt(2 N sigma_r), reached at d* = r sigma_r / floor) while dd/dR = R / d keeps growing:
// the covariance's map caps such a section's slope where the floor begins. Paper preset seed
// 13 from a nominal 0.2 % high: R_eff 0.0016 mm off read sd 0.00017, 9.7 sd; with the cap
// 2.6 sd (bench/README.md, "The sd of R_eff at the equator"). A sound sd keeps |z| below 4
// but for 1 in 16,000.
TEST(CalibrationModels, TheRadiusSdHoldsWhenASectionSitsAtTheEquator) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = spherecal::simulate(spherecal::simPreset("paper"), 13);
  spherecal::writeSimulatedDataset(sim, dir.path(), spherecal::PoseConvention::Quaternion, spherecal::PcdEncoding::Binary);
  const double R = sim.truth.sphere_radius_true;
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const CalibrationResult res =
      spherecal::calibrate(spherecal::loadDataset(withRadius(dir.path(), "est.yaml", estimateFrom(1.002 * R))), o);
  ASSERT_TRUE(res.sphere_radius_effective && res.sphere_radius_effective_sigma);
  ASSERT_TRUE(res.sphere_radius_solved_at);  // 1.002 R was rejected: the rounds ran
  // The case is exercised: a used section whose d at R_eff lies below its own d*, the depth
  // where its d sd reaches the floor (sigma_r from measuring the profile again).
  const spherecal::Dataset ds = spherecal::loadDataset(dir / "est.yaml");
  const spherecal::ProfileFitOptions fit = spherecal::profileFitOptionsFor(ds, o);
  int floored = 0;
  for (std::size_t i = 0; i < res.samples.size(); ++i) {
    const spherecal::SampleResult& s = res.samples[i];
    const double d = std::abs(s.center_scanner.y());
    if (!s.used || !(d > 0) || d > 1) continue;  // d* is ~0.1 mm here: measure only the few near it
    const spherecal::ProfileMeasurement m = spherecal::measureProfile(
        *spherecal::loadProfile(ds.samples[i].scan_path, ds.unit_scale).cloud, fit, ds.samples[i].T_BE, spherecal::Side::Plus);
    ASSERT_TRUE(m.ok) << s.scan << ": " << m.reason;
    const double sr = m.observation.sigma_r, floor = std::sqrt(2 * *res.sphere_radius_solved_at * sr);
    floored += d < s.section_radius * sr / floor;
  }
  EXPECT_GT(floored, 0) << "no section below d*: the cap is not exercised";
  EXPECT_LT(std::abs(*res.sphere_radius_effective - R), 4 * *res.sphere_radius_effective_sigma)
      << *res.sphere_radius_effective << " +- " << *res.sphere_radius_effective_sigma;
}

/// The radius a verify result placed its centres at, from a sample well inside it: r^2 + d^2.
double radiusUsed(const CalibrationResult& v) {
  for (const spherecal::SampleResult& s : v.samples)
    if (s.reason.empty() && std::isfinite(s.section_radius) && s.center_scanner.y() != 0) {
      const double R = std::hypot(s.section_radius, s.center_scanner.y());
      if (s.section_radius < 0.8 * R) return R;
    }
  return std::nan("");
}

// The nominal is where the radius estimate starts, not what it finds: each section's depth
// and its covariance, the noise estimate and the rigid start are taken at the radius solved
// at, so the calibration runs again at R_eff until R_eff stays within 0.1 sd of it. Before,
// a nominal 0.5 mm high read R_eff 0.0059 mm low here (11 sd of the fixed point's sd) while
// one 2 % low read it 0.0001 mm low (bench/README.md, "The radius estimate at its fixed
// point"). Each run stops within about 0.15 sd of the fixed point (0.1 sd step, contraction
// <= 0.6 per round), so the two agree to 0.5 sd.
TEST(CalibrationModels, TheRadiusEstimateDoesNotDependOnTheNominal) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = simulateOffset(0.0, 5, dir.path());
  const double R = sim.truth.sphere_radius_true;
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const double low = 0.98 * R, high = R + 0.5;
  const CalibrationResult a =
      spherecal::calibrate(spherecal::loadDataset(withRadius(dir.path(), "low.yaml", estimateFrom(low))), o);
  const CalibrationResult b =
      spherecal::calibrate(spherecal::loadDataset(withRadius(dir.path(), "high.yaml", estimateFrom(high))), o);
  ASSERT_TRUE(a.sphere_radius_effective && a.sphere_radius_effective_sigma);
  ASSERT_TRUE(b.sphere_radius_effective && b.sphere_radius_effective_sigma);
  const double sd = std::max(*a.sphere_radius_effective_sigma, *b.sphere_radius_effective_sigma);
  EXPECT_NEAR(*a.sphere_radius_effective, *b.sphere_radius_effective, 0.5 * sd);
  EXPECT_NEAR(*b.sphere_radius_effective, R, 4 * *b.sphere_radius_effective_sigma);
  // The result still states the manifest's nominal, and says the rounds it took and the
  // radius of the last one (within 0.1 sd of its R_eff: the rule that stopped them), which
  // the result file keeps.
  EXPECT_DOUBLE_EQ(a.sphere_radius.value_or(0), low);
  EXPECT_DOUBLE_EQ(b.sphere_radius.value_or(0), high);
  ASSERT_TRUE(b.sphere_radius_solved_at);
  EXPECT_NEAR(*b.sphere_radius_solved_at, *b.sphere_radius_effective, 0.1 * *b.sphere_radius_effective_sigma);
  spherecal::writeResult(b, dir / "high.result.yaml");
  EXPECT_EQ(spherecal::readResult(dir / "high.result.yaml").sphere_radius_solved_at, b.sphere_radius_solved_at);
  const auto refused = [&](const std::string& from, const std::string& to) {
    std::string text = readAll(dir / "high.result.yaml");
    if (text.find(from) == std::string::npos) return "'" + from + "' not in the result";
    text.replace(text.find(from), from.size(), to);
    std::ofstream(dir / "bad.result.yaml") << text;
    try {
      spherecal::readResult(dir / "bad.result.yaml");
    } catch (const spherecal::InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused("sphere_radius_solved_at: ", "sphere_radius_solved_at: -").find("sphere_radius_solved_at: expected a radius > 0"),
            std::string::npos);
  EXPECT_NE(refused("sphere_radius_estimated: true", "sphere_radius_estimated: false").find("only written with"),
            std::string::npos);
  // Both nominals were rejected, so both ran again (the case is exercised), and say so.
  for (const CalibrationResult* r : {&a, &b}) {
    EXPECT_TRUE(r->sphere_radius_solved_at);
    bool noted = false;
    for (const std::string& n : r->notes) noted |= n.rfind(spherecal::kRadiusRoundsNote, 0) == 0;
    EXPECT_TRUE(noted);
  }
  // The rows are the last solve's: their centres sit at R_eff. Their r_over_R stays a
  // fraction of sphere_radius, the nominal (docs/formats.md), as does the band.
  EXPECT_NEAR(radiusUsed(b), *b.sphere_radius_effective, 1e-9 * R);
  int rows = 0;
  for (const spherecal::SampleResult& s : b.samples)
    if (s.r_over_R) {
      EXPECT_DOUBLE_EQ(*s.r_over_R, s.section_radius / high) << s.scan;
      ++rows;
    }
  EXPECT_GT(rows, 0);
}

// After `sphere.radius: estimate`, sphere_radius is a nominal: R_eff - nominal holds the
// nominal's own error, not only the scanner's offset. Verify on a certified sphere within
// kSeenRadiusTolerance of R_eff (the sphere the calibration saw) evaluates it at R_eff;
// carrying the difference put the nominal's 2 % into every centre (bench/README.md, "Verify
// after a radius estimate"). A certified sphere further off is another one, and the
// difference is carried as after a certificate. The flag survives the result file.
TEST(CalibrationModels, VerifyAfterARadiusEstimateSeesTheSameSphereAtItsEstimate) {
  spherecal::test::TempDir dir;
  const spherecal::SimulatedDataset sim = simulateOffset(0.0, 5, dir.path());
  const double nominal = 0.98 * sim.truth.sphere_radius_true;
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const spherecal::Dataset certified = spherecal::loadDataset(dir / "dataset.yaml");
  const CalibrationResult estimated =
      spherecal::calibrate(spherecal::loadDataset(withRadius(dir.path(), "estimate.yaml", estimateFrom(nominal))), o);
  EXPECT_TRUE(estimated.sphere_radius_estimated);
  ASSERT_TRUE(estimated.sphere_radius_effective && estimated.sphere_radius_effective_sigma);
  spherecal::writeResult(estimated, dir / "estimated.result.yaml");
  const CalibrationResult read = spherecal::readResult(dir / "estimated.result.yaml");
  EXPECT_TRUE(read.sphere_radius_estimated);
  const CalibrationResult given = spherecal::calibrate(certified, o);
  EXPECT_FALSE(given.sphere_radius_estimated);

  // Verify's result is of the certified dataset: no radius rounds of its own, so it does not
  // keep the calibration's sphere_radius_solved_at, and its file reads back.
  ASSERT_TRUE(read.sphere_radius_solved_at);
  const CalibrationResult verified = spherecal::verifyCalibration(read, certified, {});
  EXPECT_FALSE(verified.sphere_radius_solved_at);
  spherecal::writeResult(verified, dir / "verified.result.yaml");
  EXPECT_NO_THROW(spherecal::readResult(dir / "verified.result.yaml"));
  const double rms_given = spherecal::verifyCalibration(given, certified, {}).verify.value().rms;
  const double rms_estimated = spherecal::verifyCalibration(read, certified, {}).verify.value().rms;
  // The old rule on the same result: certificate + (R_eff - nominal).
  CalibrationResult carried = read;
  carried.sphere_radius_estimated = false;
  const double rms_carried = spherecal::verifyCalibration(carried, certified, {}).verify.value().rms;
  // The two calibrations differ by R_eff's error (a few sigma) in the centres' d, which moves
  // the transform along y by about as much: within that of the certified calibration's rms.
  const double d_reff = std::abs(*estimated.sphere_radius_effective - sim.truth.sphere_radius_true);
  EXPECT_LT(d_reff, 5 * *estimated.sphere_radius_effective_sigma);
  EXPECT_LT(rms_estimated, rms_given + 5 * *estimated.sphere_radius_effective_sigma) << rms_given;
  // The case is exercised: carrying the nominal's 2 % (0.3 mm here) is far off.
  EXPECT_GT(rms_carried, rms_given + 0.5 * (sim.truth.sphere_radius_true - nominal)) << rms_carried;
  // The radius the centres were placed at (to rounding: sqrt of r^2 + d^2 well off the equator).
  const double R_eff = *read.sphere_radius_effective, R = sim.truth.sphere_radius_true;
  EXPECT_NEAR(radiusUsed(spherecal::verifyCalibration(read, certified, {})), R_eff, 1e-9 * R);
  // Another sphere, certified 10 % smaller (beyond the tolerance): the difference carried.
  const spherecal::Dataset other =
      spherecal::loadDataset(withRadius(dir.path(), "other.yaml", "radius: " + std::to_string(0.9 * R)));
  EXPECT_NEAR(radiusUsed(spherecal::verifyCalibration(read, other, {})),
              other.sphere_radius + (R_eff - *read.sphere_radius), 1e-9 * R);
}

// The choice is made inside each fold of a nested leave-one-out, as a user's run
// makes it, and it must not flip there: rigid truth keeps rigid in every fold; an effective
// radius 1.3 % off the certificate (HandEyeSync's R_eff reads 39.45-39.95 mm for 40) gives
// rigid+radius in every fold that has a held-out centre (accuracy_model_choice: 100 and 99 of
// 100 folds over 5 seeds).
TEST(CalibrationModels, TheChoiceDoesNotFlipBetweenTheFoldsOfANestedLeaveOneOut) {
  for (const double radius_error : {0.0, -0.013}) {
    SCOPED_TRACE(radius_error);
    spherecal::SimConfig cfg = spherecal::simPreset("paper");
    cfg.radius_certificate_error = radius_error * cfg.sphere_radius;
    const spherecal::SimulatedDataset sim = spherecal::simulate(cfg, 2);
    const auto clouds = spherecal::test::finiteProfiles(sim);
    const std::string expected = radius_error == 0 ? "rigid" : "rigid+radius";
    int folds = 0;
    for (std::size_t k = 0; k < sim.dataset.samples.size(); ++k) {
      if (sim.dataset.samples[k].role != spherecal::Role::Calibrate) continue;
      spherecal::Dataset fold = sim.dataset;
      fold.samples[k].role = spherecal::Role::Verify;
      const CalibrationResult r =
          spherecal::calibrate(fold, [&](std::size_t i) { return clouds[i]; }, spherecal::CalibrationOptions{});
      if (!std::isfinite(r.samples[k].residual)) continue;
      EXPECT_EQ(r.model, expected) << "fold " << k;
      ++folds;
    }
    EXPECT_GE(folds, 18);
  }
}

}  // namespace
