// SPDX-License-Identifier: BSD-3-Clause
// End-to-end CLI tests of `spherecal calibrate` / `verify` and the global options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"

namespace {

using spherecal::test::CliRun;
using spherecal::test::lineCount;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

const std::string kSample = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand";

using spherecal::test::q;

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

/// Rewrites poses.csv of `dir`: keep only the first `keep` data rows (all if < 0) and, if
/// `same_rotation`, give every row the rotation of the first.
void rewritePoses(const std::filesystem::path& dir, int keep, bool same_rotation) {
  std::ifstream in(dir / "poses.csv");
  std::string line, header;
  std::vector<std::string> rows;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      header = line;
      continue;
    }
    rows.push_back(line);
  }
  in.close();
  const std::vector<std::string> cols = splitCsv(header);
  std::vector<std::string> first = splitCsv(rows.at(0));
  std::ofstream out(dir / "poses.csv");
  out << header << '\n';
  for (std::size_t r = 0; r < rows.size() && (keep < 0 || static_cast<int>(r) < keep); ++r) {
    std::vector<std::string> cells = splitCsv(rows[r]);
    if (same_rotation)
      for (std::size_t c = 0; c < cols.size(); ++c)
        if (cols[c] != "scan" && cols[c] != "x" && cols[c] != "y" && cols[c] != "z" &&
            cols[c] != "role" && cols[c] != "side")
          cells[c] = first[c];
    for (std::size_t c = 0; c < cells.size(); ++c) out << (c ? "," : "") << cells[c];
    out << '\n';
  }
}

TEST(CliGlobal, HelpAndVersion) {
  const CliRun help = runCli("--help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* cmd : {"calibrate", "fit", "verify", "apply", "simulate", "batch"}) {
    SCOPED_TRACE(cmd);
    EXPECT_NE(help.out.find(cmd), std::string::npos);
    const CliRun sub = runCli(std::string(cmd) + " --help");
    EXPECT_EQ(sub.exit_code, 0) << sub.err;
    EXPECT_NE(sub.out.find("Usage"), std::string::npos);
    EXPECT_TRUE(sub.err.empty()) << sub.err;
  }
  const CliRun version = runCli("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find(spherecal::version()), std::string::npos);
}

TEST(CliGlobal, UnknownOptionIsAnError) {
  for (const char* args : {"--bogus", "calibrate --bogus x.yaml", "calibrate", "frobnicate"}) {
    SCOPED_TRACE(args);
    const CliRun run = runCli(args);
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_EQ(lineCount(run.err), 1) << run.err;
    EXPECT_TRUE(run.out.empty());
  }
  // A misspelt option before its value read "arguments were not expected: paper --methd"
  // (the value first, the option not called one; a review): the option is named, with the
  // nearest real one.
  for (const auto& [args, expected] : std::vector<std::pair<std::string, std::string>>{
           {"calibrate x.yaml -o r.yaml --methd paper", "usage error: unknown option '--methd' (did you mean --method?)"},
           {"calibrate x.yaml -o r.yaml --methd=paper", "usage error: unknown option '--methd' (did you mean --method?)"},
           {"batch root -o out --fast-lo", "usage error: unknown option '--fast-lo' (did you mean --fast-loo?)"},
           {"calibrate x.yaml -o r.yaml --bogus", "usage error: unknown option '--bogus' (see --help)"},
           {"calibrate x.yaml -o r.yaml stray", "usage error: the following argument was not expected: 'stray' (see --help)"},
           // valid words before the stray one are not called unknown (a review): a flag
           // cluster, an option's value that starts with '-', a positional after --
           {"calibrate x.yaml -o r.yaml -qv stray", "not expected: 'stray' (see --help)"},
           {"calibrate x.yaml -o r.yaml --gate -inf stray", "not expected: 'stray' (see --help)"},
           {"calibrate -o r.yaml -q -- -m.yaml stray", "not expected: 'stray' (see --help)"},
           // ... also after a flag: a flag takes no value (a second review: -q swallowed the
           // next word, so each of these named a valid one again)
           {"calibrate x.yaml -q --gate -inf stray", "not expected: 'stray' (see --help)"},
           {"calibrate x.yaml -q -o -x.yaml stray", "not expected: 'stray' (see --help)"},
           {"calibrate x.yaml -q --methd paper", "unknown option '--methd' (did you mean --method?)"},
           {"batch root -o out --force --fast-lo", "unknown option '--fast-lo' (did you mean --fast-loo?)"},
           {"calibrate x.yaml -o r.yaml -inf", "not expected: '-inf'"},
           {"calibrate x.yaml -o r.yaml --=foo", "not expected: '--=foo'"},
           // the `--` separator is not listed among the extras (CLI11 named it: "stray --")
           {"calibrate -o r.yaml -- -m.yaml stray", "usage error: the following argument was not expected: 'stray' (see --help)"},
           // several words after `--` are the parent app's extras: CLI11's message (last first,
           // no quotes) had been kept for them
           {"calibrate x.yaml -o r.yaml -- -m stray more",
            "usage error: the following arguments were not expected: '-m' 'stray' 'more' (see --help)"}}) {
    const CliRun run = runCli(args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_EQ(lineCount(run.err), 1) << run.err;
    EXPECT_NE(run.err.find(expected), std::string::npos) << args << ": " << run.err;
  }
  // A control character in a stray word is escaped, as in every other message.
  const CliRun escaped = runCli("calibrate x.yaml -o r.yaml \"$(printf 'st\\vray')\"");
  EXPECT_NE(escaped.err.find("'st\\x0bray'"), std::string::npos) << escaped.err;
}

TEST(CliCalibrate, BundledSampleAgreesWithTruthWithinReportedUncertainty) {
  TempDir tmp;
  const auto result_path = tmp / "sample.result.yaml";
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(result_path) +
                            " --truth " + q(kSample + "/truth.yaml") + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("versus truth"), std::string::npos);
  const spherecal::CalibrationResult result = spherecal::readResult(result_path);
  const spherecal::SimTruth truth = spherecal::readTruth(kSample + "/truth.yaml");
  EXPECT_EQ(result.method, "best");
  ASSERT_TRUE(result.sigma_translation_mm.has_value());
  ASSERT_TRUE(result.sigma_rotation_deg.has_value());
  const Eigen::Isometry3d est = result.transform.rigidPart();
  const Eigen::Vector3d dt = est.translation() - truth.T_true.translation();
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE(k);
    // 5 sigma of the solver's own uncertainty (STYLE.md section 7).
    EXPECT_LE(std::abs(dt[k]), 5.0 * (*result.sigma_translation_mm)[k]);
  }
  const double angle_deg =
      Eigen::AngleAxisd(est.linear() * truth.T_true.linear().transpose()).angle() * 180 / M_PI;
  EXPECT_LE(angle_deg, 5.0 * result.sigma_rotation_deg->norm());
  ASSERT_TRUE(result.verify.has_value());
  EXPECT_EQ(result.verify->count, 10u);
  EXPECT_EQ(result.samples.size(), truth.samples.size());
}

