// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Exceptions thrown at the library boundary. Messages name the file, the row or key,
/// and what was wrong: `poses.csv:14: quaternion norm 0.93, expected 1`.
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "spherecal/text.h"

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

/// An option (a field of an options struct) is out of range. field() names the field as the
/// struct spells it ("robot_sigma", "final_tuning"), so that a front end can name the option
/// in its own spelling (the CLI's --robot-sigma) without reading the message.
class InvalidOption : public InvalidInput {
public:
  InvalidOption(std::string field, const std::string& what) : InvalidInput(what), field_(std::move(field)) {}
  const std::string& field() const noexcept { return field_; }

private:
  std::string field_;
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

/// At most this many characters of an input value are quoted in a message.
inline constexpr std::size_t kMaxQuotedChars = 80;

/// `text` as it goes into a message: in single quotes, control characters (newline, NUL,
/// escape, ...) written as \n, \0, \xNN, and cut after kMaxQuotedChars characters with
/// "..." so that a message stays one short line whatever the input holds.
std::string quoteInput(std::string_view text);

/// The same without the quotes, for text that is not a value but may carry input (a parser's
/// own message that echoes what it choked on): escaped and capped at `max_chars`.
std::string escapeInput(std::string_view text, std::size_t max_chars = 4 * kMaxQuotedChars);

/// A number as messages show it: 6 significant digits (%.6g), "1e+06", "nan", "inf".
std::string messageNumber(double value);

}  // namespace spherecal

/// Checks an internal invariant; a failure is a bug in spherecal, not bad input.
#define SPHERECAL_ASSERT(cond)                                                          \
  do {                                                                                  \
    if (!(cond))                                                                        \
      throw std::logic_error(std::string("spherecal internal error: ") + #cond + " at " + \
                             __FILE__ + ":" + std::to_string(__LINE__));                \
  } while (0)
