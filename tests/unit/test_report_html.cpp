// SPDX-License-Identifier: BSD-3-Clause
// The report's building blocks without a browser: escaping, the plotting library's
// loading, the result keys the report reads (and results written before them), the page's
// sections as present or absent, the manifest's `acquired` date.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "support/temp_dir.h"

namespace {

namespace fs = std::filesystem;
using spherecal::test::TempDir;

TEST(ReportHtml, EscapesEveryMarkupCharacter) {
  EXPECT_EQ(spherecal::htmlEscape("<script>alert(1)</script>.pcd"),
            "&lt;script&gt;alert(1)&lt;/script&gt;.pcd");
  EXPECT_EQ(spherecal::htmlEscape("a&b \"c\" 'd'"), "a&amp;b &quot;c&quot; &#39;d&#39;");
  EXPECT_EQ(spherecal::htmlEscape("scans/000.pcd"), "scans/000.pcd");
}

TEST(ReportHtml, JsonForScriptCannotCloseTheElementAndParsesToTheSameValue) {
  const nlohmann::json value = {{"scan", "</script><script>alert(1)</script>"},
                                {"note", "a & b <!-- c --> \u2028 \u2029 end"},
                                {"n", 1.5}};
  const std::string safe = spherecal::jsonForScript(value.dump());
  EXPECT_EQ(safe.find('<'), std::string::npos);
  EXPECT_EQ(safe.find('>'), std::string::npos);
  EXPECT_EQ(safe.find('&'), std::string::npos);
  EXPECT_EQ(safe.find("\xE2\x80\xA8"), std::string::npos);
  EXPECT_EQ(safe.find("\xE2\x80\xA9"), std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(safe), value);
}

TEST(ReportHtml, PlotEmbedsItsSpecEscapedWithAnEscapedCaption) {
  const spherecal::HtmlPage page("t");
  const std::string fig = page.plot("plot-x", R"({"title": "</script>"})", "caption <b>");
  EXPECT_NE(fig.find("<script type=\"application/json\">{\"title\": \"\\u003c/script\\u003e\"}</script>"),
            std::string::npos)
      << fig;
  EXPECT_NE(fig.find("<figcaption>caption &lt;b&gt;</figcaption>"), std::string::npos);
}

TEST(ReportHtml, MissingPlottingLibraryNamesTheFileAndThePackage) {
  TempDir dir;
  try {
    spherecal::vegaScripts(dir.path());
    FAIL() << "expected IoError";
  } catch (const spherecal::IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir.path() / "vega-util.min.js").string()), std::string::npos) << what;
    EXPECT_NE(what.find("libjs-vega"), std::string::npos) << what;
  }
}

TEST(ReportHtml, InlinedLibraryIsEveryModuleInOrderWithNoScriptEnd) {
  const std::string js = spherecal::vegaScripts(spherecal::defaultVegaDir());
  std::size_t last = 0;
  for (const char* name : {"'vega-util'", "'vega-scale'", "'vega-scenegraph'", "'vega-parser'", "'vega-view'",
                           "'vega-encode'"}) {
    const std::size_t at = js.find(name, last);
    ASSERT_NE(at, std::string::npos) << name;
    last = at;
  }
  // Each inlined module is one <script> element: the only "</script" are our own closings.
  std::size_t open = 0, close = 0;
  for (std::size_t p = 0; (p = js.find("<script>", p)) != std::string::npos; ++p) ++open;
  for (std::size_t p = 0; (p = js.find("</script", p)) != std::string::npos; ++p) ++close;
  EXPECT_EQ(open, close);
}

spherecal::CalibrationResult smallResult() {
  spherecal::CalibrationResult r;
  r.method = "best";
  r.transform = spherecal::ScannerTransform::rigid(Eigen::Isometry3d(Eigen::Translation3d(1600, 650, 1470)));
  r.calibrate = {3, 0.03, 0.025, 0.05};
  for (int i = 0; i < 4; ++i) {
    spherecal::SampleResult s;
    s.scan = "scans/00" + std::to_string(i) + ".pcd";
    s.used = i != 2;
    s.reason = i == 2 ? "residual 0.9 mm > threshold 0.2 mm" : "";
    s.section_radius = 12 + i;
    s.center_scanner = Eigen::Vector3d(0.1 * i, 5, 1);
    s.residual = i == 2 ? 0.9 : 0.03;
    s.weight = s.used ? 1 : 0;
    r.samples.push_back(s);
  }
  return r;
}

