// SPDX-License-Identifier: BSD-3-Clause
// The reports rendered in headless Chromium (Debian's `chromium`, from scripts/install-deps):
// the bundled sample's report, a dataset with rejected samples and a crafted scan name, and
// a batch index. One browser launch per page checks several things: every plot drawn, the
// expected number of marks, no console message, the crafted name shown only as text; one
// more launch takes the sample's screenshot and checks it is not blank.
#include <gtest/gtest.h>

#include <zlib.h>

#include <cstdlib>
#include <iostream>
#include <fstream>
#include <map>
#include <regex>

#include "spherecal/report/report.h"
#include "spherecal/sim/simulator.h"
#include "support/batch_tree.h"
#include "support/run_cli.h"

namespace {

namespace fs = std::filesystem;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

const std::string kSample = std::string(SPHERECAL_SOURCE_DIR) + "/samples/paper-eye-to-hand";
const char* const kCrafted = "<script>alert(1)</script>.pcd";

using spherecal::test::q;

bool haveChromium() { return std::system("command -v chromium >/dev/null 2>&1") == 0; }

std::string fileUrl(const fs::path& p) {
  static const char* const kHex = "0123456789ABCDEF";
  std::string url = "file://";
  for (unsigned char c : fs::absolute(p).string()) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.') {
      url += static_cast<char>(c);
    } else {
      url += '%';
      url += kHex[c >> 4];
      url += kHex[c & 15];
    }
  }
  return url;
}

struct Page {
  std::string dom;
  std::vector<std::string> console;  ///< every console message the page logged
};

/// One bounded headless launch (60 s; the page renders in ~2 s). `mode` is --dump-dom or
/// --screenshot=FILE; virtual time lets Vega's asynchronous rendering finish first.
std::string chromium(const TempDir& dir, const fs::path& html, const std::string& mode, const std::string& log) {
  const fs::path out = dir / "chromium.out";
  const std::string cmd = "timeout 60 chromium --no-sandbox --headless --disable-gpu --hide-scrollbars "
                          "--no-first-run --user-data-dir=" + q(dir / "chromium-profile") +
                          " --virtual-time-budget=15000 --window-size=1280,2400 --enable-logging=stderr "
                          "--v=0 " + mode + " " + q(fileUrl(html)) + " >" + q(out) + " 2>" + q(log);
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(status, 0) << cmd << "\n" << readText(log);
  return readText(out);
}

Page load(const TempDir& dir, const fs::path& html) {
  const fs::path log = dir / "chromium.log";
  Page page;
  page.dom = chromium(dir, html, "--dump-dom", log.string());
  std::istringstream lines(readText(log));
  for (std::string line; std::getline(lines, line);)
    if (line.find(":CONSOLE") != std::string::npos) page.console.push_back(line);
  return page;
}

/// Items of the Vega mark named `name`: the SVG renderer draws a leaf mark as
/// <g class="mark-TYPE role-mark NAME"> holding one <path> (<text>, <line> for rules) per item.
std::size_t markItems(const std::string& dom, const std::string& name) {
  const std::regex open("<g class=\"mark-[a-z]+ role-mark " + name + "\"[^>]*>");
  std::smatch m;
  if (!std::regex_search(dom, m, open)) return 0;
  const std::size_t begin = static_cast<std::size_t>(m.position(0) + m.length(0));
  const std::size_t end = dom.find("</g>", begin);
  const std::string body = dom.substr(begin, end - begin);
  std::size_t n = 0;
  for (const char* tag : {"<path", "<text", "<line"})
    for (std::size_t p = 0; (p = body.find(tag, p)) != std::string::npos; ++p) ++n;
  return n;
}

/// Mark containers named `name` (one per facet cell for marks inside a faceted group).
std::size_t markContainers(const std::string& dom, const std::string& name) {
  const std::string needle = "role-mark " + name + "\"";
  std::size_t n = 0;
  for (std::size_t p = 0; (p = dom.find(needle, p)) != std::string::npos; ++p) ++n;
  return n;
}

/// Text as a browser serializes a text node (only &, <, > escaped).
std::string domText(const std::string& text) {
  std::string out;
  for (char c : text) out += c == '&' ? "&amp;" : c == '<' ? "&lt;" : c == '>' ? "&gt;" : std::string(1, c);
  return out;
}

std::size_t count(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t p = 0; (p = text.find(needle, p)) != std::string::npos; ++p) ++n;
  return n;
}

