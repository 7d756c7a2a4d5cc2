// SPDX-License-Identifier: BSD-3-Clause
// Result YAML: exact round trip of a full result, a hand-written spec example, rigidPart,
// and the errors of readResult.
#include <cmath>
#include <fstream>
#include <limits>
#include <random>

#include <sys/stat.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "support/temp_dir.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/result.h"
#include "spherecal/text.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr double kResultTol = 500 * std::numeric_limits<double>::epsilon();
const double kResultNaN = std::numeric_limits<double>::quiet_NaN();

using TempDir = spherecal::test::TempDir;

/// Bitwise-equal doubles, NaN equal to NaN.
bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }
bool same(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return same(a.x(), b.x()) && same(a.y(), b.y()) && same(a.z(), b.z());
}

double randomAwkward(std::mt19937& rng) {
  // Values whose shortest decimal form needs 17 digits, tiny and huge magnitudes.
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> e(-30, 30);
  return u(rng) * std::pow(10.0, e(rng));
}

CalibrationResult fullResult(std::mt19937& rng) {
  CalibrationResult r;
  r.setup = Setup::EyeInHand;
  r.units = "mm";
  r.method = "best";
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.3, -0.5, 0.7, 0.1).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() << 0.1, -123.456789012345678, 1e-300;
  r.transform = ScannerTransform::rigid(T);
  r.sphere_center << randomAwkward(rng), 1.0 / 3.0, -0.0;
  r.sphere_center_estimated = true;
  r.calibrate = {20, 0.1 + 0.2, 2.0 / 7.0, 1e30};
  r.verify = ResidualStats{3, randomAwkward(rng), randomAwkward(rng), randomAwkward(rng)};
  const std::vector<std::string> names = {"scans/000.pcd", "scans/a b: c#d.pcd", "yes", "1.5",
                                          "quote\"back\\slash", "-dash", "[x]", "ümlaut/é.pcd"};
  for (std::size_t i = 0; i < names.size(); ++i) {
    SampleResult s;
    s.scan = names[i];
    s.role = i % 3 == 2 ? Role::Verify : Role::Calibrate;
    s.used = i % 3 != 2 && i != 4;
    s.reason = i == 4 ? "rejected: residual 3.2 > 5 sigma, {bad}" : (s.role == Role::Verify ? "verify sample" : "");
    s.section_radius = i == 1 ? kResultNaN : randomAwkward(rng);
    s.center_scanner << randomAwkward(rng), randomAwkward(rng), randomAwkward(rng);
    s.side = i % 2 ? Side::Minus : Side::Plus;
    s.residual = i == 1 ? kResultNaN : randomAwkward(rng);
    s.weight = i == 4 ? 0.0 : randomAwkward(rng);
    r.samples.push_back(s);
  }
  r.loo_mean = 0.123456789;
  r.loo_max = std::numeric_limits<double>::infinity();
  r.sigma_translation_mm = Eigen::Vector3d(1e-3, 2e-3, randomAwkward(rng));
  r.sigma_rotation_deg = Eigen::Vector3d(kResultNaN, 0.5, 0.25);
  r.sigma_sphere_center_mm = Eigen::Vector3d(0.01, 0.02, 0.03);
  r.condition_number = 12345.678901234567;
  r.tool_version = "0.1.0";
  r.dataset = "data/run 1/dataset.yaml";
  return r;
}

