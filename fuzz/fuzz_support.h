// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared by the libFuzzer targets: a scratch folder in memory (/dev/shm when there) for the
// readers that take paths, and the error contract every reader must keep on any input:
// a spherecal::Error (never another exception, a crash or a hang) whose message is one
// line, short, and names the file.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "spherecal/error.h"

namespace spherecal::fuzz {

inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("spherecal-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void writeFile(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

[[noreturn]] inline void contractBroken(const char* what, const std::string& message) {
  std::fprintf(stderr, "error contract broken: %s\nmessage (%zu bytes): %.3000s\n", what, message.size(),
               message.c_str());
  std::abort();
}

/// The message of an input error: one line, at most `max_chars`, mentioning `names` (the
/// path of one of the files the reader was given).
inline void checkMessage(const std::string& message, std::string_view names, std::size_t max_chars = 1500) {
  if (message.empty()) contractBroken("empty message", message);
  if (message.find('\n') != std::string::npos || message.find('\r') != std::string::npos)
    contractBroken("message is not one line", message);
  if (message.size() > max_chars) contractBroken("message too long", message);
  if (!names.empty() && message.find(names) == std::string::npos) contractBroken("message names no file", message);
}

}  // namespace spherecal::fuzz