void expectAllPlotsDrawn(const Page& page) {
  const std::size_t figures = count(page.dom, "<figure class=\"plot");
  EXPECT_GT(figures, 0u);
  EXPECT_NE(page.dom.find("data-plots-rendered=\"" + std::to_string(figures) + "\""), std::string::npos)
      << "not every plot was drawn";
  EXPECT_NE(page.dom.find("data-plots-failed=\"0\""), std::string::npos);
  EXPECT_EQ(count(page.dom, "class=\"plot-error\""), 0u);
  EXPECT_TRUE(page.console.empty()) << page.console.front();
}

/// PNG (8-bit RGB or RGBA, non-interlaced, as Chromium writes) -> fraction of pixels that
/// differ from the top-left one (the page background). A blank page gives 0.
double nonBackgroundFraction(const std::string& png) {
  auto be32 = [&](std::size_t at) {
    return std::uint32_t(std::uint8_t(png[at])) << 24 | std::uint32_t(std::uint8_t(png[at + 1])) << 16 |
           std::uint32_t(std::uint8_t(png[at + 2])) << 8 | std::uint32_t(std::uint8_t(png[at + 3]));
  };
  if (png.size() < 33 || png.compare(1, 3, "PNG") != 0) return -1;
  const std::uint32_t w = be32(16), h = be32(20);
  const int depth = png[24], type = png[25];
  if (depth != 8 || (type != 2 && type != 6) || png[28] != 0) return -1;
  const std::size_t bpp = type == 6 ? 4 : 3, stride = w * bpp;
  std::string idat;
  for (std::size_t at = 8; at + 8 <= png.size();) {
    const std::uint32_t len = be32(at);
    if (png.compare(at + 4, 4, "IDAT") == 0) idat += png.substr(at + 8, len);
    at += 12 + len;
  }
  std::vector<unsigned char> raw((stride + 1) * h);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) != Z_OK) return -1;
  std::vector<unsigned char> img(stride * h), prev(stride, 0);
  for (std::uint32_t y = 0; y < h; ++y) {
    const unsigned char filter = raw[y * (stride + 1)];
    const unsigned char* in = &raw[y * (stride + 1) + 1];
    unsigned char* row = &img[y * stride];
    for (std::size_t x = 0; x < stride; ++x) {
      const int a = x >= bpp ? row[x - bpp] : 0, b = prev[x], c = x >= bpp ? prev[x - bpp] : 0;
      int pred = 0;
      if (filter == 1) pred = a;
      if (filter == 2) pred = b;
      if (filter == 3) pred = (a + b) / 2;
      if (filter == 4) {
        const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
        pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      row[x] = static_cast<unsigned char>(in[x] + pred);
    }
    std::copy(row, row + stride, prev.begin());
  }
  std::size_t differ = 0;
  for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
    differ += !std::equal(&img[i * bpp], &img[i * bpp] + 3, &img[0]);
  return double(differ) / double(std::size_t(w) * h);
}

TEST(ReportBrowser, SampleReportDrawsEveryPlotAndIsNotBlank) {
  if (!haveChromium()) GTEST_SKIP() << "chromium not installed (scripts/install-deps installs it)";
  TempDir dir;
  const fs::path html = dir / "sample.html";
  const auto run = runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(dir / "sample.result.yaml") +
                          " --report " + q(html) + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("report written to"), std::string::npos);
  // The page as written, plus a click on thumbnail 5 once the plots are drawn: the enlarged
  // view must then show profile 5 (same launch: one page, several checks).
  std::string clicked = readText(html);
  const std::string click_script = R"(<script>
