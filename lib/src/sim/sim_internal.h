// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the sim room: what the simulator's files share (simulator.cpp: poses, profiles,
// datasets; sim_config.cpp: presets and their validation).
#include "spherecal/sim/simulator.h"

namespace spherecal::detail {

/// Degrees to radians (defined in simulator.cpp).
double rad(double deg);

/// Throws InvalidInput naming the first setting of `c` out of its range.
void validateSimConfig(const SimConfig& c);

}  // namespace spherecal::detail
