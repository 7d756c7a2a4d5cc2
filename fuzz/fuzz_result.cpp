// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: the calibration result YAML (read by verify, apply, report). An accepted
// result must survive a write/read round trip unchanged (formats.md: numbers round-trip bit
// for bit, strings are quoted when YAML would read them as something else). The first write
// may normalise a text value's bytes that are not UTF-8 (each becomes \xNN, read back as
// U+00NN); what it wrote must then read back and write again unchanged.
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "spherecal/io/result.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace spherecal;
  const auto& dir = fuzz::scratchDir();
  const auto path = dir / "fuzz.result.yaml";
  fuzz::writeFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  CalibrationResult r;
  try {
    r = readResult(path);
  } catch (const Error& e) {
    fuzz::checkMessage(e.what(), "fuzz.result.yaml");
    return 0;
  }
  const auto again = dir / "again.result.yaml";
  std::string once = resultToYaml(r);
  try {
    fuzz::writeFile(again, once);
    once = resultToYaml(readResult(again));  // normalised: UTF-8 throughout
    fuzz::writeFile(again, once);
    const std::string twice = resultToYaml(readResult(again));
    if (twice != once) fuzz::contractBroken("result changed in a write/read round trip", once + "\n---\n" + twice);
  } catch (const Error& e) {
    fuzz::contractBroken("a result we wrote does not read back", e.what());
  }
  return 0;
}