var poll = setInterval(function () {
  if (!document.documentElement.hasAttribute("data-plots-rendered")) return;
  clearInterval(poll);
  document.querySelectorAll("g.thumbtitle text")[5].dispatchEvent(new MouseEvent("click", {bubbles: true}));
  setTimeout(function () {
    document.documentElement.setAttribute("data-enlarged", document.querySelector("g.bigtitle text").textContent);
  }, 300);
}, 50);
</script></body>)";
  clicked.replace(clicked.rfind("</body>"), 7, click_script);
  std::ofstream(dir / "clicked.html", std::ios::binary) << clicked;
  const Page page = load(dir, dir / "clicked.html");
  expectAllPlotsDrawn(page);
  EXPECT_NE(page.dom.find("data-enlarged=\"5: scans/005.pcd"), std::string::npos)
      << "a click on thumbnail 5 did not enlarge it";
  constexpr std::size_t kSamples = 30;  // the sample's poses.csv rows
  EXPECT_EQ(markItems(page.dom, "bars"), kSamples);           // one bar per sample
  EXPECT_EQ(markItems(page.dom, "components"), 3 * kSamples);  // x, y, z per sample
  EXPECT_EQ(markItems(page.dom, "rr"), kSamples);              // one r/R point per sample
  EXPECT_EQ(markContainers(page.dom, "thumbtitle"), kSamples);  // one thumbnail per profile
  EXPECT_EQ(markContainers(page.dom, "thumbcircle"), kSamples);
  EXPECT_EQ(markItems(page.dom, "poses-xy"), kSamples);
  EXPECT_EQ(markItems(page.dom, "axes-xy"), kSamples);
  EXPECT_GT(markItems(page.dom, "bigpts"), 100u);  // the enlarged profile
  EXPECT_NE(page.dom.find("scanner x (mm)"), std::string::npos);  // axis titles with units
  EXPECT_NE(page.dom.find("residual e_i (mm)"), std::string::npos);

  const fs::path png = dir / "sample.png";
  chromium(dir, html, "--screenshot=" + q(png), (dir / "shot.log").string());
  const double fraction = nonBackgroundFraction(readText(png));
  // The page's top 2400 px hold the summary and three plots: measured ~12 % non-white.
  EXPECT_GT(fraction, 0.03) << "screenshot blank or unreadable (" << fraction << ")";
  std::cout << "[ measure  ] screenshot: " << 100 * fraction << " % of the pixels are not background\n";
}

/// A simulated dataset with a profile that gives no centre, a pose 2 mm off (rejected by
/// the gate), and a scan named like a script element.
fs::path datasetWithRejections(const TempDir& dir) {
  spherecal::SimConfig config = spherecal::simPreset("paper");
  config.n_calibrate = 12;
  config.n_verify = 3;
  config.scanner.points = 300;
  spherecal::SimulatedDataset sim = spherecal::simulate(config, 7);
  sim.dataset.samples[3].T_BE.translation().x() += 2.0;
  auto line = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  for (int i = 0; i < 200; ++i) {
    pcl::PointXYZI p;
    p.x = -10.0f + 0.1f * static_cast<float>(i);
    p.y = 0;
    p.z = 5;
    p.intensity = 0;
    line->push_back(p);
  }
  sim.profiles[5] = line;
  sim.dataset.samples[2].scan = kCrafted;
  const fs::path root = dir / "rejections";
  fs::create_directories(root / "<script>alert(1)<");
  spherecal::writeSimulatedDataset(sim, root, spherecal::PoseConvention::Kuka, spherecal::PcdEncoding::Binary);
  return root / "dataset.yaml";
}

