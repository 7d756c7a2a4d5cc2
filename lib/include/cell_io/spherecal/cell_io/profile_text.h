// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Laser profiles as text: OpenCV FileStorage (YAML or JSON, a flat list, a list of
/// points or an opencv-matrix) and delimited columns (CSV/TXT, any delimiter, header or not,
/// optional label and intensity columns). One grammar per format, reader and writer.
///
/// \code
///   using namespace spherecal::cell_io;
///   ProfileText p = readProfileText("p1.yml", {});   // OpenCV, key "profile", [x, y, z, ...]
///   ColumnsOptions c;  c.columns = {"x", "z", "label"};
///   ProfileText q = readProfileText("16_1.csv", {ProfileTextFormat::Columns, {}, c});
/// \endcode
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "spherecal/cell_io/text_input.h"

namespace spherecal::cell_io {

/// Points of one profile, in the file's length unit; NaN where the file marks an invalid
/// point (nan, .nan). Vectors are empty when the file has no such column.
struct ProfileText {
  std::vector<double> x, y, z;   ///< y empty when the file has only x, z
  std::vector<double> intensity;
  std::vector<long> label;
  std::vector<int> line;         ///< 1-based line of each point in the file (for messages)
  std::size_t size() const { return x.size(); }
};

enum class ProfileTextFormat { Auto, OpenCv, Columns };
/// "auto", "opencv", "csv" (alias "columns"). \throws InvalidInput naming `what`.
ProfileTextFormat parseProfileTextFormat(const std::string& name, const std::string& what);
/// .yml, .yaml, .json: OpenCv; .csv, .txt, .xyz, .asc: Columns; else nullopt.
std::optional<ProfileTextFormat> profileTextFormatFromPath(const std::filesystem::path& path);

struct OpenCvOptions {
  /// The node holding the points; empty: "profile", else the only numeric list or matrix.
  std::string key;
  /// Meaning of each point's values for a flat list or 1-channel matrix row: {"x","y","z"}
  /// (default for 3 values) or {"x","z"} (default for 2); names as in ColumnsOptions.
  std::vector<std::string> fields;
  std::string key_name = "key";  ///< how messages name `key` (the CLI: its option)
  std::string fields_name = "fields";  ///< how messages name `fields` (the CLI: its option)
};

struct ColumnsOptions {
  /// One name per column: x, y, z, label, intensity, or "-" to skip. Empty: from the header
  /// row (same names, case-insensitive; i, class also accepted), or for a headerless file
  /// with exactly 2 columns x, z. Three or more headerless columns must be named (x,y,z and
  /// x,z,label are both common: guessing would be silent corruption).
  std::vector<std::string> columns;
  std::optional<Delimiter> delimiter;  ///< none: detected from the first data line
  std::string columns_name = "columns";  ///< how messages name `columns` (the CLI: its option)
};

struct ProfileTextOptions {
  ProfileTextFormat format = ProfileTextFormat::Auto;
  OpenCvOptions opencv;
  ColumnsOptions columns;
};

/// Parsers of a whole file's text; `shown` names the file in messages (`shown:line: ...`).
/// \throws InvalidInput for anything malformed, infinite or absurd (|value| > kMaxAbsLength),
/// rows of the wrong length, no x or z, or no point at all.
ProfileText parseOpenCvProfile(const std::string& text, const std::string& shown, const OpenCvOptions& options);
ProfileText parseColumnsProfile(const std::string& text, const std::string& shown, const ColumnsOptions& options);

/// Read (readInputText's checks) and parse; Auto picks the format from the extension.
ProfileText readProfileText(const std::filesystem::path& path, const ProfileTextOptions& options);

/// OpenCV FileStorage YAML (`%YAML:1.0`, key: [x, y, z, ...] as the HandEyeSync sets) or
/// JSON ({"key": [...]}); y is written as 0 when the profile has none.
std::string formatOpenCvProfile(const ProfileText& profile, const std::string& key, bool json);
/// Delimited columns with a header row naming `columns` (names as in ColumnsOptions, no "-").
std::string formatColumnsProfile(const ProfileText& profile, const std::vector<std::string>& columns,
                                 char delimiter = ',');

}  // namespace spherecal::cell_io
