// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The message of the spherecal::InvalidInput a call throws, for table-driven bad-input tests.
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

}  // namespace spherecal::test