TEST(ReportBrowser, RejectedSamplesAndACraftedScanName) {
  if (!haveChromium()) GTEST_SKIP() << "chromium not installed (scripts/install-deps installs it)";
  TempDir dir;
  const fs::path manifest = datasetWithRejections(dir);
  const fs::path result = dir / "r.result.yaml", html = dir / "r.html";
  auto run = runCli("calibrate " + q(manifest) + " -o " + q(result) + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = runCli("report " + q(result) + " --dataset " + q(manifest) + " -o " + q(html));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const spherecal::CalibrationResult r = spherecal::readResult(result);
  ASSERT_EQ(r.samples.size(), 15u);
  EXPECT_FALSE(r.samples[3].used);
  EXPECT_FALSE(std::isfinite(r.samples[5].residual));

  const Page page = load(dir, html);
  expectAllPlotsDrawn(page);
  EXPECT_EQ(markItems(page.dom, "bars"), 15u);  // rejected and centre-less samples too
  EXPECT_EQ(markContainers(page.dom, "thumbtitle"), 15u);
  EXPECT_EQ(markItems(page.dom, "components"), 3u * 14u);  // no vector without a centre
  std::size_t not_used = 0;
  for (const spherecal::SampleResult& s : r.samples) not_used += s.role == spherecal::Role::Calibrate && !s.used;
  EXPECT_GE(not_used, 2u);  // at least the two made bad on purpose
  EXPECT_NE(page.dom.find(std::to_string(not_used) + " of 12 calibrate samples were not used"), std::string::npos);
  EXPECT_NE(page.dom.find(domText(r.samples[3].reason)), std::string::npos);
  EXPECT_NE(page.dom.find(domText(r.samples[5].reason)), std::string::npos);
  // The crafted name is text (escaped in the serialized DOM), never an element.
  EXPECT_NE(page.dom.find("&lt;script&gt;alert(1)&lt;/script&gt;.pcd"), std::string::npos);
  EXPECT_EQ(page.dom.find("<script>alert(1)"), std::string::npos);
  EXPECT_EQ(count(page.dom, "<script>"), count(readText(html), "<script>"));  // none added
  // The rotation in the dataset's own convention (kuka a, b, c).
  EXPECT_NE(page.dom.find("rotation in the robot's convention (kuka)"), std::string::npos);
}

TEST(ReportBrowser, BatchIndexWithDriftAndLinks) {
  if (!haveChromium()) GTEST_SKIP() << "chromium not installed (scripts/install-deps installs it)";
  TempDir dir;
  const fs::path root = dir / "archive";
  spherecal::SimConfig config = spherecal::simPreset("paper");
  config.n_calibrate = 10;
  config.n_verify = 2;
  config.scanner.points = 200;
  const std::map<std::string, std::string> dated = {{"2023/cell", "2023-01-15"}, {"2024/cell", "2024-02-01"},
                                                    {"2025/cell", "2025-03-01T08:30"}};
  std::uint64_t seed = 1;
  for (const auto& [name, date] : dated) {
    spherecal::SimulatedDataset sim = spherecal::simulate(config, seed++);
    sim.dataset.acquired = date;
    spherecal::writeSimulatedDataset(sim, root / name, spherecal::PoseConvention::Quaternion,
                                     spherecal::PcdEncoding::Binary);
  }
  fs::create_directories(root / "broken");
  std::ofstream(root / "broken" / "dataset.yaml") << "spherecal_dataset: 1\nsetup: sideways\n";
  const fs::path out = dir / "out";
  auto run = runCli("batch " + q(root) + " -o " + q(out) + " --report " + q(out / "report") + " --jobs 2 --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 3) << run.err;  // one dataset failed
  for (const auto& [name, date] : dated) EXPECT_TRUE(fs::exists(out / "report" / (name + "/dataset.html"))) << name;

  const Page page = load(dir, out / "report" / "index.html");
  expectAllPlotsDrawn(page);
  EXPECT_EQ(markItems(page.dom, "drift-t"), 3u * dated.size());  // dx, dy, dz per dated dataset
  EXPECT_EQ(markItems(page.dom, "drift-r"), dated.size());
  EXPECT_EQ(markItems(page.dom, "drift-t-sigma"), 3u * dated.size());  // error bars
  EXPECT_NE(page.dom.find("href=\"2024/cell/dataset.html\""), std::string::npos);
  EXPECT_NE(page.dom.find("status-failed"), std::string::npos);
  EXPECT_NE(page.dom.find("Reference: <b>2023/cell/dataset.yaml</b>"), std::string::npos);

  // The same index from the summary alone, and a per-dataset report links back to it.
  run = runCli("report --summary " + q(out / "summary.csv") + " -o " + q(dir / "again") + " --no-dataset-reports");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir / "again" / "index.html"));
  EXPECT_FALSE(fs::exists(dir / "again" / "2024"));
  EXPECT_NE(readText(out / "report" / "2024/cell/dataset.html").find("href=\"../../index.html\""), std::string::npos);
  // The pages share one plotting library beside the index (each inlined 450 kB of it) and
  // still draw every plot from the folder, offline.
  const std::string dataset_html = readText(out / "report" / "2024/cell/dataset.html");
  EXPECT_NE(dataset_html.find("<script src=\"../../vega.js\"></script>"), std::string::npos);
  EXPECT_EQ(dataset_html.find("__spherecalVega['vega-util'] = e"), std::string::npos);
  expectAllPlotsDrawn(load(dir, out / "report" / "2024/cell/dataset.html"));
}