void expectSame(const CalibrationResult& a, const CalibrationResult& b) {
  EXPECT_EQ(a.setup, b.setup);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.method, b.method);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      EXPECT_TRUE(same(a.transform.matrix()(i, j), b.transform.matrix()(i, j))) << i << "," << j;
  EXPECT_TRUE(same(a.sphere_center, b.sphere_center));
  EXPECT_EQ(std::signbit(a.sphere_center.z()), std::signbit(b.sphere_center.z()));
  EXPECT_EQ(a.sphere_center_estimated, b.sphere_center_estimated);
  auto sameStats = [](const ResidualStats& x, const ResidualStats& y) {
    return x.count == y.count && same(x.rms, y.rms) && same(x.mean, y.mean) && same(x.max, y.max);
  };
  EXPECT_TRUE(sameStats(a.calibrate, b.calibrate));
  ASSERT_EQ(a.verify.has_value(), b.verify.has_value());
  if (a.verify) {
    EXPECT_TRUE(sameStats(*a.verify, *b.verify));
  }
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    SCOPED_TRACE("sample " + std::to_string(i));
    const SampleResult &x = a.samples[i], &y = b.samples[i];
    EXPECT_EQ(x.scan, y.scan);
    EXPECT_EQ(x.role, y.role);
    EXPECT_EQ(x.used, y.used);
    EXPECT_EQ(x.reason, y.reason);
    EXPECT_TRUE(same(x.section_radius, y.section_radius));
    EXPECT_TRUE(same(x.center_scanner, y.center_scanner));
    EXPECT_EQ(x.side, y.side);
    EXPECT_TRUE(same(x.residual, y.residual));
    EXPECT_TRUE(same(x.weight, y.weight));
  }
  auto sameOpt = [](const auto& x, const auto& y) { return x.has_value() == y.has_value() && (!x || same(*x, *y)); };
  EXPECT_TRUE(sameOpt(a.loo_mean, b.loo_mean));
  EXPECT_TRUE(sameOpt(a.loo_max, b.loo_max));
  EXPECT_EQ(a.loo_folds_from_full, b.loo_folds_from_full);
  EXPECT_TRUE(sameOpt(a.sigma_translation_mm, b.sigma_translation_mm));
  EXPECT_TRUE(sameOpt(a.sigma_rotation_deg, b.sigma_rotation_deg));
  EXPECT_TRUE(sameOpt(a.sigma_sphere_center_mm, b.sigma_sphere_center_mm));
  EXPECT_TRUE(same(a.condition_number, b.condition_number));
  EXPECT_EQ(a.tool_version, b.tool_version);
  EXPECT_EQ(a.dataset, b.dataset);
}

TEST(ResultYaml, FullRoundTripIsExact) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const CalibrationResult r = fullResult(rng);
    TempDir dir;
    const fs::path p = dir / "result.yaml";
    writeResult(r, p);
    const CalibrationResult back = readResult(p);
    expectSame(r, back);
    EXPECT_TRUE(back.transform.isRigid()) << "method best, no model: rigid";
    // and the text is a fixed point
    EXPECT_EQ(resultToYaml(back), resultToYaml(r));
  }
}

TEST(ResultYaml, ModelExtrasRoundTrip) {
  std::mt19937 rng(4);
  CalibrationResult r = fullResult(rng);
  r.model = "rigid+radius";
  r.sphere_radius = 40;
  r.sphere_radius_effective = 40.0 - 1.0 / 3.0;
  r.sphere_radius_effective_sigma = 0.0123456789;
  r.scanner_scale = Eigen::Vector2d(1.0 + 1e-9, 1.0 / 3.0);
  r.scanner_scale_sigma = Eigen::Vector2d(2e-5, 3e-5);
  r.models = {{"rigid", 0.21, 0.5, false}, {"rigid+radius", 0.19, 0.45, true}};
  r.loo_folds_from_full = true;  // --fast-loo
  TempDir dir;
  writeResult(r, dir / "result.yaml");
  const CalibrationResult back = readResult(dir / "result.yaml");
  expectSame(r, back);
  EXPECT_TRUE(back.loo_folds_from_full);
  EXPECT_THAT(resultToYaml(r), HasSubstr(", folds: from-full}\n"));
  EXPECT_EQ(back.model, "rigid+radius");
  ASSERT_TRUE(back.sphere_radius_effective && back.sphere_radius_effective_sigma);
  EXPECT_EQ(*back.sphere_radius_effective, *r.sphere_radius_effective);
  EXPECT_EQ(*back.sphere_radius_effective_sigma, *r.sphere_radius_effective_sigma);
  ASSERT_TRUE(back.scanner_scale && back.scanner_scale_sigma);
  EXPECT_EQ(*back.scanner_scale, *r.scanner_scale);
  EXPECT_EQ(*back.scanner_scale_sigma, *r.scanner_scale_sigma);
  ASSERT_EQ(back.models.size(), 2u);
  EXPECT_TRUE(back.models[1].chosen);
  EXPECT_EQ(back.models[1].name, "rigid+radius");
  EXPECT_EQ(resultToYaml(back), resultToYaml(r));
  // Bad values name the key.
  std::string text = resultToYaml(r);
  const std::string bad = dir.path().string() + "/bad.yaml";
  std::ofstream(bad) << text.replace(text.find("scanner_scale: ["), 16, "scanner_scale: [1, ");
  try {
    readResult(bad);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("scanner_scale"), std::string::npos) << e.what();
  }
  // The folds are cold (the default's: no key, or said) or from the full solutions.
  std::string cold = resultToYaml(r);
  cold.replace(cold.find("folds: from-full"), 16, "folds: cold");
  std::ofstream(bad) << cold;
  EXPECT_FALSE(readResult(bad).loo_folds_from_full);
  r.loo_folds_from_full = false;
  EXPECT_EQ(resultToYaml(r).find("folds:"), std::string::npos);
  std::string warm = resultToYaml(back);
  std::ofstream(bad) << warm.replace(warm.find("folds: from-full"), 16, "folds: warm");
  try {
    readResult(bad);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("leave_one_out.folds: 'warm' is not cold or from-full")) << e.what();
  }
}

