// SPDX-License-Identifier: BSD-3-Clause
// Hostile input: what fuzzing and a careless user found, each case through the real
// executable. The contract: exit 2, one stderr line "spherecal: error: " naming the file and
// the culprit, no output file, and no crash, hang or unbounded allocation on the way.
#include <sys/stat.h>

#include <cstdint>
#include <cstring>
#include <regex>
#include <string>
#include <tuple>
#include <vector>

#include "support/cli_dataset.h"

// g++ defines __SANITIZE_ADDRESS__ under -fsanitize=address; clang says so through
// __has_feature (the sanitizer pass builds with clang).
#if defined(__SANITIZE_ADDRESS__)
#define SPHERECAL_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SPHERECAL_TEST_ASAN 1
#endif
#endif
#ifndef SPHERECAL_TEST_ASAN
#define SPHERECAL_TEST_ASAN 0
#endif

namespace spherecal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using namespace spherecal::test;

class CliHostileInput : public CliIoErrors {};

/// A hand-written PCD: `header` up to and including the DATA line, then `body`.
std::string pcd(const std::string& fields_block, std::size_t points, const std::string& data,
                const std::string& body) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n" + fields_block + "WIDTH " +
         std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) +
         "\nDATA " + data + "\n" + body;
}

std::string u32(std::uint32_t v) {
  std::string s(4, '\0');
  std::memcpy(s.data(), &v, 4);
  return s;
}

/// `spherecal fit` on a scan: the bad-input contract, with `parts` in the one stderr line.
/// Bounded by `timeout`, so a hang fails the test instead of the suite.
void expectFitRejected(const fs::path& scan, const std::vector<std::string>& parts,
                       const std::string& prefix = "") {
  const CliResult r = runCommandIn(scan.parent_path(), prefix + "timeout 60 " + shellQuote(SPHERECAL_BIN) +
                                                            " fit " + shellQuote(scan.filename().string()) +
                                                            " --radius 15 --json");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_THAT(r.err, ::testing::StartsWith("spherecal: error: " + scan.filename().string()));
  for (const std::string& p : parts) EXPECT_THAT(r.err, HasSubstr(p));
  EXPECT_TRUE(r.out.empty()) << r.out;
}

const std::string kFields3 = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";

// 1, 2: COUNT values that overflowed an int (2^31), or wrapped a 32-bit read (2^32 + 1 read
// as 1), made the record size wrap so that a short body passed the size check, in every
// encoding: now COUNT is bounded and the arithmetic checked.
TEST_F(CliHostileInput, HugeFieldCountIsRefusedInEveryEncoding) {
  for (const char* count : {"2147483648", "4294967297", "18446744073709551617", "4294967296"}) {
    for (const char* data : {"ascii", "binary", "binary_compressed"}) {
      SCOPED_TRACE(std::string(count) + " " + data);
      const std::string fields = kFields3 + "COUNT 1 " + count + " 1\n";
      const std::string body = std::string(data) == "ascii" ? std::string("1 2 3\n4 5 6\n")
                                                             : std::string(120, '\x01');
      spit(ds_.dir / "bad.pcd", pcd(fields, 10, data, body));
      expectFitRejected(ds_.dir / "bad.pcd", {"COUNT of 'y'", count});
    }
  }
}

// 3: a huge POINTS in an ascii file reserved memory before the body was read (bad_alloc,
// exit 1): now the body's size bounds the point count first.
TEST_F(CliHostileInput, HugePointCountInAsciiIsATruncatedFileNotAnInternalError) {
  spit(ds_.dir / "bad.pcd", pcd(kFields3, 999999999999, "ascii", "1 2 3\n"));
  expectFitRejected(ds_.dir / "bad.pcd", {"POINTS 999999999999"});
  spit(ds_.dir / "bad.pcd", pcd(kFields3, 1000000, "ascii", "1 2 3\n4 5 6\n"));
  expectFitRejected(ds_.dir / "bad.pcd", {"truncated PCD", "1000000 points"});
}

