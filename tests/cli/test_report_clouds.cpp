// SPDX-License-Identifier: BSD-3-Clause
// The report of a 3D-cloud dataset (sensor: cloud) on the real binary: the simulated depth
// camera's clouds, calibrated with --report; each cloud's panel about its fitted sphere in
// place of the profile panels, no section-radius plot, and a result without a section band.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/run_cli.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using spherecal::test::q;
using spherecal::test::readText;
using spherecal::test::runCli;
using spherecal::test::TempDir;

TEST(ReportClouds, CloudPanelsInPlaceOfProfilesAndNoSectionRadius) {
  TempDir dir;
  const auto sim = dir / "sim";
  const auto made = runCli("simulate --sensor cloud --seed 5 --calibrate 10 --verify 2 --resolution 120,90 -q -o " + q(sim));
  ASSERT_EQ(made.exit_code, 0) << made.err;
  const auto cal = runCli("calibrate " + q(sim / "dataset.yaml") + " --no-loo -q -o " + q(dir / "r.yaml") + " --report " +
                          q(dir / "r.html"));
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  const std::string html = readText(dir / "r.html");
  // (find, not HasSubstr: a failure would print the whole page with its inlined Vega)
  const auto has = [&html](const std::string& text) { return html.find(text) != std::string::npos; };
  EXPECT_TRUE(has("3D clouds (sensor: cloud): each scan is a sphere fitted whole"));
  EXPECT_TRUE(has("Each 3D cloud seen along the sensor&#39;s y axis"));
  EXPECT_TRUE(has("id=\"plot-profiles\""));
  EXPECT_FALSE(has("id=\"plot-radius\""));
  EXPECT_FALSE(has("Each profile in the laser plane"));
  // Every scan has its panel: the last one's name is in the panels' data.
  EXPECT_TRUE(has("\"scan\":\"scans/011.pcd\""));
  // The section band did not apply: the result does not carry one.
  EXPECT_THAT(readText(dir / "r.yaml"), Not(HasSubstr("section_band")));
}

}  // namespace
