// SPDX-License-Identifier: BSD-3-Clause
// ArcTrim on pcl::PointXYZRGB without PCL_NO_PRECOMPILE: must not compile (CMakeLists.txt).
#include <pcl/point_types.h>

#include <spherecal/filters/arc_trim.h>

int main() {
  spherecal::ArcTrim<pcl::PointXYZRGB> trim;
  return trim.getKeepOrganized() ? 1 : 0;
}