TEST(ResultYaml, MinimalRoundTrip) {
  CalibrationResult r;  // defaults: no verify, no extras, no samples
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  A.translation().x() = 5;
  r.transform = ScannerTransform::affine(A);
  TempDir dir;
  writeResult(r, dir / "r.yaml");
  expectSame(r, readResult(dir / "r.yaml"));
}

TEST(ResultYaml, SpecKeysAndLayout) {
  std::mt19937 rng(4);
  CalibrationResult r = fullResult(rng);
  r.setup = Setup::EyeToHand;
  const std::string text = resultToYaml(r);
  const YAML::Node y = YAML::Load(text);
  // Spec keys first, in the spec's order.
  std::vector<std::string> keys;
  for (const auto& kv : y) keys.push_back(kv.first.Scalar());
  const std::vector<std::string> spec = {"spherecal_calibration", "setup", "units", "transform",
                                         "sphere_center", "residuals", "samples"};
  ASSERT_GE(keys.size(), spec.size());
  EXPECT_EQ(std::vector<std::string>(keys.begin(), keys.begin() + 7), spec);
  EXPECT_EQ(y["spherecal_calibration"].as<int>(), 1);
  EXPECT_EQ(y["transform"]["parent"].as<std::string>(), "base");
  EXPECT_EQ(y["transform"]["child"].as<std::string>(), "scanner");
  EXPECT_EQ(y["transform"]["matrix"].size(), 4u);
  EXPECT_EQ(y["transform"]["matrix"][3][3].as<double>(), 1.0);
  // translation and quaternion agree with the matrix
  for (int i = 0; i < 3; ++i) EXPECT_EQ(y["transform"]["translation"][i].as<double>(), r.transform.matrix()(i, 3));
  const YAML::Node qn = y["transform"]["quaternion"];
  const Eigen::Quaterniond q(qn[0].as<double>(), qn[1].as<double>(), qn[2].as<double>(), qn[3].as<double>());
  EXPECT_LT((q.toRotationMatrix() - r.transform.matrix().topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), kResultTol);
  EXPECT_GE(q.w(), 0.0);
  // flow style for lists and per-sample maps, as in the spec
  EXPECT_THAT(text, HasSubstr("  matrix: [["));
  EXPECT_THAT(text, HasSubstr("sphere_center: ["));
  EXPECT_THAT(text, HasSubstr("  calibrate: {count: 20, rms: "));
  EXPECT_THAT(text, HasSubstr("\n  - {scan: scans/000.pcd, role: calibrate, used: true, section_radius: "));
  EXPECT_THAT(text, HasSubstr("section_radius: .nan"));
  EXPECT_THAT(text, HasSubstr("max: .inf}"));
  EXPECT_EQ(y["samples"][1]["section_radius"].as<std::string>(), ".nan");
  // no verify line when there are no verify samples
  r.verify.reset();
  EXPECT_THAT(resultToYaml(r), ::testing::Not(HasSubstr("verify: {")));
  // eye-in-hand: parent flange
  r.setup = Setup::EyeInHand;
  EXPECT_EQ(YAML::Load(resultToYaml(r))["transform"]["parent"].as<std::string>(), "flange");
}

// formats.md's example, filled in by hand; unknown keys must be ignored.
const char* kSpecExample = R"(spherecal_calibration: 1
setup: eye-to-hand
units: mm
transform:
  parent: base
  child: scanner
  matrix: [[0, -1, 0, 100.5], [1, 0, 0, -20], [0, 0, 1, 300], [0, 0, 0, 1]]
  translation: [100.5, -20, 300]
  quaternion: [0.7071067811865476, 0, 0, 0.7071067811865476]