// The sample's scans renamed 1_line.pcd .. 30_line.pcd and listed in a shell glob's
// lexical order (1, 10, 11, ..., 2, 20, ...) against poses in acquisition order: the
// calibration is refused as implausible (exit 5, one stderr line naming the pairing). The
// refused result goes to r.failed.yaml, marked failed, for the report; r.yaml is not written, and
// a good r.yaml of an earlier run stays as it was.
TEST(CliCalibrate, WronglyPairedScansAreRefusedAsImplausibleWithExit5) {
  TempDir tmp;
  std::filesystem::create_directories(tmp / "scans");
  std::ifstream in(kSample + "/poses.csv");
  std::string header, line;
  std::getline(in, header);
  std::vector<std::string> rows, names;
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(line);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string scan = splitCsv(rows[i]).at(0);
    names.push_back("scans/" + std::to_string(i + 1) + "_line.pcd");
    std::filesystem::copy_file(kSample + "/" + scan, tmp / names.back());
  }
  std::vector<std::string> lexical = names;
  std::sort(lexical.begin(), lexical.end());
  {
    std::ofstream out(tmp / "poses.csv");
    out << header << '\n';
    for (std::size_t i = 0; i < rows.size(); ++i) out << lexical[i] << rows[i].substr(rows[i].find(',')) << '\n';
  }
  std::ifstream manifest(kSample + "/dataset.yaml");
  std::ofstream(tmp / "dataset.yaml") << manifest.rdbuf();
  std::ofstream(tmp / "r.yaml") << "an earlier run's result\n";
  const CliRun run = runCli("calibrate " + q(tmp / "dataset.yaml") + " -o " + q(tmp / "r.yaml") + " -q");
  EXPECT_EQ(run.exit_code, 5) << run.err;
  EXPECT_EQ(lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("implausible calibration"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("pairing order"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("not written; the refused result, marked failed, is in"), std::string::npos) << run.err;
  EXPECT_EQ(readText(tmp / "r.yaml"), "an earlier run's result\n");
  const spherecal::CalibrationResult r = spherecal::readResult(tmp / "r.failed.yaml");
  EXPECT_EQ(r.status, "failed");
  EXPECT_NE(r.failure.find("pairing order"), std::string::npos);
  ASSERT_TRUE(r.plausibility);
  EXPECT_FALSE(r.plausibility->passed);
  EXPECT_GT(r.plausibility->chi2, r.plausibility->limit);
  // The refused result is for the report: apply and verify took it with exit 0 (a review
  // mapped 30 profiles with it); they refuse it, naming the file and its status.
  for (const std::string& cmd : {"apply " + q(tmp / "r.failed.yaml") + " " + q(kSample + "/dataset.yaml") + " -o " +
                                     q(tmp / "mapped.pcd"),
                                 "verify " + q(tmp / "r.failed.yaml") + " " + q(kSample + "/dataset.yaml") + " -o " +
                                     q(tmp / "v.yaml")}) {
    const CliRun use = runCli(cmd);
    EXPECT_EQ(use.exit_code, 2) << cmd << ": " << use.out;
    EXPECT_EQ(lineCount(use.err), 1) << use.err;
    EXPECT_NE(use.err.find("r.failed.yaml: status: 'failed' ('implausible calibration"), std::string::npos) << use.err;
    EXPECT_NE(use.err.find("written for the report only: not a usable calibration"), std::string::npos) << use.err;
  }
  EXPECT_FALSE(std::filesystem::exists(tmp / "mapped.pcd"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "v.yaml"));
  const CliRun shown = runCli("report " + q(tmp / "r.failed.yaml") + " -o " + q(tmp / "failed.html"));
  EXPECT_EQ(shown.exit_code, 0) << shown.err;
  // --max-robot-sigma widens the bound: the same residuals are then accepted (exit 0).
  const CliRun loose = runCli("calibrate " + q(tmp / "dataset.yaml") + " -o " + q(tmp / "l.yaml") +
                              " -q --max-robot-sigma 50");
  EXPECT_EQ(loose.exit_code, 0) << loose.err;
  EXPECT_EQ(spherecal::readResult(tmp / "l.yaml").status, "ok");
  // A success at r.yaml removes the refused result an earlier run left beside it.
  const CliRun fixed = runCli("calibrate " + q(tmp / "dataset.yaml") + " -o " + q(tmp / "r.yaml") +
                              " -q --max-robot-sigma 50");
  EXPECT_EQ(fixed.exit_code, 0) << fixed.err;
  EXPECT_EQ(spherecal::readResult(tmp / "r.yaml").status, "ok");
  EXPECT_FALSE(std::filesystem::exists(tmp / "r.failed.yaml"));
}

TEST(CliCalibrate, ModelOptionFixesTheModelAndEveryModelIsScored) {
  TempDir tmp;
  const auto result_path = tmp / "scale.yaml";
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(result_path) +
                            " --model rigid+scale --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const spherecal::CalibrationResult result = spherecal::readResult(result_path);
  EXPECT_EQ(result.model, "rigid+scale");
  EXPECT_TRUE(result.scanner_scale.has_value());
  ASSERT_EQ(result.models.size(), 4u);
  for (const spherecal::ModelScore& m : result.models) EXPECT_EQ(m.chosen, m.name == "rigid+scale") << m.name;
  // The default chooses by leave-one-out; the bundled sample is rigid (no radius offset or
  // scale in the simulator's cell).
  const CliRun def = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "default.yaml") + " --quiet");
  ASSERT_EQ(def.exit_code, 0) << def.err;
  EXPECT_EQ(spherecal::readResult(tmp / "default.yaml").model, "rigid");
}

