// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target: the vendor formats `spherecal import` reads. The first byte picks the
// parser (Fanuc TP .ls, ABB RAPID, KUKA .dat, pose CSV in a convention, OpenCV FileStorage
// YAML/JSON profile, delimited-column profile with or without named columns); the rest is
// the file's text. Accepted positions must be plausible rigid motions; accepted profiles
// must have one value per point in every column, within the documented range.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "spherecal/io/poses.h"
#include "spherecal/cell_io/profile_text.h"
#include "spherecal/cell_io/robot_program.h"
#include "spherecal/cell_io/text_input.h"

namespace {

using namespace spherecal;
using namespace spherecal::cell_io;

void checkTargets(const std::vector<RobotTarget>& targets) {
  for (const RobotTarget& t : targets) {
    if (!t.position.allFinite() || t.position.cwiseAbs().maxCoeff() > kMaxAbsLength)
      fuzz::contractBroken("accepted an implausible position", t.name);
    const Eigen::Isometry3d pose = t.pose();  // may throw InvalidInput (bad rotation values)
    const Eigen::Matrix3d r = pose.linear();
    if (!pose.matrix().allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9)
      fuzz::contractBroken("accepted a rotation that is not one", t.name);
  }
}

void checkProfile(const ProfileText& p) {
  const std::size_t n = p.size();
  if (n == 0) fuzz::contractBroken("accepted an empty profile", "");
  if (p.z.size() != n || (!p.y.empty() && p.y.size() != n) || (!p.intensity.empty() && p.intensity.size() != n) ||
      (!p.label.empty() && p.label.size() != n))
    fuzz::contractBroken("columns of different lengths", std::to_string(n));
  for (std::size_t i = 0; i < n; ++i)
    if (std::abs(p.x[i]) > kMaxAbsLength || std::abs(p.z[i]) > kMaxAbsLength)  // NaN allowed (invalid point)
      fuzz::contractBroken("accepted an implausible point", std::to_string(i));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::string shown = "fuzz.in";
  const auto conventions = allPoseConventions();
  try {
    switch (data[0] % 8) {
      case 0: checkTargets(parseFanucLs(text, shown)); break;
      case 1: checkTargets(parseAbbRapid(text, shown)); break;
      case 2: checkTargets(parseKukaDat(text, shown)); break;
      case 3: checkTargets(parsePoseCsv(text, shown, conventions[(data[0] / 8) % conventions.size()])); break;
      case 4: checkProfile(parseOpenCvProfile(text, shown, {})); break;
      case 5: checkProfile(parseOpenCvProfile(text, shown, {"", {"x", "z"}})); break;
      case 6: checkProfile(parseColumnsProfile(text, shown, {})); break;
      default: checkProfile(parseColumnsProfile(text, shown, {{"x", "z", "label"}, std::nullopt})); break;
    }
  } catch (const Error& e) {
    fuzz::checkMessage(e.what(), shown);
  }
  return 0;
}