TEST(ReportResultKeys, RoundTripAndOldResultsStillRead) {
  TempDir dir;
  spherecal::CalibrationResult r = smallResult();
  r.samples[0].residual_vector = Eigen::Vector3d(0.01, -0.02, 0.005);
  r.samples[0].threshold = 0.2;
  r.sphere_radius = 15;
  r.pose_convention = "kuka";
  r.acquired = "2024-03-01";
  r.notes = {"sphere centre estimated jointly"};
  r.models = {{"rigid", 0.04, 0.09, true}, {"affine", 0.06, 0.2, false}};
  spherecal::writeResult(r, dir / "new.result.yaml");
  const spherecal::CalibrationResult back = spherecal::readResult(dir / "new.result.yaml");
  ASSERT_TRUE(back.samples[0].residual_vector);
  EXPECT_EQ(*back.samples[0].residual_vector, *r.samples[0].residual_vector);
  EXPECT_EQ(back.samples[0].threshold, 0.2);
  EXPECT_FALSE(back.samples[1].residual_vector);
  EXPECT_EQ(back.sphere_radius, 15.0);
  EXPECT_EQ(back.pose_convention, "kuka");
  EXPECT_EQ(back.acquired, std::optional<std::string>("2024-03-01"));
  EXPECT_EQ(back.notes, r.notes);
  ASSERT_EQ(back.models.size(), 2u);
  EXPECT_EQ(back.models[1].name, "affine");
  EXPECT_TRUE(back.models[0].chosen);
  EXPECT_EQ(spherecal::resultToYaml(back), spherecal::resultToYaml(r));
}

TEST(ReportResultKeys, NoiseModelPlausibilityAndStatusRoundTrip) {
  // The robot-noise, plausibility and status keys: written, read back, and a failed
  // calibration's page says so first.
  TempDir dir;
  spherecal::CalibrationResult r = smallResult();
  r.robot_noise = spherecal::RobotNoiseRecord{0.21, true, 0.05, 17, 42, 3.5, {}};
  r.plausibility = spherecal::PlausibilityRecord{120.5, 76.1, 1.0, 42, false};
  r.status = "failed";
  r.failure = "implausible calibration (rms 7.7 mm): pairing order";
  spherecal::writeResult(r, dir / "f.result.yaml");
  const spherecal::CalibrationResult back = spherecal::readResult(dir / "f.result.yaml");
  ASSERT_TRUE(back.robot_noise && back.plausibility);
  EXPECT_EQ(back.robot_noise->sigma_mm, 0.21);
  EXPECT_TRUE(back.robot_noise->estimated);
  EXPECT_EQ(back.robot_noise->dof, 42);
  EXPECT_EQ(back.robot_noise->profile_scale, 3.5);
  EXPECT_FALSE(back.plausibility->passed);
  EXPECT_EQ(back.status, "failed");
  EXPECT_EQ(back.failure, r.failure);
  EXPECT_EQ(spherecal::resultToYaml(back), spherecal::resultToYaml(r));
  const std::string html = spherecal::renderCalibrationReport(back, nullptr, {});
  EXPECT_NE(html.find("This calibration was refused: implausible calibration"), std::string::npos);
  EXPECT_EQ(html.find("No warnings"), std::string::npos);
  // A result without the keys reads as ok; a status other than ok / failed is refused by key.
  EXPECT_EQ(spherecal::readResult(dir / "f.result.yaml").status, "failed");
  std::string text = spherecal::resultToYaml(smallResult());
  text.replace(text.find("status: ok"), 10, "status: meh");
  std::ofstream(dir / "bad.result.yaml") << text;
  try {
    spherecal::readResult(dir / "bad.result.yaml");
    ADD_FAILURE() << "status: meh was read";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("status"), std::string::npos) << e.what();
  }
}