// 4: a 200-byte binary_compressed file declaring millions of points allocated the whole
// decompressed size before the LZF check: now a size the compressed bytes cannot back is
// refused first. Run under a virtual memory limit where the build allows it (ASan reserves
// terabytes of address space, so not there).
TEST_F(CliHostileInput, CompressedBodyCannotDeclareMoreThanItsBytesBack) {
  // 8 double fields x 10M points: 640 MB decompressed, declared by 100 bytes.
  const std::size_t points = 10'000'000;
  const std::string fields = "FIELDS x y z a b c d e\nSIZE 8 8 8 8 8 8 8 8\nTYPE F F F F F F F F\n";
  const std::string body = u32(100) + u32(static_cast<std::uint32_t>(points * 64)) + std::string(100, 'x');
  spit(ds_.dir / "bad.pcd", pcd(fields, points, "binary_compressed", body));
#if SPHERECAL_TEST_ASAN  // ASan reserves terabytes of shadow address space: no ulimit -v
  const std::string limit;
#else
  const std::string limit = "ulimit -v 400000 && ";  // 400 MB: far below what an allocation would need
#endif
  expectFitRejected(ds_.dir / "bad.pcd", {"corrupt PCD", "100 bytes of LZF data cannot hold"}, limit);
}

// 5: a FIFO hung forever in open(); character devices were read until memory ran out. Only
// regular files are inputs, and each kind has a size limit.
TEST_F(CliHostileInput, OnlyRegularFilesAreRead) {
  ASSERT_EQ(::mkfifo((ds_.dir / "fifo").c_str(), 0600), 0);
  expectRejected(ds_.dir, {"fifo", "a FIFO (named pipe), expected a regular file"}, "fifo");
  expectRejected(ds_.dir, {"/dev/zero", "a character device"}, "/dev/zero");
  editManifest("file: poses.csv", "file: fifo");
  expectRejected(ds_.dir, {"fifo", "poses file", "FIFO"});
  editManifest("file: poses.csv", "file: /dev/urandom");
  expectRejected(ds_.dir, {"/dev/urandom", "poses file", "character device"});
  expectFitRejected(ds_.dir / "fifo", {"scan file", "FIFO"});
  spit(ds_.dir / "dataset.yaml", ds_.manifest());
  ds_.setRow(2, "fifo,1,2,3,1,0,0,0");
  expectRejected(ds_.dir, {"fifo", "scan file", "FIFO"});
}

TEST_F(CliHostileInput, OversizedInputsAreRefusedBeforeTheyAreRead) {
  spit(ds_.dir / "big.yaml", ds_.manifest() + "# " + std::string(2 << 20, 'x') + "\n");
  expectRejected(ds_.dir, {"big.yaml", "larger than the 1 MiB limit"}, "big.yaml");
}

// 6: NUL bytes cut numbers, names and messages. Rejected anywhere in text inputs.
TEST_F(CliHostileInput, NulBytesAreRefusedInEveryTextInput) {
  {
    std::vector<std::string> cells = ds_.row(1);
    cells[2] = "3" + std::string(1, '\0') + " 8.63";
    const std::vector<std::string> good = ds_.row(1);
    ds_.setRow(1, ValidDataset::join(cells));
    expectRejected(ds_.dir, {"poses.csv:3: NUL byte in poses file"});
    ds_.setRow(1, ValidDataset::join(good));
  }
  {
    std::vector<std::string> cells = ds_.row(0);
    cells[0] = "scans/000" + std::string(1, '\0') + "x.pcd";
    ds_.setRow(0, ValidDataset::join(cells));
    expectRejected(ds_.dir, {"poses.csv:2: NUL byte"});
  }
  editManifest("file: poses.csv", "file: \"poses.csv\\0garbage\"");
  expectRejected(ds_.dir, {"dataset.yaml:", "poses.file", "NUL character", "'poses.csv\\0garbage'"});
  editManifest("setup:", "\"set\\0up\": eye-to-hand\nsetup:");
  expectRejected(ds_.dir, {"dataset.yaml:2: NUL character in key 'set\\0up'"});
  spit(ds_.dir / "dataset.yaml", ds_.manifest() + "#" + std::string(1, '\0') + "\n");
  expectRejected(ds_.dir, {"dataset.yaml:11: NUL byte in manifest"});
  spit(ds_.dir / "bad.pcd", pcd(kFields3, 2, "ascii", "1 2 3\n4 5" + std::string(1, '\0') + "7 6\n"));
  expectFitRejected(ds_.dir / "bad.pcd", {"NUL byte in the ascii point data"});
}

