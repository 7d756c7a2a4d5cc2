// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Atomic file replacement: write to a temporary file beside the target, fsync, rename.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>
#include <utility>

namespace spherecal {

/// Write `content` to `path` atomically: readers see the old file or the whole new one,
/// never a partial one, whatever happens to the process. \throws IoError.
void writeFileAtomic(const std::filesystem::path& path, const std::string& content);

/// Throws IoError naming `path` when it exists and is not a regular file (or a link to one):
/// a folder, a FIFO, a device, a socket. replaceFileAtomic checks it; a command with several
/// outputs checks each before writing the first.
void requireReplaceableFile(const std::filesystem::path& path);

/// A command's input files, each with what it is ("the manifest", "the scan scans/003.pcd").
using NamedInputs = std::vector<std::pair<std::string, std::filesystem::path>>;
/// Refuses (InvalidInput, before anything is written) an `output` of `option` that is one of
/// `inputs` (the same file, under any spelling or link): `-o dataset.yaml` replaced the
/// manifest with the result. An empty output or one that does not exist yet passes.
void refuseInputAsOutput(const std::string& option, const std::string& output, const NamedInputs& inputs);

/// The hidden prefix of `path`'s temporaries, ".NAME.tmp."; each temporary adds "PID.N" (at
/// most 21 bytes). A NAME too long for both within a file name's 255 bytes is cut, and a hash
/// of the whole NAME keeps the prefix its own: a legal name of 229-255 bytes could not be
/// written, its temporary being too long. The batch's stale-temporary cleanup matches these.
std::string temporaryPrefix(const std::filesystem::path& path);
/// A fresh temporary beside `path`: temporaryPrefix(path) + "PID.N", unique per process and
/// call; a leftover (after SIGKILL) never carries the final name.
std::filesystem::path temporaryBeside(const std::filesystem::path& path);

/// Same, for writers that need a file name (e.g. PCL's writers): `write(tmp_path)` must
/// create tmp_path; it is renamed over `path` on success and removed on failure.
void replaceFileAtomic(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path&)>& write);

/// A new empty folder beside `target` (`.NAME.TAG-XXXXXX`), for a whole folder written and then
/// renamed into place, with the mode a plain mkdir gives under the process's umask (mkdtemp's
/// 0700 would become the output's). \throws IoError naming `target`.
std::filesystem::path makeTemporaryFolderBeside(const std::filesystem::path& target, const std::string& tag);

}  // namespace spherecal