// The summary's model list says what the richer models saw even when rigid is chosen: a
// radius or scale far from nominal is the user's hint to check the sphere or the scanner.
TEST(CliCalibrate, SummaryListsEachModelsRadiusAndScale) {
  TempDir tmp;
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "r.yaml"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const spherecal::CalibrationResult result = spherecal::readResult(tmp / "r.yaml");
  ASSERT_EQ(result.models.size(), 4u);
  for (const spherecal::ModelScore& m : result.models) {
    SCOPED_TRACE(m.name);
    const std::size_t at = run.out.find("  " + m.name + " ");
    ASSERT_NE(at, std::string::npos) << run.out;
    const std::string line = run.out.substr(at, run.out.find('\n', at) - at);
    char expect[64];
    if (m.sphere_radius_effective) {
      std::snprintf(expect, sizeof expect, "R_eff %.3f mm", *m.sphere_radius_effective);
      EXPECT_NE(line.find(expect), std::string::npos) << line;
    } else {
      EXPECT_EQ(line.find("R_eff"), std::string::npos) << line;
    }
    if (m.scanner_scale) {
      std::snprintf(expect, sizeof expect, "s_x %.5f s_z %.5f", (*m.scanner_scale)(0), (*m.scanner_scale)(1));
      EXPECT_NE(line.find(expect), std::string::npos) << line;
    }
  }
  EXPECT_TRUE(result.models[1].sphere_radius_effective.has_value());  // rigid+radius
  EXPECT_TRUE(result.models[2].scanner_scale.has_value());            // rigid+scale
}

TEST(CliCalibrate, NoLooWritesNoModelTable) {
  // Without the leave-one-out no model is scored: the result has no `models` table (it read
  // loo_mean 0 before, a figure nobody measured) and the summary no leave-one-out line.
  TempDir tmp;
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "r.yaml") + " --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const spherecal::CalibrationResult result = spherecal::readResult(tmp / "r.yaml");
  EXPECT_TRUE(result.models.empty());
  EXPECT_EQ(result.model, "rigid");
  EXPECT_FALSE(result.loo_mean.has_value());
  EXPECT_EQ(run.out.find("leave-one-out"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("model rigid\n"), std::string::npos) << run.out;
}