// 7: absurd but finite numbers went through the solve into .inf residuals and -nan
// standard deviations. Refused at load, with the limit.
TEST_F(CliHostileInput, AbsurdMagnitudesAreRefusedWithTheirLimit) {
  std::vector<std::string> cells = ds_.row(4);
  const std::vector<std::string> good = cells;
  cells[2] = "1e308";
  ds_.setRow(4, ValidDataset::join(cells));
  expectRejected(ds_.dir, {"poses.csv:6: column 'y': '1e308' is outside the plausible range +-1e+06 mm"});
  ds_.setRow(4, ValidDataset::join(good));
  editManifest("units: mm", "units: m");
  spit(ds_.dir / "dataset.yaml", replaceOnce(slurp(ds_.dir / "dataset.yaml"), "radius: 15.0", "radius: 1e308"));
  expectRejected(ds_.dir, {"dataset.yaml: sphere.radius: '1e308' is outside the plausible range +-1000 mm"});
  editManifest("center: [0.0, 0.0, 150.0]", "center: [0.0, -1e9, 150.0]");
  expectRejected(ds_.dir, {"dataset.yaml: sphere.center[1]", "plausible range"});
  spit(ds_.dir / "bad.pcd", pcd(kFields3, 2, "ascii", "1 0 3\n1e30 0 6\n"));
  expectFitRejected(ds_.dir / "bad.pcd", {"point 1", "plausible range"});
}

TEST_F(CliHostileInput, AbsurdAnglesAreRefused) {
  IoTempDir tmp;
  const ValidDataset kuka(tmp.path() / "kuka", PoseConvention::Kuka);
  std::vector<std::string> cells = kuka.row(0);
  cells[5] = "1e300";
  kuka.setRow(0, ValidDataset::join(cells));
  expectRejected(kuka.dir, {"poses.csv:2:", "column 'b'", "plausible range +-3600 deg"});
}

// 8: a binary body under an ascii header reached the solver and failed as "observation 7:
// ...", naming no file. Now the scan is named.
TEST_F(CliHostileInput, BinaryBodyUnderAnAsciiHeaderNamesTheScan) {
  const fs::path scan = ds_.dir / "scans/007.pcd";
  std::string bytes = slurp(scan);
  bytes = replaceOnce(bytes, "DATA binary", "DATA ascii");
  spit(scan, bytes);
  expectRejected(ds_.dir, {"scans/007.pcd"});
}

