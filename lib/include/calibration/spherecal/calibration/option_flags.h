// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The command-line spelling of calibrate's options, for error messages that name the
/// option as the user typed it (the CLI and the Python module share it).
#include <string>

namespace spherecal {

/// `--robot-sigma` for InvalidOption::field() "robot_sigma", etc.; nullptr for a field that
/// has no flag of its own.
const char* calibrateOptionFlag(const std::string& field);

}  // namespace spherecal
