// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/calibration/option_flags.h"

namespace spherecal {

const char* calibrateOptionFlag(const std::string& field) {
  return field == "robot_sigma"       ? "--robot-sigma"
         : field == "outlier_gate"    ? "--gate"
         : field == "max_robot_sigma" ? "--max-robot-sigma"
         : field == "estimate_robot_rotation" ? "--estimate-robot-rotation"
                                      : nullptr;
}

}  // namespace spherecal
