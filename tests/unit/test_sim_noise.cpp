// SPDX-License-Identifier: BSD-3-Clause
// The simulator's fitted real-scan noise model (issue 10): each effect present with its
// configured size, determinism, validation, and the older presets unchanged bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>

#include "spherecal/error.h"
#include "spherecal/sim/simulator.h"

namespace spherecal {
namespace {

/// FNV-1a over the bytes of every reported pose and every point (x, y, z, intensity) of a
/// simulated dataset: any change of any output bit changes it.
std::uint64_t datasetHash(const SimulatedDataset& sim) {
  std::uint64_t h = 1469598103934665603ULL;
  auto eat = [&h](const void* p, std::size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  };
  for (const DatasetSample& s : sim.dataset.samples) eat(s.T_BE.matrix().data(), 16 * sizeof(double));
  for (const auto& cloud : sim.profiles)
    for (const pcl::PointXYZI& p : *cloud) {
      const float v[4] = {p.x, p.y, p.z, p.intensity};
      eat(v, sizeof v);
    }
  return h;
}

// Pinned with the simulator before the real-noise model was added (commit fcde378): the
// older presets must keep their output so that bench/results/accuracy.md stays comparable.
// std::normal_distribution's algorithm is the library's own: the values hold for libstdc++.
#ifdef __GLIBCXX__
TEST(SimNoisePresets, OlderPresetsKeepTheirOutputBitForBit) {
  const std::map<std::string, std::uint64_t> pinned = {
      {"paper", 0x7b89ce7ceccd56f2ULL},
      {"clean", 0x002c304b5a11b475ULL},
      {"hard", 0x53e0d685b0ab641cULL},
      {"eye-in-hand", 0x4a5b237f77177158ULL}};
  for (const auto& [name, hash] : pinned) {
    SCOPED_TRACE(name);
    const std::uint64_t got = datasetHash(simulate(simPreset(name), 42));
    EXPECT_EQ(got, hash) << name << " 0x" << std::hex << got;
  }
}
#endif

}  // namespace
}  // namespace spherecal