// A --reference not in the summary, or a report folder through a file, fails before any page
// (and, for batch, before any dataset) is written: the per-dataset pages were written first.
TEST(ReportCli, ABadReferenceOrReportFolderWritesNothing) {
  TempDir dir;
  const fs::path root = dir / "archive";
  spherecal::test::batch::addDataset(root / "a", "dataset.yaml", "paper", 1);
  spherecal::test::batch::addDataset(root / "b", "dataset.yaml", "paper", 2);
  std::ofstream(dir / "afile") << "a file, not a folder\n";
  auto run = runCli("batch " + q(root) + " -o " + q(dir / "out1") + " --report " + q(dir / "afile" / "rep") +
                    " --quiet --no-loo");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_FALSE(fs::exists(dir / "out1" / "summary.csv"));
  EXPECT_FALSE(fs::exists(dir / "out1" / "a"));
  run = runCli("batch " + q(root) + " -o " + q(dir / "out") + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = runCli("report --summary " + q(dir / "out" / "summary.csv") + " -o " + q(dir / "rep") +
               " --reference nosuch.yaml");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("reference dataset 'nosuch.yaml' is not in the summary"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "rep"));
  run = runCli("report --summary " + q(dir / "out" / "summary.csv") + " -o " + q(dir / "rep") +
               " --reference a/dataset.yaml");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir / "rep" / "index.html"));
  // A summary written outside OUT (--summary FILE): the results are still found in OUT.
  run = runCli("batch " + q(root) + " -o " + q(dir / "out2") + " --summary " + q(dir / "elsewhere.csv") +
               " --report " + q(dir / "rep2") + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("and 2 dataset reports"), std::string::npos) << run.out;
  EXPECT_TRUE(fs::exists(dir / "rep2" / "a" / "dataset.html"));
  run = runCli("report --summary " + q(dir / "elsewhere.csv") + " --results " + q(dir / "out2") + " -o " +
               q(dir / "rep3"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("and 2 dataset reports"), std::string::npos) << run.out;
  // Without --results none of its results is beside it: that wrote an index of 0 reports with
  // exit 0 (a review); refused before anything is written, saying what to give.
  run = runCli("report --summary " + q(dir / "elsewhere.csv") + " -o " + q(dir / "rep4"));
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("elsewhere.csv: none of the 2 results it lists is in "), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("give --results OUT, the batch's output folder"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "rep4"));
}

