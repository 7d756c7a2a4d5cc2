// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Reading input files defensively, and the plausible ranges of input values
/// (docs/formats.md, "Limits"). Every reader in io goes through readInputFile, so that no
/// input can block (a FIFO), never end (/dev/zero) or make spherecal allocate more than
/// the file's own size.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace spherecal {

/// Upper bounds on input file sizes. Real ones are far smaller: a manifest is a few hundred
/// bytes, a poses CSV of 10,000 poses under 2 MB, an 8,000-point ascii profile under 1 MB.
inline constexpr std::uintmax_t kMaxManifestBytes = std::uintmax_t{1} << 20;   ///< 1 MiB
inline constexpr std::uintmax_t kMaxPosesBytes = std::uintmax_t{64} << 20;    ///< 64 MiB
inline constexpr std::uintmax_t kMaxScanBytes = std::uintmax_t{256} << 20;     ///< 256 MiB
inline constexpr std::uintmax_t kMaxResultBytes = std::uintmax_t{64} << 20;    ///< 64 MiB

/// Plausible magnitudes, in mm after the manifest's units are applied: a robot pose
/// translation, a sphere centre, a profile point coordinate (1 km; anything larger is a
/// unit mistake or garbage, and squares of it overflow the solver's sums).
inline constexpr double kMaxLengthMm = 1e6;
/// Sphere radius: certified spheres are 5-100 mm; 1 m leaves room for unusual cells.
inline constexpr double kMaxSphereRadiusMm = 1000.0;
/// Euler angles in degrees (ten turns), and UR rotation vectors in radians (the same).
inline constexpr double kMaxAngleDeg = 3600.0;
inline constexpr double kMaxRotationVectorRad = 62.8318530717958648;

enum class InputText : bool { No = false, Yes = true };

/// The whole of an input file. It must exist and be a regular file (a FIFO, device or
/// directory is refused before it is opened) of at most `max_bytes`; a text file
/// (`text == Yes`) must hold no NUL byte. `what` names the file's role in messages
/// ("manifest", "poses file", "scan").
/// \throws IoError (missing, unreadable, not a regular file), InvalidInput (too large, NUL);
/// messages start with the path as given.
std::string readInputFile(const std::filesystem::path& path, const std::string& what,
                          std::uintmax_t max_bytes, InputText text);

/// \throws InvalidInput "SHOWN:LINE: NUL byte in WHAT" when `text` holds a NUL byte.
void rejectNul(std::string_view text, const std::string& shown, const std::string& what);

/// Checked arithmetic on sizes declared by files: false when the result would overflow.
bool checkedMultiply(std::size_t a, std::size_t b, std::size_t& out);
bool checkedAdd(std::size_t a, std::size_t b, std::size_t& out);

}  // namespace spherecal