TEST(ReportPage, ResultWithoutTheNewKeysRendersWhatItCanAndSaysWhatIsMissing) {
  const std::string html = spherecal::renderCalibrationReport(smallResult(), nullptr, {});
  EXPECT_NE(html.find("id=\"plot-residuals\""), std::string::npos);
  EXPECT_EQ(html.find("id=\"plot-components\""), std::string::npos);  // no residual vectors
  EXPECT_EQ(html.find("id=\"plot-radius\""), std::string::npos);      // no sphere radius
  EXPECT_EQ(html.find("id=\"plot-profiles\""), std::string::npos);    // no dataset
  EXPECT_EQ(html.find("id=\"plot-models\""), std::string::npos);      // no per-model LOO
  EXPECT_NE(html.find("id=\"plot-coverage-xy\""), std::string::npos);  // from the result alone
  EXPECT_NE(html.find("no per-sample residual vectors"), std::string::npos);
  // What is missing is asked for in the library's words; a front end gives its own spelling.
  EXPECT_EQ(html.find("--dataset"), std::string::npos);
  EXPECT_NE(html.find("give <code>the dataset manifest</code> to plot r/R"), std::string::npos);
  spherecal::ReportOptions cli;
  cli.dataset_hint = "--dataset <MANIFEST>";
  const std::string cli_html = spherecal::renderCalibrationReport(smallResult(), nullptr, cli);
  EXPECT_NE(cli_html.find("need the scans: give <code>--dataset &lt;MANIFEST&gt;</code>."), std::string::npos);
  EXPECT_EQ(cli_html.find("the dataset manifest"), std::string::npos);
  EXPECT_NE(html.find("1 of 4 calibrate samples were not used"), std::string::npos);
  EXPECT_NE(html.find("@media print"), std::string::npos);
  // Self-contained: nothing is fetched when the page opens.
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("href=\"http"), std::string::npos);
}

TEST(ReportPage, ModelComparisonOnlyWhenTheResultHasIt) {
  spherecal::CalibrationResult r = smallResult();
  r.sphere_radius = 15;
  r.models = {{"rigid", 0.04, 0.09, true}, {"rigid + radius", 0.05, 0.1, false}};
  const std::string html = spherecal::renderCalibrationReport(r, nullptr, {});
  EXPECT_NE(html.find("id=\"plot-models\""), std::string::npos);
  EXPECT_NE(html.find("id=\"plot-radius\""), std::string::npos);
  EXPECT_NE(html.find("chosen model"), std::string::npos);
}

TEST(ReportPage, ModelWithoutComparisonIsNamedAsNotCompared) {
  // calibrate --no-loo: a model but no `models` table; the page names the model and says why
  // there is no comparison (it showed no model at all before).
  spherecal::CalibrationResult r = smallResult();
  r.model = "rigid";
  r.models.clear();
  const std::string html = spherecal::renderCalibrationReport(r, nullptr, {});
  EXPECT_NE(html.find("rigid (not compared: no leave-one-out)"), std::string::npos);
  EXPECT_EQ(html.find("id=\"plot-models\""), std::string::npos);
  EXPECT_EQ(html.find("chosen model"), std::string::npos);
}