// Summary rows and options the index cannot trust (found by a report review): a dataset path
// leaving ROOT wrote its page outside the report folder; ROOT/index.yaml's page was overwritten
// by the index; --results / --root that are no folder and --dataset with --summary were
// accepted (exit 0); a result whose transform has a NaN was drawn as an identity rotation.
TEST(ReportCli, TheIndexWritesOnlyInsideItsFolderAndRefusesWhatItCannotUse) {
  TempDir dir;
  const fs::path root = dir / "archive";
  spherecal::test::batch::addDataset(root, "index.yaml", "paper", 1);
  spherecal::test::batch::addDataset(root / "b", "dataset.yaml", "paper", 2);
  auto run = runCli("batch " + q(root) + " -o " + q(dir / "out") + " --report " + q(dir / "rep") + " --quiet --no-loo");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("and 2 dataset reports"), std::string::npos) << run.out;
  EXPECT_TRUE(fs::exists(dir / "rep" / "index.dataset.html"));
  const std::string index = readText(dir / "rep" / "index.html");
  EXPECT_NE(index.find("href=\"index.dataset.html\""), std::string::npos);
  // the scans' times are UTC and say so, else a browser reads them as its local time
  const std::size_t date = index.find("\"date\":\"2");
  ASSERT_NE(date, std::string::npos);
  EXPECT_EQ(index.substr(date + 8 + 19, 2), "Z\"") << index.substr(date, 40);
  // an edited summary whose rows leave ROOT
  std::string csv = readText(dir / "out" / "summary.csv");
  const std::size_t at = csv.find("b/dataset.yaml,");
  ASSERT_NE(at, std::string::npos) << csv;
  csv.replace(at, std::string("b/dataset.yaml").size(), "../../escaped/dataset.yaml");
  std::ofstream(dir / "out" / "edited.csv") << csv;
  run = runCli("report --summary " + q(dir / "out" / "edited.csv") + " -o " + q(dir / "rep2"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("'../../escaped/dataset.yaml' is not a path inside ROOT"), std::string::npos) << run.err;
  EXPECT_NE(run.out.find("and 1 dataset reports"), std::string::npos) << run.out;
  EXPECT_FALSE(fs::exists(dir / "escaped"));
  EXPECT_FALSE(fs::exists(dir.path().parent_path() / "escaped"));
  for (const std::string& bad : {std::string(" --results ") + q(dir / "nosuch"), std::string(" --root ") + q(dir / "nosuch"),
                                 std::string(" --dataset ") + q(root / "index.yaml")}) {
    run = runCli("report --summary " + q(dir / "out" / "summary.csv") + " -o " + q(dir / "rep3") + bad);
    EXPECT_EQ(run.exit_code, 2) << bad << ": " << run.err;
    EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  }
  EXPECT_FALSE(fs::exists(dir / "rep3" / "index.html"));
  // The pages are written on several threads; one gives the same files.
  run = runCli("report --summary " + q(dir / "out" / "summary.csv") + " -o " + q(dir / "rep1") + " --jobs 1");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = runCli("report --summary " + q(dir / "out" / "summary.csv") + " -o " + q(dir / "rep4") + " --jobs 3");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* page : {"index.html", "index.dataset.html", "b/dataset.html", "vega.js"})
    EXPECT_EQ(readText(dir / "rep1" / page), readText(dir / "rep4" / page)) << page;
  run = runCli("report " + q(dir / "out" / "index.result.yaml") + " -o " + q(dir / "one.html") + " --jobs 2");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  // ROOT/index.yaml and ROOT/index.dataset.yaml would share a page (written at once on two
  // threads): the later row (index.yaml; index.dataset.yaml sorts first) has none, and says
  // whose it would be.
  spherecal::test::batch::addDataset(root, "index.dataset.yaml", "paper", 3);
  run = runCli("batch " + q(root) + " -o " + q(dir / "out5") + " --report " + q(dir / "rep5") + " --quiet --no-loo --jobs 2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("and 2 dataset reports"), std::string::npos) << run.out;
  run = runCli("report --summary " + q(dir / "out5" / "summary.csv") + " -o " + q(dir / "rep6") + " --jobs 2");
  EXPECT_NE(run.err.find("index.yaml: its page index.dataset.html would be the page of index.dataset.yaml: not written"),
            std::string::npos) << run.err;
  // a transform with a NaN
  std::string result = readText(dir / "out" / "index.result.yaml");
  const std::size_t m = result.find("matrix: [[");
  ASSERT_NE(m, std::string::npos);
  result.replace(m + 10, result.find(',', m) - (m + 10), ".nan");
  std::ofstream(dir / "nan.result.yaml") << result;
  run = runCli("report " + q(dir / "nan.result.yaml") + " -o " + q(dir / "nan.html"));
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find("transform.matrix is not finite"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "nan.html"));
}

TEST(ReportCli, ErrorsAreOneLineExitTwoAndNoFile) {
  TempDir dir;
  auto run = runCli("report " + q(dir / "missing.result.yaml") + " -o " + q(dir / "x.html"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("missing.result.yaml"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "x.html"));
  // A missing plotting library: a clear message, no partial file.
  ASSERT_EQ(runCli("calibrate " + q(kSample + "/dataset.yaml") + " -o " + q(dir / "s.result.yaml") + " --quiet --no-loo")
                .exit_code,
            0);
  run = runCli("report " + q(dir / "s.result.yaml") + " -o " + q(dir / "y.html"));
  EXPECT_EQ(run.exit_code, 0) << run.err;
  // A dataset of the other setup is refused, as apply and verify refuse it (it was drawn).
  ASSERT_EQ(runCli("simulate --preset eye-in-hand --seed 2 --calibrate 6 --verify 0 -q -o " + q(dir / "eih")).exit_code, 0);
  run = runCli("report " + q(dir / "s.result.yaml") + " --dataset " + q(dir / "eih" / "dataset.yaml") + " -o " +
               q(dir / "w.html"));
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_EQ(spherecal::test::lineCount(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("setup eye-in-hand does not match the calibration's eye-to-hand"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "w.html"));
  ::setenv("SPHERECAL_VEGA_DIR", (dir / "novega").c_str(), 1);  // inherited by the child
  run = runCli("report " + q(dir / "s.result.yaml") + " -o " + q(dir / "z.html"));
  ::unsetenv("SPHERECAL_VEGA_DIR");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("libjs-vega"), std::string::npos) << run.err;
  EXPECT_TRUE(fs::exists(dir / "y.html"));
  EXPECT_FALSE(fs::exists(dir / "z.html"));
  run = runCli("report --help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("Example"), std::string::npos);
}

}  // namespace