TEST(CliCalibrate, FastLooAgreesWithTheDefaultFoldsOnTheSample) {
  // --fast-loo solves each model's folds from the full solutions, the default every fold from
  // scratch: on the bundled sample the same choice, and every model's leave-one-out within
  // 1 % (the bound; measured there within 1e-8).
  TempDir tmp;
  const CliRun cold = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "cold.yaml") + " --quiet");
  const CliRun fast =
      runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "fast.yaml") + " --quiet --fast-loo");
  ASSERT_EQ(cold.exit_code, 0) << cold.err;
  ASSERT_EQ(fast.exit_code, 0) << fast.err;
  const spherecal::CalibrationResult a = spherecal::readResult(tmp / "cold.yaml"), b = spherecal::readResult(tmp / "fast.yaml");
  EXPECT_EQ(a.model, b.model);
  ASSERT_EQ(a.models.size(), 4u);
  ASSERT_EQ(b.models.size(), a.models.size());
  for (std::size_t m = 0; m < a.models.size(); ++m) {
    SCOPED_TRACE(a.models[m].name);
    EXPECT_EQ(a.models[m].name, b.models[m].name);
    EXPECT_EQ(a.models[m].chosen, b.models[m].chosen);
    EXPECT_NEAR(b.models[m].loo_mean, a.models[m].loo_mean, 0.01 * a.models[m].loo_mean);
    EXPECT_NEAR(b.models[m].loo_max, a.models[m].loo_max, 0.01 * a.models[m].loo_max);
  }
  ASSERT_TRUE(a.loo_mean && b.loo_mean);
  EXPECT_NEAR(*b.loo_mean, *a.loo_mean, 0.01 * *a.loo_mean);
  // The transform is the full solve's either way: bit for bit.
  EXPECT_EQ(a.transform.matrix(), b.transform.matrix());
  // Which folds made the figure is said, in the result and on stdout; the default says nothing new.
  EXPECT_FALSE(a.loo_folds_from_full);
  EXPECT_TRUE(b.loo_folds_from_full);
  const CliRun shown = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "shown.yaml") + " --fast-loo");
  EXPECT_NE(shown.out.find("max 0.1938 mm (folds from the full solutions: --fast-loo)\n"), std::string::npos) << shown.out;
  const CliRun plain = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "plain.yaml"));
  EXPECT_EQ(plain.out.find("folds"), std::string::npos) << plain.out;
  // --fast-loo with --no-loo, or with a paper method (whose folds are cold): refused, nothing written.
  const CliRun both = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "both.yaml") +
                             " --fast-loo --no-loo --quiet");
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("excludes"), std::string::npos) << both.err;
  const CliRun paper = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "paper.yaml") +
                              " --fast-loo --method paper --quiet");
  EXPECT_EQ(paper.exit_code, 2);
  EXPECT_NE(paper.err.find("--fast-loo (the models' folds from the full solutions) needs method best"),
            std::string::npos)
      << paper.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "both.yaml"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "paper.yaml"));
}

TEST(CliCalibrate, BadModelNameIsOneLineNamingIt) {
  TempDir tmp;
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "r.yaml") +
                            " --model rigid+shear --quiet");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("--model"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("rigid+shear"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "r.yaml"));
  const CliRun paper = runCli("calibrate " + q(kSample + "/dataset.yaml") + " --method paper --model rigid --quiet");
  EXPECT_EQ(paper.exit_code, 2);
  EXPECT_NE(paper.err.find("needs method best"), std::string::npos) << paper.err;
  // best's noise and gate options under a paper method were ignored with exit 0 (the result
  // byte-identical to one without them): refused, naming the option.
  for (const char* option : {"--gate 1", "--gate 4.03", "--robot-sigma 0.5", "--estimate-robot-rotation"}) {
    const std::string opt = option;
    const CliRun ignored = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "p.yaml") +
                                  " --method paper-baseline --quiet " + opt);
    EXPECT_EQ(ignored.exit_code, 2) << opt;
    EXPECT_EQ(lineCount(ignored.err), 1) << ignored.err;
    EXPECT_NE(ignored.err.find(opt.substr(0, opt.find(' ')) + ": "), std::string::npos) << ignored.err;
    EXPECT_NE(ignored.err.find(" needs method best (method paper-baseline has no noise model"), std::string::npos)
        << ignored.err;
  }
  EXPECT_FALSE(std::filesystem::exists(tmp / "p.yaml"));
  EXPECT_EQ(runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "p.yaml") +
                   " --method paper --quiet --max-robot-sigma 2")
                .exit_code,
            0);  // the plausibility bound applies to every method
}

TEST(CliCalibrate, EveryMethodRunsAndVerifyReproducesTheVerifyResiduals) {
  TempDir tmp;
  for (const char* method : {"paper-baseline", "paper", "best"}) {
    SCOPED_TRACE(method);
    const auto result_path = tmp / (std::string(method) + ".yaml");
    const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(result_path) +
                              " --method " + method + " --quiet --no-loo");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const spherecal::CalibrationResult result = spherecal::readResult(result_path);
    EXPECT_EQ(result.method, method);
    const CliRun verify = runCli("verify " + q(result_path) + " " + q(kSample + "/dataset.yaml") +
                                 " -o " + q(tmp / "verify.yaml") + " --quiet");
    ASSERT_EQ(verify.exit_code, 0) << verify.err;
    const spherecal::CalibrationResult checked = spherecal::readResult(tmp / "verify.yaml");
    ASSERT_EQ(checked.samples.size(), result.samples.size());
    // Nothing was calibrated on in verify's result: no rms, not a perfect 0.
    EXPECT_EQ(checked.calibrate.count, 0u);
    EXPECT_TRUE(std::isnan(checked.calibrate.rms) && std::isnan(checked.calibrate.max));
    ASSERT_TRUE(checked.verify.has_value());
    EXPECT_EQ(checked.verify->count, result.samples.size());
    for (std::size_t i = 0; i < result.samples.size(); ++i) {
      if (result.samples[i].role != spherecal::Role::Verify) continue;
      SCOPED_TRACE(result.samples[i].scan);
      // Same profiles, same fit, same calibration: the same residual up to YAML round-off.
      EXPECT_NEAR(checked.samples[i].residual, result.samples[i].residual,
                  1e-9 * (1 + result.samples[i].residual));
    }
  }
}

