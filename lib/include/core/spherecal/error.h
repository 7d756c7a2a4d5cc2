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

/// `message` with its control characters (newline, NUL, escape, ...) written as \n, \0,
/// \xNN and nothing cut: what every spherecal exception's what() holds, so that a message
/// is one line even when it names a path or a value that carries a newline.
std::string oneLineMessage(std::string_view message);

/// Base of every spherecal exception. The message is made one line on construction
/// (oneLineMessage), whatever text went into it.
class Error : public std::runtime_error {
public:
  explicit Error(const std::string& what) : std::runtime_error(oneLineMessage(what)) {}
  explicit Error(const char* what) : std::runtime_error(oneLineMessage(what)) {}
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
