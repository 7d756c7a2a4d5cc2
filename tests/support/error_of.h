// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The message of the spherecal::InvalidInput a call throws, and the field of the
// InvalidOption, for table-driven bad-input tests.
#include <string>

#include "spherecal/error.h"

namespace spherecal::test {

/// The what() of the InvalidInput that `f()` throws; "" when it throws none.
template <typename F>
std::string invalidInputOf(F f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

/// The field() of the InvalidOption that `f()` throws, checked to appear in its what() (the
/// message names the option too); "(accepted)" when it throws none.
template <typename F>
std::string optionFieldOf(F f) {
  try {
    f();
  } catch (const InvalidOption& e) {
    if (std::string(e.what()).find(e.field()) == std::string::npos)
      return "message '" + std::string(e.what()) + "' does not name " + e.field();
    return e.field();
  }
  return "(accepted)";
}

}  // namespace spherecal::test
