// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the planning room: what cell.cpp (validation, formatCell) and cell_reader.cpp
// (loadCell) share.
#include <string>

#include "spherecal/planning/cell.h"

namespace spherecal::detail {

/// The program's rotation convention (the numbers of `tool` / `user_frame`, as import's --tool).
PoseConvention cellProgramConvention(const std::string& program);

}  // namespace spherecal::detail