// verify -o on a manifest that gives sphere.center: the result holds that centre, the one its
// residuals were computed with (it wrote the calibration's estimate, marked estimated).
TEST(CliCalibrate, VerifyWritesTheCentreItEvaluatedWith) {
  TempDir tmp;
  ASSERT_EQ(runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "cal.yaml") + " -q --no-loo").exit_code, 0);
  std::string manifest = readText(kSample + "/dataset.yaml");
  manifest.replace(manifest.find("  radius: 15"), 12, "  radius: 15\n  center: [0, 25, 145]");
  std::ofstream(tmp / "given.yaml") << manifest;
  std::filesystem::copy_file(kSample + "/poses.csv", tmp / "poses.csv");
  std::filesystem::create_directory_symlink(kSample + "/scans", tmp / "scans");
  const CliRun run = runCli("verify " + q(tmp / "cal.yaml") + " " + q(tmp / "given.yaml") + " -o " + q(tmp / "v.yaml") + " -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const spherecal::CalibrationResult v = spherecal::readResult(tmp / "v.yaml");
  EXPECT_EQ(v.sphere_center, Eigen::Vector3d(0, 25, 145));
  EXPECT_FALSE(v.sphere_center_estimated);
  // The calibration's own solve figures described its dataset under this one's name (a review:
  // the report showed "plausibility passed, leave-one-out 0.0422" for an evaluation at rms
  // 0.35 mm): left out, and a note says whose calibration it is.
  ASSERT_EQ(runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "full.yaml") + " -q").exit_code, 0);
  ASSERT_EQ(runCli("verify " + q(tmp / "full.yaml") + " " + q(tmp / "given.yaml") + " -o " + q(tmp / "vf.yaml") + " -q")
                .exit_code,
            0);
  const spherecal::CalibrationResult full = spherecal::readResult(tmp / "full.yaml");
  const spherecal::CalibrationResult vf = spherecal::readResult(tmp / "vf.yaml");
  ASSERT_TRUE(full.loo_mean && full.plausibility && !full.models.empty());
  EXPECT_FALSE(vf.loo_mean);
  EXPECT_FALSE(vf.plausibility);
  EXPECT_TRUE(vf.models.empty());
  const std::vector<std::string> note = {"verify: the calibration of " + full.dataset +
                                         " evaluated on this dataset; that calibration's leave-one-out, model table, "
                                         "plausibility test and notes are in its own result"};
  EXPECT_EQ(vf.notes, note);  // the solve's own notes (model choice, section band) left out too
  EXPECT_EQ(vf.transform.matrix(), full.transform.matrix());
  EXPECT_EQ(vf.sigma_translation_mm, full.sigma_translation_mm);
  // Verified again, the result still names the calibration's dataset, once (a review: the
  // evaluation's dataset was named, and the notes stacked).
  ASSERT_EQ(runCli("verify " + q(tmp / "vf.yaml") + " " + q(kSample + "/dataset.yaml") + " -o " + q(tmp / "vv.yaml") +
                   " -q")
                .exit_code,
            0);
  EXPECT_EQ(spherecal::readResult(tmp / "vv.yaml").notes, note);
}

class CliCalibrateDegenerate : public ::testing::Test {
protected:
  void SetUp() override {
    const CliRun sim = runCli("simulate --preset clean --seed 7 -o " + q(tmp_.path() / "ds"));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    std::ofstream(result_) << "old result\n";
  }
  void expectRefused(const std::string& needle) {
    const CliRun run = runCli("calibrate " + q(tmp_.path() / "ds" / "dataset.yaml") + " -o " +
                              q(result_) + " --quiet");
    EXPECT_EQ(run.exit_code, 2) << run.out;
    EXPECT_EQ(lineCount(run.err), 1) << run.err;
    EXPECT_NE(run.err.find("dataset.yaml"), std::string::npos) << run.err;
    EXPECT_NE(run.err.find(needle), std::string::npos) << run.err;
    if (needle.find("scan units") == std::string::npos) {  // named only where the scans' scale says so
      EXPECT_EQ(run.err.find("scan units"), std::string::npos) << run.err;
    }
    // The previous result is untouched: nothing partial, nothing lost.
    EXPECT_EQ(readText(result_), "old result\n");
  }
  /// Rewrites ds/scans/NAME as an ascii PCD of `n` copies of the point line `point`.
  void writeRepeatedScan(const std::string& name, int n, const std::string& point) const {
    std::ostringstream pcd;
    pcd << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH " << n << "\nHEIGHT 1\nPOINTS " << n
        << "\nDATA ascii\n";
    for (int k = 0; k < n; ++k) pcd << point << "\n";
    std::ofstream(tmp_.path() / "ds" / "scans" / name) << pcd.str();
  }
  TempDir tmp_;
  std::filesystem::path result_ = tmp_.path() / "ds.result.yaml";
};

