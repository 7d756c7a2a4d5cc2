// SPDX-License-Identifier: BSD-3-Clause
// What the executable loads (it must start like a Unix tool): the shared objects the
// dynamic loader maps for `spherecal --version` and a `fit`, read from LD_DEBUG=libs. PCL's io library
// (and the VTK it needs) and the template-heavy PCL libraries stay out; only libpcl_common
// of PCL is loaded. No timing is asserted here (bench/startup/run.sh measures it).
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/run_cli.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

/// The loader's libs trace of `spherecal ARGS` (and of the shell that starts it), one file
/// per process, concatenated.
std::string loaderTrace(const std::string& args) {
  test::TempDir dir;
  ::setenv("LD_DEBUG", "libs", 1);
  ::setenv("LD_DEBUG_OUTPUT", (dir.path() / "ld").c_str(), 1);
  const test::CliRun run = test::runCli(args);
  ::unsetenv("LD_DEBUG");
  ::unsetenv("LD_DEBUG_OUTPUT");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  std::string trace;
  for (const fs::directory_entry& e : fs::directory_iterator(dir.path())) trace += test::readText(e.path());
  return trace;
}

TEST(CliStartup, LoadsNeitherVtkNorPclIo) {
#ifdef SPHERECAL_CLI_LOADS_PCL
  GTEST_SKIP() << "the sanitizer build's executable links PCL's libraries (tools/CMakeLists.txt)";
#endif
  const std::string fit = std::string("fit '") + SPHERECAL_SOURCE_DIR +
                          "/samples/paper-eye-to-hand/scans/000.pcd' --radius 15";
  for (const std::string& args : {std::string("--version"), fit}) {
    SCOPED_TRACE(args);
    const std::string trace = loaderTrace(args);
    ASSERT_THAT(trace, HasSubstr("libpcl_common"));  // the trace is there and names libraries
    for (const char* lib : {"libvtk", "libpcl_io", "libpcl_segmentation", "libpcl_features", "libpcl_filters",
                            "libpcl_sample_consensus", "libpcl_search", "libpcl_kdtree", "libpcl_octree",
                            "libboost_", "libOpenNI"}) {
      SCOPED_TRACE(lib);
      EXPECT_THAT(trace, Not(HasSubstr(lib)));
    }
  }
}

}  // namespace
}  // namespace spherecal
