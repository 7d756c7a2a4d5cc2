// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Exceptions thrown at the library boundary. Messages name the file, the row or key,
/// and what was wrong: `poses.csv:14: quaternion norm 0.93, expected 1`.
#include <stdexcept>
#include <string>

namespace spherecal {

/// Base of every spherecal exception.
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// The input (file content, argument, option) is malformed or out of range.
class InvalidInput : public Error {
public:
  using Error::Error;
};

/// The input is well formed but carries too little information for the requested job
/// (too few samples, degenerate poses, collinear points, ...).
class DegenerateData : public Error {
public:
  using Error::Error;
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error {
public:
  using Error::Error;
};

}  // namespace spherecal

/// Checks an internal invariant; a failure is a bug in spherecal, not bad input.
#define SPHERECAL_ASSERT(cond)                                                          \
  do {                                                                                  \
    if (!(cond))                                                                        \
      throw std::logic_error(std::string("spherecal internal error: ") + #cond + " at " + \
                             __FILE__ + ":" + std::to_string(__LINE__));                \
  } while (0)