// 9: a 20 MB value was echoed whole into one stderr line. Quoted input is capped.
TEST_F(CliHostileInput, LongValuesAreQuotedShort) {
  std::vector<std::string> cells = ds_.row(3);
  cells[5] = std::string(20 << 20, '7') + "x";
  ds_.setRow(3, ValidDataset::join(cells));
  const CliResult r = runIn(ds_.dir, "calibrate dataset.yaml -o out.result.yaml --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_LT(r.err.size(), 400u) << r.err.substr(0, 400);
  EXPECT_THAT(r.err, HasSubstr("poses.csv:5: column 'qx': '7777"));
  EXPECT_THAT(r.err, HasSubstr("'... is not a number"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(ds_.dir / "out.result.yaml"));
}

TEST_F(CliHostileInput, NewlinesInValuesDoNotBreakTheOneLine) {
  editManifest("setup: eye-to-hand", "setup: \"eye\\nto\\nhand\"");
  expectRejected(ds_.dir, {"dataset.yaml: setup", "'eye\\nto\\nhand'"});
}

// 10: duplicate keys were taken silently (the first `setup` won); duplicate PCD fields were
// read from two different places by the type check and the decoder.
TEST_F(CliHostileInput, DuplicateKeysAndFieldsAreErrors) {
  spit(ds_.dir / "dataset.yaml", ds_.manifest() + "setup: eye-in-hand\n");
  expectRejected(ds_.dir, {"dataset.yaml:11: duplicate key 'setup'"});
  editManifest("  radius: 15.0\n", "  radius: 15.0\n  radius: 16.0\n");
  expectRejected(ds_.dir, {"dataset.yaml:6: duplicate key 'sphere.radius'"});
  spit(ds_.dir / "bad.pcd", pcd("FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F U\n", 1, "ascii", "1 2 3 4\n"));
  expectFitRejected(ds_.dir / "bad.pcd", {"field 'x' appears twice in FIELDS"});
  // A second YAML document: yaml-cpp read the first only, and the keys after `---` were
  // dropped without a word (found by a spec-conformance review). A leading `---` is one document.
  spit(ds_.dir / "dataset.yaml", ds_.manifest() + "---\nsetup: eye-in-hand\n");
  expectRejected(ds_.dir, {"dataset.yaml: 2 YAML documents (separated by --- or ... lines), expected one"});
  // Keys after a `...` (document end) line were dropped the same way (a hostile-input review:
  // a section_band there was ignored); a `...` that ends the file ends the one document.
  spit(ds_.dir / "dataset.yaml", ds_.manifest() + "...\nsection_band: [0.5, 0.6]\n");
  expectRejected(ds_.dir, {"dataset.yaml: 2 YAML documents (separated by --- or ... lines), expected one"});
  spit(ds_.dir / "dataset.yaml", "%YAML 1.2\n---\n" + ds_.manifest() + "...\n# end\n");
  const CliResult one = runIn(ds_.dir, "calibrate dataset.yaml --quiet --no-loo");
  EXPECT_EQ(one.exit_code, 0) << one.err;
  // A byte order mark before the directive made its line a document of its own ("2 YAML
  // documents"; a review of the readers).
  spit(ds_.dir / "dataset.yaml", "\xEF\xBB\xBF%YAML 1.2\n---\n" + ds_.manifest());
  const CliResult bom = runIn(ds_.dir, "calibrate dataset.yaml --quiet --no-loo");
  EXPECT_EQ(bom.exit_code, 0) << bom.err;
}

// Results are inputs too (verify, apply, report): the same defences.
TEST_F(CliHostileInput, ResultFilesAreReadDefensively) {
  const CliResult ok = runIn(ds_.dir, "calibrate dataset.yaml -o cal.result.yaml --quiet");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const std::string good = slurp(ds_.dir / "cal.result.yaml");
  spit(ds_.dir / "dup.result.yaml", good + "setup: eye-in-hand\n");
  const CliResult dup = runIn(ds_.dir, "verify dup.result.yaml dataset.yaml");
  EXPECT_EQ(dup.exit_code, 2);
  EXPECT_THAT(dup.err, HasSubstr("dup.result.yaml:"));
  EXPECT_THAT(dup.err, HasSubstr("duplicate key 'setup'"));
  ASSERT_EQ(::mkfifo((ds_.dir / "res.fifo").c_str(), 0600), 0);
  const CliResult fifo = runIn(ds_.dir, "verify res.fifo dataset.yaml");
  EXPECT_EQ(fifo.exit_code, 2);
  EXPECT_THAT(fifo.err, HasSubstr("FIFO"));
  // A calibration with a NaN matrix or an absurd translation: verify exited 0 with rms nan
  // (and max 0) and wrote .nan residuals; apply named the result's dataset key, not the file
  // (a hostile-input review). Both now refuse it, naming the file and the key.
  const std::regex row0("matrix: \\[\\[[-0-9.e]+");
  for (const auto& [name, text, key] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"nan.result.yaml", std::regex_replace(good, row0, "matrix: [[.nan", std::regex_constants::format_first_only),
            "transform.matrix has entries that are not finite"},
           {"far.result.yaml", std::regex_replace(good, std::regex("sphere_center: \\[[-0-9.e]+"), "sphere_center: [1e300",
                                                  std::regex_constants::format_first_only),
            "sphere_center is not finite or lies beyond"}}) {
    SCOPED_TRACE(name);
    ASSERT_NE(text, good);
    spit(ds_.dir / name, text);
    for (const std::string& cmd : {"verify " + name + " dataset.yaml -o v.yaml", "apply " + name + " dataset.yaml -o a.pcd"}) {
      const CliResult r = runIn(ds_.dir, cmd);
      EXPECT_EQ(r.exit_code, 2) << cmd;
      EXPECT_THAT(r.err, HasSubstr(name + ": " + key)) << cmd;
    }
    EXPECT_FALSE(fs::exists(ds_.dir / "v.yaml"));
    EXPECT_FALSE(fs::exists(ds_.dir / "a.pcd"));
  }
}