// An output that is one of the command's inputs is refused before anything is written:
// calibrate -o dataset.yaml replaced the manifest with its result, report -o RESULT replaced
// the calibration with HTML (found by the spec-conformance and report reviews).
TEST_F(CliCalibrateDegenerate, AnOutputThatIsAnInputIsRefused) {
  const std::filesystem::path ds = tmp_.path() / "ds";
  const std::string manifest = readText(ds / "dataset.yaml"), poses = readText(ds / "poses.csv");
  for (const std::string& out : {std::string("-o ") + q(ds / "dataset.yaml"), std::string("-o ") + q(ds / "poses.csv"),
                                 std::string("-o ") + q(ds / "." / "scans" / "000.pcd"),
                                 std::string("-o ") + q(result_) + " --report " + q(ds / "dataset.yaml"),
                                 std::string("-o ") + q(result_) + " --report " + q(result_)}) {
    const CliRun run = runCli("calibrate " + q(ds / "dataset.yaml") + " " + out + " --quiet --no-loo");
    EXPECT_EQ(run.exit_code, 2) << out << ": " << run.out;
    EXPECT_EQ(lineCount(run.err), 1) << run.err;
    EXPECT_NE(run.err.find(" of this command: give another path (nothing was written)"), std::string::npos)
        << run.err;
  }
  EXPECT_EQ(readText(ds / "dataset.yaml"), manifest);
  EXPECT_EQ(readText(ds / "poses.csv"), poses);
  EXPECT_EQ(readText(result_), "old result\n");
  // Two outputs that are one file, not there yet; a RESULT that is a folder: refused before
  // the report is written (it was left behind)
  const std::filesystem::path same = tmp_.path() / "same.html";
  CliRun run = runCli("calibrate " + q(ds / "dataset.yaml") + " -o " + q(same) + " --report " + q(same) + " --quiet --no-loo");
  EXPECT_EQ(run.exit_code, 2) << run.out;
  EXPECT_NE(run.err.find("is RESULT"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(same));
  std::filesystem::create_directory(tmp_.path() / "folder.yaml");
  run = runCli("calibrate " + q(ds / "dataset.yaml") + " -o " + q(tmp_.path() / "folder.yaml") + " --report " +
               q(tmp_.path() / "left.html") + " --quiet --no-loo");
  EXPECT_EQ(run.exit_code, 2) << run.out;
  EXPECT_NE(run.err.find("not a regular file (a folder)"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(tmp_.path() / "left.html"));
  ASSERT_EQ(runCli("calibrate " + q(ds / "dataset.yaml") + " -o " + q(result_) + " --quiet --no-loo").exit_code, 0);
  const std::string result = readText(result_);
  for (const std::string& cmd : {"verify " + q(result_) + " " + q(ds / "dataset.yaml") + " -o " + q(result_),
                                 "apply " + q(result_) + " " + q(ds / "dataset.yaml") + " -o " + q(ds / "scans" / "001.pcd"),
                                 "report " + q(result_) + " -o " + q(result_)}) {
    const CliRun run = runCli(cmd);
    EXPECT_EQ(run.exit_code, 2) << cmd << ": " << run.out;
    EXPECT_NE(run.err.find("an input of this command"), std::string::npos) << run.err;
  }
  EXPECT_EQ(readText(result_), result);
}

// Scans in m under `units: mm` (or in mm under `units: m`) failed with their symptom only:
// "the sphere centres are nearly collinear" (sections a thousandth of R, all at the pole) or
// "no circle found" (arcs a thousand times the sphere). The message now names the units.
TEST_F(CliCalibrateDegenerate, ScansAThousandfoldOffTheManifestsUnitsNameTheCause) {
  const std::filesystem::path ds = tmp_.path() / "ds", metres = tmp_.path() / "m";
  const CliRun sim = runCli("simulate --preset clean --seed 7 --units m -o " + q(metres));
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  std::filesystem::rename(ds / "scans", tmp_.path() / "mm_scans");
  std::filesystem::rename(metres / "scans", ds / "scans");
  std::filesystem::rename(tmp_.path() / "mm_scans", metres / "scans");
  expectRefused("likely cause: scan units (the sections' radii are a median 0.00");
  const CliRun in_m = runCli("calibrate " + q(ds / "dataset.yaml") + " --quiet");
  EXPECT_NE(in_m.err.find("are the scans in m? The manifest's units (mm) apply to the poses and the scans alike)"),
            std::string::npos)
      << in_m.err;
  const CliRun run = runCli("calibrate " + q(metres / "dataset.yaml") + " -o " + q(result_) + " --quiet");
  EXPECT_EQ(run.exit_code, 2) << run.out;
  EXPECT_EQ(lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("likely cause: scan units (the scans' points span a median "), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("are the scans in mm? The manifest's units (m) apply"), std::string::npos) << run.err;
}

TEST_F(CliCalibrateDegenerate, TooFewSamples) {
  rewritePoses(tmp_.path() / "ds", 2, false);
  expectRefused("sample");
}

// Rotations all about one axis, the poses of a tool: the solve named the flange's frame where
// check named the TCP's (a review); both name the TCP, in the same words.
TEST_F(CliCalibrateDegenerate, RotationsAboutOneAxisNameThePosesFrameAsCheckDoes) {
  const std::filesystem::path ds = tmp_.path() / "ds";
  std::ifstream in(ds / "poses.csv");
  std::string header, line;
  std::getline(in, header);
  ASSERT_EQ(header, "scan,x,y,z,qw,qx,qy,qz,role,side");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(splitCsv(line));
  in.close();
  const Eigen::Quaterniond q0(std::stod(rows[0][4]), std::stod(rows[0][5]), std::stod(rows[0][6]), std::stod(rows[0][7]));
  std::ofstream out(ds / "poses.csv");
  out << header << '\n';
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const double angle = (-40.0 + 4.0 * static_cast<double>(r)) * M_PI / 180;
    const Eigen::Quaterniond q = q0 * Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
    out << rows[r][0] << ',' << rows[r][1] << ',' << rows[r][2] << ',' << rows[r][3] << ',' << q.w() << ',' << q.x()
        << ',' << q.y() << ',' << q.z() << ',' << rows[r][8] << ',' << rows[r][9] << '\n';
  }
  out.close();
  std::string manifest = readText(ds / "dataset.yaml");
  manifest.replace(manifest.find("  file: poses.csv"), 17, "  file: poses.csv\n  tool: UTOOL 4");
  std::ofstream(ds / "dataset.yaml") << manifest;
  expectRefused("the robot rotations are all about one axis ([");
  const auto clause = [](const std::string& err) {
    const std::size_t at = err.find("the robot rotations are all about one axis");
    return at == std::string::npos ? std::string("(none)") : err.substr(at, err.find('\n', at) - at);
  };
  const CliRun cal = runCli("calibrate " + q(ds / "dataset.yaml") + " --quiet --no-loo");
  const CliRun check = runCli("check " + q(ds / "dataset.yaml") + " --quiet");
  EXPECT_NE(clause(cal.err).find("in the TCP of UTOOL 4 frame;"), std::string::npos) << cal.err;
  EXPECT_EQ(clause(check.err), clause(cal.err)) << check.err << cal.err;
}

TEST_F(CliCalibrateDegenerate, AllRotationsEqualWithUnknownSphereCentre) {
  rewritePoses(tmp_.path() / "ds", -1, true);
  expectRefused("rotation");
  // check says it in the solve's words ('check --help'); they differed in the numbers
  // ("0.00 deg < 1.00 deg" against "2.1e-14 deg < 1 deg", a review).
  const auto clause = [](const std::string& err) {
    const std::size_t at = err.find("the robot rotations are all equal");
    return at == std::string::npos ? std::string("(none)") : err.substr(at, err.find('\n', at) - at);
  };
  const CliRun cal = runCli("calibrate " + q(tmp_.path() / "ds" / "dataset.yaml") + " --quiet --no-loo");
  const CliRun check = runCli("check " + q(tmp_.path() / "ds" / "dataset.yaml") + " --quiet");
  EXPECT_EQ(check.exit_code, 2) << check.out;
  EXPECT_NE(clause(cal.err), "(none)") << cal.err;
  EXPECT_EQ(clause(check.err), clause(cal.err)) << check.err << cal.err;
}

// Every calibrate profile readable but unfittable (a straight line), the verify ones fine:
// the message must quote a calibrate sample's reason, not whatever sample 0 happens to be.
TEST_F(CliCalibrateDegenerate, NoCalibrateProfileFitsQuotesACalibrateSample) {
  std::ifstream in(tmp_.path() / "ds" / "poses.csv");
  std::string line, header;
  std::getline(in, header);
  const std::vector<std::string> cols = splitCsv(header);
  std::size_t scan_col = 0, role_col = 0;
  for (std::size_t c = 0; c < cols.size(); ++c) {
    if (cols[c] == "scan") scan_col = c;
    if (cols[c] == "role") role_col = c;
  }
  ASSERT_EQ(cols.at(role_col), "role");
  std::string first_calibrate;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = splitCsv(line);
    if (cells.size() != cols.size() || cells[role_col] != "calibrate") continue;
    if (first_calibrate.empty()) first_calibrate = cells[scan_col];
    std::ostringstream pcd;
    pcd << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100\nHEIGHT 1\n"
           "POINTS 100\nDATA ascii\n";
    for (int k = 0; k < 100; ++k) pcd << 0.1 * k - 5 << " 0 " << 40 << "\n";
    std::ofstream(tmp_.path() / "ds" / cells[scan_col]) << pcd.str();
  }
  ASSERT_FALSE(first_calibrate.empty());
  expectRefused("none of the");
  const CliRun run = runCli("calibrate " + q(tmp_.path() / "ds" / "dataset.yaml") + " --quiet");
  EXPECT_NE(run.err.find("(first: " + first_calibrate + ": "), std::string::npos) << run.err;
}

