// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Atomic file replacement: write to a temporary file beside the target, fsync, rename.
#include <filesystem>
#include <functional>
#include <string>

namespace spherecal {

/// Write `content` to `path` atomically: readers see the old file or the whole new one,
/// never a partial one, whatever happens to the process. \throws IoError.
void writeFileAtomic(const std::filesystem::path& path, const std::string& content);

/// The hidden prefix of `path`'s temporaries, ".NAME.tmp."; each temporary adds "PID.N" (at
/// most 21 bytes). A NAME too long for both within a file name's 255 bytes is cut, and a hash
/// of the whole NAME keeps the prefix its own: a legal name of 229-255 bytes could not be
/// written, its temporary being too long. The batch's stale-temporary cleanup matches these.
std::string temporaryPrefix(const std::filesystem::path& path);

/// Same, for writers that need a file name (e.g. PCL's writers): `write(tmp_path)` must
/// create tmp_path; it is renamed over `path` on success and removed on failure.
void replaceFileAtomic(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path&)>& write);

/// A new empty folder beside `target` (`.NAME.TAG-XXXXXX`), for a whole folder written and then
/// renamed into place, with the mode a plain mkdir gives under the process's umask (mkdtemp's
/// 0700 would become the output's). \throws IoError naming `target`.
std::filesystem::path makeTemporaryFolderBeside(const std::filesystem::path& target, const std::string& tag);

}  // namespace spherecal
