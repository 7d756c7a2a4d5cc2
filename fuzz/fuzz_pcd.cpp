// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: PCD profiles in every encoding (parseProfile on the raw bytes). On
// success the profile must hold only finite, plausible points, no more than the file has.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/profile.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace spherecal;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const Profile p = parseProfile(bytes, "fuzz.pcd", 1.0);
    if (!p.cloud || p.cloud->empty()) fuzz::contractBroken("accepted an empty profile", "");
    if (p.cloud->size() + p.skipped_nan != p.points_in_file)
      fuzz::contractBroken("points lost or invented", std::to_string(p.cloud->size()));
    for (const auto& q : p.cloud->points)
      if (!std::isfinite(q.x) || !std::isfinite(q.z) || std::abs(q.x) > kMaxLengthMm || std::abs(q.z) > kMaxLengthMm)
        fuzz::contractBroken("accepted a non-finite or implausible point", "");
  } catch (const Error& e) {
    fuzz::checkMessage(e.what(), "fuzz.pcd");
  }
  return 0;
}