// Verify samples that all fail have no rms, mean or max: the result says NaN and the summary
// "none usable", not 0 (which reads as a perfect fit).
TEST_F(CliCalibrateDegenerate, VerifySamplesThatAllFailHaveNoFigures) {
  for (int k = 20; k < 30; ++k) writeRepeatedScan(std::to_string(k).insert(0, "0") + ".pcd", 50, "nan nan nan");
  const CliRun run = runCli("calibrate " + q(tmp_.path() / "ds" / "dataset.yaml") + " -o " + q(result_) + " --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("verify: 0 samples, none usable (no rms, mean or max)"), std::string::npos) << run.out;
  const spherecal::CalibrationResult r = spherecal::readResult(result_);
  ASSERT_TRUE(r.verify.has_value());
  EXPECT_EQ(r.verify->count, 0u);
  EXPECT_TRUE(std::isnan(r.verify->rms) && std::isnan(r.verify->mean) && std::isnan(r.verify->max));
  EXPECT_NE(readText(result_).find("verify: {count: 0, rms: .nan, mean: .nan, max: .nan}"), std::string::npos);
  // verify -o on the same dataset: its verify block has the same rule
  const CliRun verify = runCli("verify " + q(result_) + " " + q(tmp_.path() / "ds" / "dataset.yaml") + " -o " +
                               q(tmp_.path() / "v.yaml") + " --quiet");
  ASSERT_EQ(verify.exit_code, 0) << verify.err;
  EXPECT_EQ(spherecal::readResult(tmp_.path() / "v.yaml").verify->count, 20u);
}

// A profiler writes a scan without a finite point whenever the sphere is not seen
// (triangulation shadow, out of range, a missed trigger). It is a rejected sample with its
// reason in the summary, the result and the report; calibrate, verify and batch go on.
TEST_F(CliCalibrateDegenerate, AllNanScanIsARejectedSampleInCalibrateVerifyAndBatch) {
  const std::filesystem::path ds = tmp_.path() / "ds";
  writeRepeatedScan("002.pcd", 800, "nan nan nan");
  const std::string reason = "no finite point (800 points in the file, all NaN or inf)";
  const CliRun run = runCli("calibrate " + q(ds / "dataset.yaml") + " -o " + q(result_) + " --report " +
                            q(tmp_.path() / "r.html") + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("scans/002.pcd: " + reason), std::string::npos) << run.out;
  const spherecal::CalibrationResult r = spherecal::readResult(result_);
  ASSERT_GT(r.samples.size(), 2u);
  EXPECT_EQ(r.samples[2].scan, "scans/002.pcd");
  EXPECT_FALSE(r.samples[2].used);
  EXPECT_EQ(r.samples[2].reason, reason);
  EXPECT_NE(readText(tmp_.path() / "r.html").find(reason), std::string::npos);

  const CliRun verify = runCli("verify " + q(result_) + " " + q(ds / "dataset.yaml") + " -o " +
                               q(tmp_.path() / "v.yaml") + " --quiet");
  ASSERT_EQ(verify.exit_code, 0) << verify.err;
  EXPECT_EQ(spherecal::readResult(tmp_.path() / "v.yaml").samples.at(2).reason, reason);

  const CliRun batch = runCli("batch " + q(tmp_.path() / "ds") + " -o " + q(tmp_.path() / "out") + " --quiet --no-loo");
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  EXPECT_NE(readText(tmp_.path() / "out/summary.csv").find("dataset.yaml,ok"), std::string::npos)
      << readText(tmp_.path() / "out/summary.csv");
  EXPECT_EQ(spherecal::readResult(tmp_.path() / "out/dataset.result.yaml").samples.at(2).reason, reason);

  // Not a PCD at all is still invalid input: exit 2, one line naming the file.
  std::ofstream(ds / "scans/002.pcd") << "garbage\n";
  const CliRun bad = runCli("calibrate " + q(ds / "dataset.yaml") + " --quiet --no-loo");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(lineCount(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("scans/002.pcd"), std::string::npos) << bad.err;
}

// A scan whose points all coincide (a fuzzing case) is a rejected sample saying so; it used
// to abort the calibration with the consensus's "distance threshold 0" setter message.
TEST_F(CliCalibrateDegenerate, CoincidentPointsScanIsARejectedSampleNamingIt) {
  const std::filesystem::path ds = tmp_.path() / "ds";
  writeRepeatedScan("002.pcd", 60, "1.5 0 100");
  const std::string reason = "profile fit: all 60 points coincide at (x, z) = (1.5, 100) mm: no arc";
  const CliRun run = runCli("calibrate " + q(ds / "dataset.yaml") + " -o " + q(result_) + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("scans/002.pcd: " + reason), std::string::npos) << run.out;
  const spherecal::CalibrationResult r = spherecal::readResult(result_);
  ASSERT_GT(r.samples.size(), 2u);
  EXPECT_FALSE(r.samples[2].used);
  EXPECT_EQ(r.samples[2].reason, reason);
}

TEST(CliCalibrate, UnwritableOutputIsAnIoError) {
  const CliRun run = runCli("calibrate " + q(kSample + "/dataset.yaml") +
                            " -o /nonexistent-dir/x.result.yaml --quiet --no-loo");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("/nonexistent-dir/x.result.yaml"), std::string::npos) << run.err;
}

}  // namespace