// Usage errors are one short line that says what is wrong: a bound CLI11 printed as a range to
// the largest double (330 characters) and a mistyped command read "A subcommand is required".
TEST(CliUsage, ErrorsSayTheBoundAndTheUnknownCommand) {
  const fs::path here = fs::current_path();
  const CliResult bound = runIn(here, "simulate --preset paper -o x --calibrate -1");
  EXPECT_EQ(bound.exit_code, 2);
  EXPECT_EQ(bound.err, "spherecal: usage error: --calibrate: must be >= 0, got '-1' (see --help)\n");
  const CliResult word = runIn(here, "simulate --preset paper -o x --calibrate many");
  EXPECT_EQ(word.exit_code, 2);
  EXPECT_THAT(word.err, HasSubstr("--calibrate: 'many' is not a number"));
  // `-o ''`: calibrate and verify exited 0 and wrote nothing (a hostile-input review).
  for (const char* cmd : {"calibrate dataset.yaml -o ''", "verify r.yaml dataset.yaml -o ''", "apply r.yaml dataset.yaml -o ''",
                          "batch . -o ''"}) {
    const CliResult empty = runIn(here, cmd);
    EXPECT_EQ(empty.exit_code, 2) << cmd;
    EXPECT_EQ(empty.err, "spherecal: usage error: --output: an empty path (see --help)\n") << cmd;
  }
  const CliResult unknown = runIn(here, "calibrat dataset.yaml");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_THAT(unknown.err, HasSubstr("spherecal: usage error: unknown command 'calibrat' (commands: calibrate, "));
  EXPECT_EQ(std::count(unknown.err.begin(), unknown.err.end(), '\n'), 1) << unknown.err;
  EXPECT_FALSE(fs::exists(here / "x"));
  // A negative seed wrapped to 2^64 - 5 and a NaN receiver was ignored; both wrote a dataset.
  for (const auto& [option, words] : std::vector<std::pair<std::string, std::string>>{
           {"--seed -5", "--seed: must be a whole number in [0, 18446744073709551615], got '-5'"},
           {"--seed 18446744073709551616", "--seed: must be a whole number in [0, 18446744073709551615]"},
           {"--receiver 0,nan", "receiver (y, z) must be finite"}}) {
    SCOPED_TRACE(option);
    const CliResult r = runIn(here, "simulate --preset paper -o x " + option);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_THAT(r.err, HasSubstr(words));
  }
  EXPECT_FALSE(fs::exists(here / "x"));
}

}  // namespace
}  // namespace spherecal