TEST(ReportPage, CraftedScanNameAppearsOnlyEscaped) {
  spherecal::CalibrationResult r = smallResult();
  r.samples[1].scan = "<script>alert(1)</script>.pcd";
  r.samples[2].reason = "</script><img src=x onerror=alert(2)>";
  const std::string html = spherecal::renderCalibrationReport(r, nullptr, {});
  EXPECT_EQ(html.find("<script>alert(1)"), std::string::npos);
  EXPECT_EQ(html.find("<img src=x"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt;.pcd"), std::string::npos);  // table text
  EXPECT_NE(html.find("\\u003cscript\\u003ealert(1)"), std::string::npos);              // plot data
}

TEST(ReportPage, NamesThatAreNotUtf8AreDrawnNotAnInternalError) {
  // A Latin-1 scan name (a result from an old archive, raw bytes): the plots' JSON threw in
  // nlohmann's strict dump, and report / calibrate --report / batch --report exited 1.
  spherecal::CalibrationResult r = smallResult();
  r.samples[1].scan = "scans/caf\xe9.pcd";
  r.pose_frame = "UFRAME \xff";
  std::string html;
  ASSERT_NO_THROW(html = spherecal::renderCalibrationReport(r, nullptr, {}));
  EXPECT_NE(html.find("scans/caf\xef\xbf\xbd.pcd"), std::string::npos);  // U+FFFD in the plot data
}

std::string manifest(const std::string& extra) {
  return "spherecal_dataset: 1\nsetup: eye-to-hand\nunits: mm\nsphere:\n  radius: 15\ncenter_side: +y\n" + extra +
         "poses:\n  file: poses.csv\n  convention: abb\n";
}

TEST(ReportAcquiredKey, OptionalValidatedAndNamedInErrors) {
  TempDir dir;
  dir.write("poses.csv", "scan,x,y,z,qw,qx,qy,qz\nscans/a.pcd,0,0,0,1,0,0,0\n");
  const fs::path m = dir.write("d.yaml", manifest(""));
  EXPECT_FALSE(spherecal::loadDataset(m).acquired);
  for (const std::string ok : {"2024-03-01", "2024-03-01T14:05", "2024-03-01T14:05:59", "2024-02-29", "2000-02-29"}) {
    dir.write("d.yaml", manifest("acquired: " + ok + "\n"));
    EXPECT_EQ(spherecal::loadDataset(m).acquired, std::optional<std::string>(ok));
  }
  // A day the month does not have is no date either (2024-02-30, 2024-04-31: accepted before).
  for (const std::string bad : {"2024-13-01", "yesterday", "2024-3-1", "2024-03-01T25:00", "2024-03-01 10:00",
                                "2024-02-30", "2023-02-29", "1900-02-29", "2024-04-31"}) {
    SCOPED_TRACE(bad);
    dir.write("d.yaml", manifest("acquired: " + bad + "\n"));
    try {
      spherecal::loadDataset(m);
      FAIL() << "expected InvalidInput";
    } catch (const spherecal::InvalidInput& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(m.string() + ": acquired:"), std::string::npos) << what;
    }
  }
}

}  // namespace

namespace {

// Found by a report review: verify -o's evaluation read as a failed calibration ("10 of 10
// calibrate samples were not used", every bar "rejected"); another dataset, or scans changed
// since, were drawn beside the result without a word; a frame name was escaped twice.
TEST(ReportPage, EvaluationsMismatchedDatasetsChangedScansAndFrameNames) {
  spherecal::CalibrationResult ev = smallResult();
  ev.calibrate = {0, std::nan(""), std::nan(""), std::nan("")};
  ev.verify = spherecal::ResidualStats{4, 0.3, 0.25, 0.9};
  for (auto& smp : ev.samples) smp.used = false, smp.reason.clear();
  ev.pose_frame = "UFRAME <i>1</i> & x";
  const std::string html = spherecal::renderCalibrationReport(ev, nullptr, {});
  EXPECT_NE(html.find("An evaluation (verify -o)"), std::string::npos);
  EXPECT_EQ(html.find("calibrate samples were not used"), std::string::npos);
  EXPECT_EQ(html.find("samples determine the transform"), std::string::npos);
  EXPECT_EQ(html.find("\"status\":\"rejected\""), std::string::npos);
  EXPECT_NE(html.find("UFRAME &lt;i&gt;1&lt;/i&gt; &amp; x"), std::string::npos);
  EXPECT_EQ(html.find("&amp;lt;"), std::string::npos);
  EXPECT_EQ(html.find("&amp;amp;"), std::string::npos);

  TempDir tmp;
  fs::copy(fs::path(SPHERECAL_SOURCE_DIR) / "samples" / "paper-eye-to-hand", tmp / "ds", fs::copy_options::recursive);
  const spherecal::Dataset ds = spherecal::loadDataset(tmp / "ds" / "dataset.yaml");
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  spherecal::CalibrationResult res = spherecal::calibrate(ds, o);
  EXPECT_EQ(spherecal::renderCalibrationReport(res, &ds, {}).find("refit to another section radius"), std::string::npos);
  // another dataset: refused
  spherecal::CalibrationResult fewer = res;
  fewer.samples.pop_back();
  EXPECT_THROW(spherecal::renderCalibrationReport(fewer, &ds, {}), spherecal::InvalidInput);
  spherecal::CalibrationResult renamed = res;
  renamed.samples[3].scan = "scans/elsewhere.pcd";
  try {
    spherecal::renderCalibrationReport(renamed, &ds, {});
    ADD_FAILURE() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("sample 3 is 'scans/003.pcd', the result's is 'scans/elsewhere.pcd'"),
              std::string::npos) << e.what();
  }
  // a robot pose changed since (or another dataset laid out like this one): refused, naming its row
  spherecal::Dataset repositioned = ds;
  repositioned.samples[4].T_BE.translation().x() += 0.5;
  try {
    spherecal::renderCalibrationReport(res, &repositioned, {});
    ADD_FAILURE() << "no throw";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("sample 4's robot pose (poses.csv:" + std::to_string(ds.samples[4].line) +
                                         ") is not the one the result was computed with"),
              std::string::npos) << e.what();
  }
  // the same result through its YAML file, and the dataset again: the same pose to rounding
  const fs::path written = tmp / "ds.result.yaml";
  spherecal::writeResult(res, written);
  EXPECT_NO_THROW(spherecal::renderCalibrationReport(spherecal::readResult(written), &ds, {}));
  // a scan that is not the one calibrated on: a warning naming it
  spherecal::CalibrationResult moved = res;
  moved.samples[5].section_radius -= 1.0;
  const std::string warned = spherecal::renderCalibrationReport(moved, &ds, {});
  EXPECT_NE(warned.find("1 profile(s) refit to another section radius than the result&#39;s"), std::string::npos);
  EXPECT_NE(warned.find(res.samples[5].scan), std::string::npos);
}

