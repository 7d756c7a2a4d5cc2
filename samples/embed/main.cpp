// SPDX-License-Identifier: BSD-3-Clause
// Embedding spherecal: calibrate a dataset and bring its first profile into the robot frame.
#include <iostream>

#include <spherecal/calibration/calibrate.h>
#include <spherecal/error.h>
#include <spherecal/io/dataset.h>
#include <spherecal/io/result.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: embed_example MANIFEST\n";
    return 2;
  }
  try {
    const spherecal::Dataset dataset = spherecal::loadDataset(argv[1]);
    spherecal::CalibrationOptions options;  // method: best
    const spherecal::CalibrationResult result = spherecal::calibrate(dataset, options);
    // best gives a rigid motion (an affine map only with model rigid+scale or affine).
    const spherecal::ScannerTransform& T = result.transform;
    std::cout << "spherecal " << spherecal::version() << ": " << dataset.samples.size()
              << " samples, calibrate rms " << result.calibrate.rms << " mm\n"
              << "T (scanner -> " << (dataset.setup == spherecal::Setup::EyeToHand ? "base" : "flange")
              << ", " << spherecal::toString(T.kind()) << "):\n"
              << T.matrix() << '\n';
    if (T.isRigid())
      std::cout << "rotation angle " << Eigen::AngleAxisd(T.isometry().linear()).angle() << " rad\n";
  } catch (const spherecal::Error& e) {
    std::cerr << "embed_example: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