sphere_center: [0.0, 0.0, 150.0]
residuals:
  calibrate: {count: 20, rms: 0.05, mean: 0.04, max: 0.11}
  verify: {count: 10, rms: 0.06, mean: 0.05, max: 0.12}
samples:
  - {scan: scans/000.pcd, role: calibrate, used: true, section_radius: 14.2,
     center_scanner: [1.5, 5.3, 200.25], residual: 0.03, weight: 1.0}
  - {scan: scans/001.pcd, role: verify, used: false, section_radius: 12.0,
     center_scanner: [0, -8.9, 190], residual: 0.07, weight: 0, some_other_tool_key: 3}
future_key: {anything: [1, 2]}
)";

TEST(ResultYaml, ReadsHandWrittenSpecExample) {
  TempDir dir;
  const CalibrationResult r = readResult(dir.write("spec.yaml", kSpecExample));
  EXPECT_EQ(r.setup, Setup::EyeToHand);
  Eigen::Matrix4d m;
  m << 0, -1, 0, 100.5, 1, 0, 0, -20, 0, 0, 1, 300, 0, 0, 0, 1;
  EXPECT_EQ(r.transform.matrix(), m);
  EXPECT_FALSE(r.transform.isRigid()) << "no method: no claim of rigidity";
  EXPECT_EQ(r.sphere_center, Eigen::Vector3d(0, 0, 150));
  EXPECT_EQ(r.calibrate.count, 20u);
  EXPECT_EQ(r.calibrate.rms, 0.05);
  EXPECT_EQ(r.calibrate.max, 0.11);
  ASSERT_TRUE(r.verify.has_value());
  EXPECT_EQ(r.verify->count, 10u);
  ASSERT_EQ(r.samples.size(), 2u);
  EXPECT_EQ(r.samples[0].scan, "scans/000.pcd");
  EXPECT_TRUE(r.samples[0].used);
  EXPECT_EQ(r.samples[0].section_radius, 14.2);
  EXPECT_EQ(r.samples[0].center_scanner, Eigen::Vector3d(1.5, 5.3, 200.25));
  EXPECT_EQ(r.samples[0].side, Side::Plus);  // from the sign of center_scanner.y
  EXPECT_EQ(r.samples[1].side, Side::Minus);
  EXPECT_EQ(r.samples[1].role, Role::Verify);
  EXPECT_FALSE(r.samples[1].used);
  EXPECT_EQ(r.samples[1].weight, 0.0);
  EXPECT_EQ(r.method, "");
  EXPECT_FALSE(r.loo_mean.has_value());
  EXPECT_FALSE(r.sigma_translation_mm.has_value());
}

/// A result whose lengths are written in `unit` (mm: as in kSpecExample; m: each / 1000),
/// with extras of every kind of length.
std::string resultIn(const std::string& unit) {
  const double k = unit == "m" ? 1e-3 : 1.0;
  auto n = [&](double v) { return formatShortest(v * k); };
  return "spherecal_calibration: 1\nsetup: eye-to-hand\nunits: " + unit +
         "\nmethod: best\ntransform:\n  matrix: [[0, -1, 0, " + n(100.5) + "], [1, 0, 0, " + n(-20) +
         "], [0, 0, 1, " + n(300) + "], [0, 0, 0, 1]]\nsphere_center: [0, " + n(12.5) + ", " + n(150) +
         "]\nresiduals:\n  calibrate: {count: 20, rms: " + n(0.05) + ", mean: " + n(0.04) + ", max: " + n(0.11) +
         "}\n  verify: {count: 10, rms: " + n(0.06) + ", mean: " + n(0.05) + ", max: " + n(0.12) +
         "}\nsamples:\n  - {scan: scans/000.pcd, role: calibrate, used: true, section_radius: " + n(14.2) +
         ", center_scanner: [" + n(1.5) + ", " + n(5.3) + ", " + n(200.25) + "], residual: " + n(0.03) +
         ", weight: 0.9, residual_vector: [" + n(0.01) + ", " + n(0.02) + ", " + n(-0.02) + "], threshold: " + n(0.3) +
         ", r_over_R: 0.95, in_band: true}\nleave_one_out: {mean: " + n(0.07) + ", max: " + n(0.2) +
         "}\nuncertainty:\n  translation_mm: [0.01, 0.02, 0.03]\n  rotation_deg: [0.1, 0.2, 0.3]\n"
         "  sphere_center_mm: [0.04, 0.05, 0.06]\nsphere_radius: " + n(15) +
         "\nmodels:\n  - {name: rigid, loo_mean: " + n(0.07) + ", loo_max: " + n(0.2) +
         ", chosen: true}\n  - {name: rigid+radius, loo_mean: " + n(0.08) + ", loo_max: " + n(0.25) +
         ", chosen: false, sphere_radius_effective: " + n(14.98) + "}\nmodel: rigid\nrobot_noise: {sigma: " +
         n(0.022) + ", estimated: true, prior: " + n(0.05) + ", samples: 20, dof: 51}\nplausibility: {chi2: 40.5, dof: 51, "
         "limit: 84.0, bound: " + n(1) + ", passed: true}\n";
}