// A radius estimate showed its rejected nominal as "sphere radius R" and drew r/R against it;
// the noise model, the plausibility test and rigid+scale's scale were not shown (report review).
TEST(ReportPage, RadiusEstimateNoiseModelAndPlausibilityAreShown) {
  spherecal::CalibrationResult r = smallResult();
  r.sphere_radius = 15.3;
  r.sphere_radius_estimated = true;
  r.sphere_radius_effective = 15.0001;
  r.sphere_radius_effective_sigma = 0.0009;
  r.sphere_radius_solved_at = 15.0;
  r.robot_noise = spherecal::RobotNoiseRecord{0.0224, true, 0.05, 30, 81, 1.0, std::nullopt};
  r.plausibility = spherecal::PlausibilityRecord{40.5, 84.0, 1.0, 51, true};
  r.scanner_scale = Eigen::Vector2d(0.9991, 1.0003);
  const std::string html = spherecal::renderCalibrationReport(r, nullptr, {});
  EXPECT_NE(html.find("estimated R_eff 15.0001 &plusmn; 0.0009; nominal 15.3000 (a start, not a certificate); "
                      "sections placed at 15.0000"), std::string::npos);
  EXPECT_EQ(html.find("sphere radius R (mm)"), std::string::npos);
  EXPECT_NE(html.find("0.0224 estimated from the residuals (30 samples, 81 degrees of freedom; prior 0.0500)"),
            std::string::npos);
  EXPECT_NE(html.find("passed: chi-square 40.5 against 84.0 (99.9 %, 51 dof)"), std::string::npos);
  EXPECT_NE(html.find("0.999100, 1.000300 (rigid+scale"), std::string::npos);
}

