// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: the poses CSV in every robot convention. The first byte picks the
// convention and the units; the rest is the CSV. Every accepted pose must be a finite rigid
// motion within the plausible range.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/poses.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace spherecal;
  if (size < 1) return 0;
  const auto conventions = allPoseConventions();
  const PoseConvention convention = conventions[data[0] % conventions.size()];
  const bool metres = (data[0] / conventions.size()) % 2 == 1;
  const auto& dir = fuzz::scratchDir();
  fuzz::writeFile(dir / "dataset.yaml", "spherecal_dataset: 1\nsetup: eye-in-hand\nunits: " +
                                            std::string(metres ? "m" : "mm") +
                                            "\nsphere: {radius: 0.015}\ncenter_side: auto\n"
                                            "poses: {file: poses.csv, convention: " + toString(convention) + "}\n");
  fuzz::writeFile(dir / "poses.csv", std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  try {
    const Dataset ds = loadDataset(dir / "dataset.yaml");
    for (const DatasetSample& s : ds.samples) {
      const Eigen::Matrix3d r = s.T_BE.linear();
      if (!s.T_BE.matrix().allFinite() || s.T_BE.translation().cwiseAbs().maxCoeff() > kMaxLengthMm ||
          (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 || r.determinant() < 0)
        fuzz::contractBroken("accepted a pose that is not a plausible rigid motion", s.scan);
      if (s.scan.empty()) fuzz::contractBroken("accepted an empty scan name", "");
    }
  } catch (const Error& e) {
    fuzz::checkMessage(e.what(), "poses.csv");
  }
  return 0;
}