namespace {

// The real-noise preset (noise fitted from labelled real arcs, docs/simulator.md) through the
// real executables: simulate writes a dataset that calibrate solves, and the transform is
// near the truth. Bounds: on real-noise the accuracy bench's best (20 seeds) has translation
// error 0.052 mm and rotation error 0.137 deg on average; 0.3 mm and 0.45 deg leave a factor
// of 3 or more for one seed.
TEST(CliSimulateRealNoise, DatasetCalibratesNearTheTruth) {
  TempDir tmp;
  const CliRun sim = runCli("simulate --preset real-noise --seed 3 -o " + q(tmp.path() / "ds"));
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const CliRun cal = runCli("calibrate " + q(tmp.path() / "ds" / "dataset.yaml") + " -o " +
                            q(tmp.path() / "r.yaml") + " --quiet");
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  const spherecal::CalibrationResult r = spherecal::readResult(tmp.path() / "r.yaml");
  const spherecal::SimTruth truth = spherecal::readTruth(tmp.path() / "ds" / "truth.yaml");
  EXPECT_EQ(truth.preset, "real-noise");
  const Eigen::Isometry3d est = r.transform.rigidPart();
  EXPECT_LT((est.translation() - truth.T_true.translation()).norm(), 0.3);
  const double angle_deg =
      Eigen::AngleAxisd(est.rotation().transpose() * truth.T_true.rotation()).angle() * 180 / M_PI;
  EXPECT_LT(angle_deg, 0.45);
  EXPECT_GE(r.calibrate.count, 15u);  // samples rejected with reasons are few
}

}  // namespace