// The scans are refitted on several threads: the same views as one after another, and a
// scan that cannot be read is the first such, as in the serial loop.
TEST(ReportProfiles, ThreadsGiveTheSerialViewsAndTheFirstError) {
  TempDir tmp;
  fs::copy(fs::path(SPHERECAL_SOURCE_DIR) / "samples" / "paper-eye-to-hand", tmp / "ds", fs::copy_options::recursive);
  const spherecal::Dataset ds = spherecal::loadDataset(tmp / "ds" / "dataset.yaml");
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const spherecal::CalibrationResult res = spherecal::calibrate(ds, o);
  const auto serial = spherecal::profileViews(res, ds, 1), threaded = spherecal::profileViews(res, ds, 3);
  ASSERT_EQ(serial.size(), ds.samples.size());
  ASSERT_EQ(threaded.size(), serial.size());
  for (std::size_t i = 0; i < serial.size(); ++i) {
    EXPECT_EQ(threaded[i].scan, serial[i].scan);
    EXPECT_EQ(threaded[i].r, serial[i].r) << i;
    EXPECT_EQ(threaded[i].x, serial[i].x) << i;
    EXPECT_TRUE(threaded[i].cls == serial[i].cls) << i;
  }
  fs::remove(tmp / "ds" / "scans" / "017.pcd");
  fs::remove(tmp / "ds" / "scans" / "023.pcd");
  for (unsigned jobs : {1u, 3u}) {
    try {
      spherecal::profileViews(res, ds, jobs);
      ADD_FAILURE() << "no throw";
    } catch (const spherecal::Error& e) {
      EXPECT_NE(std::string(e.what()).find("017.pcd"), std::string::npos) << jobs << ": " << e.what();
    }
  }
}

// A radius estimate from a nominal 4 % below the bundled sample's 15 mm sphere: at 14.4 mm
// the profile fit refuses the sections wider than 1.03 x 14.4 + 4 sd (the equator's); the
// calibration's later rounds ran at R_eff, where they are sections. The report redoes the
// fits at the radius the calibration last ran at (sphere_radius_solved_at), so it shows them
// fitted, as the calibration used them; at the nominal it would show them refused.
TEST(ReportProfiles, FitsAreRedoneAtTheRadiusTheCalibrationLastRanAt) {
  TempDir tmp;
  const fs::path sample = fs::path(SPHERECAL_SOURCE_DIR) / "samples" / "paper-eye-to-hand";
  fs::copy(sample, tmp / "ds", fs::copy_options::recursive);
  const fs::path manifest = tmp / "ds" / "dataset.yaml";
  std::string text;
  {
    std::ifstream in(manifest);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string given = "radius: 15\n";
  ASSERT_NE(text.find(given), std::string::npos);
  text.replace(text.find(given), given.size(), "radius: estimate\n  nominal: 14.4\n");
  std::ofstream(manifest) << text;
  const spherecal::Dataset ds = spherecal::loadDataset(manifest);
  spherecal::CalibrationOptions o;
  o.leave_one_out = false;
  const spherecal::CalibrationResult res = spherecal::calibrate(ds, o);
  ASSERT_TRUE(res.sphere_radius_solved_at && res.sphere_radius_effective);
  ASSERT_TRUE(res.sphere_radius_effective_sigma);
  EXPECT_NEAR(*res.sphere_radius_effective, 15.0, 5 * *res.sphere_radius_effective_sigma);
  // scans/000.pcd: its section (14.85 mm) is wider than the nominal's bound.
  const auto view = [&](const spherecal::CalibrationResult& r) {
    for (const spherecal::ProfileView& v : spherecal::profileViews(r, ds))
      if (v.scan == "scans/000.pcd") return v;
    return spherecal::ProfileView{};
  };
  bool used = false;
  for (const spherecal::SampleResult& s : res.samples) used |= s.scan == "scans/000.pcd" && s.used;
  EXPECT_TRUE(used);
  EXPECT_TRUE(view(res).fitted) << view(res).reason;
  spherecal::CalibrationResult at_nominal = res;
  at_nominal.sphere_radius_solved_at.reset();
  EXPECT_FALSE(view(at_nominal).fitted);
  EXPECT_NE(view(at_nominal).reason.find("exceeds the sphere radius 14.4"), std::string::npos) << view(at_nominal).reason;
  // verify on the same `estimate` manifest fits its profiles at R_eff too: it evaluates every
  // sample, none refused as wider than the nominal allows (at 14.4: 8 of the 30).
  const spherecal::CalibrationResult v = spherecal::verifyCalibration(res, ds, o);
  ASSERT_TRUE(v.verify);
  EXPECT_EQ(v.verify->count, ds.samples.size());
  EXPECT_EQ(v.sphere_radius_solved_at, res.sphere_radius_effective);
}

}  // namespace