TEST(ResultYaml, AResultInMetresIsReadInMillimetres) {
  TempDir dir;
  const CalibrationResult mm = readResult(dir.write("mm.yaml", resultIn("mm")));
  const CalibrationResult m = readResult(dir.write("m.yaml", resultIn("m")));
  EXPECT_EQ(m.units, "mm");
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); };
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(near(m.transform.matrix()(i, j), mm.transform.matrix()(i, j))) << i << j;
  EXPECT_TRUE(m.transform.isRigid());
  EXPECT_TRUE(m.sphere_center.isApprox(mm.sphere_center, 1e-14));
  for (auto [a, b] : {std::pair{m.calibrate, mm.calibrate}, std::pair{*m.verify, *mm.verify}}) {
    EXPECT_EQ(a.count, b.count);
    EXPECT_TRUE(near(a.rms, b.rms) && near(a.mean, b.mean) && near(a.max, b.max));
  }
  const SampleResult &a = m.samples.at(0), &b = mm.samples.at(0);
  EXPECT_TRUE(near(a.section_radius, b.section_radius));
  EXPECT_TRUE(a.center_scanner.isApprox(b.center_scanner, 1e-14));
  EXPECT_TRUE(near(a.residual, b.residual));
  EXPECT_TRUE(a.residual_vector->isApprox(*b.residual_vector, 1e-14));
  EXPECT_TRUE(near(*a.threshold, *b.threshold));
  EXPECT_EQ(*a.r_over_R, 0.95);
  EXPECT_EQ(a.weight, 0.9);
  EXPECT_TRUE(near(*m.loo_mean, *mm.loo_mean) && near(*m.loo_max, *mm.loo_max));
  EXPECT_TRUE(near(*m.sphere_radius, 15));
  // keys that name their unit are read as they say
  EXPECT_EQ(*m.sigma_translation_mm, *mm.sigma_translation_mm);
  EXPECT_EQ(*m.sigma_sphere_center_mm, *mm.sigma_sphere_center_mm);
  EXPECT_EQ(*m.sigma_rotation_deg, *mm.sigma_rotation_deg);
  ASSERT_EQ(m.models.size(), 2u);
  EXPECT_TRUE(near(m.models[1].loo_mean, mm.models[1].loo_mean) && near(m.models[1].loo_max, mm.models[1].loo_max));
  EXPECT_TRUE(near(*m.models[1].sphere_radius_effective, 14.98));
  EXPECT_TRUE(near(m.robot_noise->sigma_mm, 0.022) && near(m.robot_noise->prior_mm, 0.05));
  EXPECT_EQ(m.robot_noise->samples, 20);
  EXPECT_TRUE(near(m.plausibility->bound_mm, 1));
  EXPECT_EQ(m.plausibility->chi2, 40.5);
}

TEST(ResultYaml, TranslationQuaternionWithoutMatrix) {
  TempDir dir;
  std::string text = kSpecExample;
  const auto b = text.find("  matrix:");
  text.erase(b, text.find('\n', b) - b + 1);
  const CalibrationResult r = readResult(dir.write("tq.yaml", text));
  Eigen::Matrix4d m;
  m << 0, -1, 0, 100.5, 1, 0, 0, -20, 0, 0, 1, 300, 0, 0, 0, 1;
  EXPECT_LT((r.transform.matrix() - m).cwiseAbs().maxCoeff(), kResultTol * 300);
  EXPECT_TRUE(r.transform.isRigid()) << "a quaternion is a rotation";
}

std::string without(std::string text, const std::string& from, const std::string& to = "") {
  const auto pos = text.find(from);
  if (pos == std::string::npos) throw std::logic_error("test bug: " + from);
  return text.replace(pos, from.size(), to);
}

