// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: the dataset manifest (YAML), with a valid poses CSV beside it. Whatever
// the manifest says, loadDataset returns a valid dataset or throws a spherecal::Error.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace spherecal;
  const auto& dir = fuzz::scratchDir();
  static const bool ready = [&] {
    fuzz::writeFile(dir / "poses.csv",
                    "scan,x,y,z,qw,qx,qy,qz\nscans/000.pcd,100,0,0,1,0,0,0\nscans/001.pcd,0,100,0,0,1,0,0\n");
    return true;
  }();
  (void)ready;
  const auto manifest = dir / "dataset.yaml";
  fuzz::writeFile(manifest, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const Dataset ds = loadDataset(manifest);
    if (!(ds.sphere_radius > 0 && ds.sphere_radius <= kMaxSphereRadiusMm) || ds.samples.empty())
      fuzz::contractBroken("accepted an invalid dataset", std::to_string(ds.sphere_radius));
    if (ds.sphere_center && !ds.sphere_center->allFinite()) fuzz::contractBroken("non-finite centre", "");
  } catch (const Error& e) {
    // The message names the manifest, or the poses file it points to (any path): ":" at least.
    fuzz::checkMessage(e.what(), ":");
  }
  return 0;
}
