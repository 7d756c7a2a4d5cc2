// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// YAML input files (manifest, result), private to io: read defensively, parsed, and checked
// for what yaml-cpp lets through: duplicate keys (it keeps the first silently), NUL
// characters inside scalars (a "\0" escape), and trees too large to walk.
#include <cstdint>
#include <filesystem>
#include <string>

#include <yaml-cpp/yaml.h>

namespace spherecal::detail {

/// Reads `path` (readInputFile: regular file, at most `max_bytes`, no NUL byte), parses it
/// and checks the tree. \throws IoError, InvalidInput naming the file and line or key.
YAML::Node loadYamlInput(const std::filesystem::path& path, const std::string& what,
                         std::uintmax_t max_bytes);

/// Parses `text` (already read) and checks the tree; `shown` names it in messages.
YAML::Node parseYamlInput(const std::string& text, const std::string& shown);

}  // namespace spherecal::detail