TEST(ResultYaml, ReadErrorsNameTheKey) {
  TempDir dir;
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {without(kSpecExample, "spherecal_calibration: 1\n"), "missing required key 'spherecal_calibration'"},
      {without(kSpecExample, "spherecal_calibration: 1", "spherecal_calibration: 3"), "spherecal_calibration: unsupported version '3'"},
      {without(kSpecExample, "setup: eye-to-hand\n"), "missing required key 'setup'"},
      {without(kSpecExample, "sphere_center: [0.0, 0.0, 150.0]\n"), "missing required key 'sphere_center'"},
      {without(kSpecExample, "sphere_center: [0.0, 0.0, 150.0]", "sphere_center: [0.0, 150.0]"), "sphere_center: expected a list of 3"},
      {without(kSpecExample, "  calibrate: {count: 20, rms: 0.05, mean: 0.04, max: 0.11}\n"), "missing required key 'residuals.calibrate'"},
      {without(kSpecExample, "rms: 0.05", "rms: abc"), "residuals.calibrate.rms: 'abc' is not a number"},
      {without(kSpecExample, "count: 20", "count: -2"), "residuals.calibrate.count"},
      {without(kSpecExample, "  parent: base", "  parent: flange"), "transform.parent"},
      {without(without(kSpecExample, "  matrix: [[0, -1, 0, 100.5], [1, 0, 0, -20], [0, 0, 1, 300], [0, 0, 0, 1]]\n"),
               "  translation: [100.5, -20, 300]\n"), "missing required key 'transform.matrix'"},
      {without(kSpecExample, "[0, 0, 0, 1]]", "[0, 0, 1]]"), "transform.matrix[3]"},
      // With the contract's keys alone (no method: read as affine) the last row is checked too.
      {without(kSpecExample, "[0, 0, 0, 1]]", "[0, 0, 0, 2]]"), "transform.matrix[3]: [0, 0, 0, 2], expected [0, 0, 0, 1]"},
      {without(kSpecExample, "residual: 0.07", "residual: x"), "samples[1].residual: 'x' is not a number"},
      {without(kSpecExample, "{scan: scans/001.pcd, ", "{"), "missing required key 'samples[1].scan'"},
      {without(kSpecExample, "used: true", "used: maybe"), "samples[0].used"},
      {without(kSpecExample, "role: verify", "role: check"), "samples[1].role"},
      {without(kSpecExample, "samples:\n", "samples: 3\n  x:\n"), "YAML syntax error"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE("case " + std::to_string(i) + ": " + cases[i].expected);
    const fs::path p = dir.write("bad" + std::to_string(i) + ".yaml", cases[i].text);
    try {
      readResult(p);
      ADD_FAILURE() << "no throw";
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.string()));
      EXPECT_THAT(e.what(), HasSubstr(cases[i].expected));
    }
  }
  EXPECT_THROW(readResult(dir / "missing.yaml"), IoError);
}

TEST(ResultYaml, TransformKindFollowsMethodAndModel) {
  TempDir dir;
  struct Case {
    std::string extras;
    bool rigid;
  };
  const std::vector<Case> cases = {
      {"method: best\n", true},           {"method: best\nmodel: rigid\n", true},
      {"method: best\nmodel: rigid+radius\n", true}, {"method: best\nmodel: rigid+scale\n", false},
      {"method: best\nmodel: affine\n", false}, {"method: paper\n", false},
      {"method: paper-baseline\n", false}, {"method: other-tool\n", false},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].extras);
    const CalibrationResult r = readResult(dir.write("k" + std::to_string(i) + ".yaml", kSpecExample + cases[i].extras));
    EXPECT_EQ(r.transform.isRigid(), cases[i].rigid);
    Eigen::Matrix4d m;
    m << 0, -1, 0, 100.5, 1, 0, 0, -20, 0, 0, 1, 300, 0, 0, 0, 1;
    EXPECT_EQ(r.transform.matrix(), m) << "either kind keeps the numbers";
  }
}

TEST(ResultYaml, RigidClaimWithoutRotationIsRefused) {
  TempDir dir;
  // method best (model rigid) with a 3x3 block scaled by 1.01: not what a rigid solve writes.
  const std::string text =
      without(kSpecExample, "[1, 0, 0, -20]", "[1.01, 0, 0, -20]") + "method: best\nmodel: rigid\n";
  const fs::path p = dir.write("scaled.yaml", text);
  try {
    readResult(p);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string() + ": transform.matrix (method 'best', model 'rigid')"));
    EXPECT_THAT(e.what(), HasSubstr("expected a rigid motion"));
  }
  // The same numbers as model rigid+scale are an affine calibration, read as they are.
  const std::string scaled = without(kSpecExample, "[1, 0, 0, -20]", "[1.01, 0, 0, -20]") + "method: best\nmodel: rigid+scale\n";
  const CalibrationResult r = readResult(dir.write("scale.yaml", scaled));
  EXPECT_FALSE(r.transform.isRigid());
  EXPECT_EQ(r.transform.matrix()(1, 0), 1.01);
}

TEST(ResultYaml, WriteIsAtomicAndFailsCleanly) {
  TempDir dir;
  CalibrationResult r;
  EXPECT_THROW(writeResult(r, dir / "no/such/dir/r.yaml"), IoError);
  writeResult(r, dir / "r.yaml");
  r.method = "paper";
  writeResult(r, dir / "r.yaml");  // replaces
  EXPECT_EQ(readResult(dir / "r.yaml").method, "paper");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "")) (void)e, ++files;
  EXPECT_EQ(files, 1u);
  // a FIFO, a folder or a device is not replaced by a file (as root, -o /dev/null was)
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_directory(dir / "folder");
  for (const auto& [target, kind] : {std::pair{dir / "fifo", "a FIFO"}, std::pair{dir / "folder", "a folder"},
                                     std::pair{fs::path("/dev/null"), "a device"}}) {
    try {
      writeResult(r, target);
      ADD_FAILURE() << target << ": no throw";
    } catch (const IoError& e) {
      EXPECT_THAT(e.what(), HasSubstr(target.string() + ": not a regular file (" + kind + ")"));
    }
  }
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  fs::create_symlink(dir / "r.yaml", dir / "link.yaml");
  r.method = "best";
  writeResult(r, dir / "link.yaml");  // a link to a regular file: written as before (the rename replaces the link)
  EXPECT_EQ(readResult(dir / "link.yaml").method, "best");
  EXPECT_FALSE(fs::is_symlink(dir / "link.yaml"));
  EXPECT_EQ(readResult(dir / "r.yaml").method, "paper");  // its target untouched
  r.method = "paper";
  // Names of 229-255 bytes are legal and written (their temporary was too long for a name);
  // two of them alike in their first 211 bytes keep temporaries of their own.
  const std::string a = std::string(240, 'a') + "1.result.yaml", b = std::string(240, 'a') + "2.result.yaml";
  ASSERT_EQ(a.size(), 253u);
  writeResult(r, dir / a);
  EXPECT_EQ(readResult(dir / a).method, "paper");
  EXPECT_LE(temporaryPrefix(dir / a).size() + 21, 255u);
  EXPECT_NE(temporaryPrefix(dir / a), temporaryPrefix(dir / b));
  EXPECT_EQ(temporaryPrefix(dir / "r.yaml"), ".r.yaml.tmp.");
}

TEST(RigidPart, NearestRotation) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  for (int k = 0; k < 50; ++k) {
    SCOPED_TRACE(k);
    const Eigen::Matrix3d r = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
    // A = R (I + S) with S symmetric and small: its polar factor, the nearest rotation, is R.
    Eigen::Matrix3d s;
    s << n(rng), n(rng), n(rng), 0, n(rng), n(rng), 0, 0, n(rng);
    s = 0.01 * (s + s.transpose()).eval();
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = r * (Eigen::Matrix3d::Identity() + s);
    m.topRightCorner<3, 1>() << n(rng), n(rng), n(rng);
    const Eigen::Isometry3d t = rigidPart(m);
    EXPECT_LT((t.linear() - r).cwiseAbs().maxCoeff(), 100 * kResultTol);
    EXPECT_NEAR(t.linear().determinant(), 1.0, kResultTol);
    EXPECT_EQ(t.translation(), Eigen::Vector3d(m.topRightCorner<3, 1>()));
  }
  // A reflection is mapped to a proper rotation.
  Eigen::Matrix4d refl = Eigen::Matrix4d::Identity();
  refl(2, 2) = -1;
  EXPECT_NEAR(rigidPart(refl).linear().determinant(), 1.0, kResultTol);
}

}  // namespace
}  // namespace spherecal
