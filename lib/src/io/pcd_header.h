// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Private to io: the PCD header (profile.cpp's reader): its fields, sizes and where the
/// body starts, parsed and checked against the body's length before anything is decoded.
#include <cstddef>
#include <string>
#include <vector>

namespace spherecal {
namespace pcd_detail {

struct PcdField {
  std::string name;
  std::size_t size = 0;
  char type = 0;
  std::size_t count = 1;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t width = 0, height = 1, points = 0;
  std::string data;       ///< ascii | binary | binary_compressed
  std::size_t data_offset = 0;  ///< first byte after the DATA line
  std::size_t record = 0;  ///< bytes per point record (binary), checked against overflow
  std::size_t compressed_record = 0;  ///< the same without the `_` padding (binary_compressed)
  std::size_t values = 0;  ///< values per point (ascii tokens)
  /// The field called `name` (one with COUNT 0 has no values: none).
  const PcdField* field(const std::string& name) const {
    for (const PcdField& f : fields)
      if (f.name == name && f.count > 0) return &f;
    return nullptr;
  }
};

/// Parse and check the header. `shown` is the path as given, for messages.
/// \throws InvalidInput naming `shown` (not a PCD, malformed header, limits).
PcdHeader parseHeader(const std::string& bytes, const std::string& shown);

/// Is the body as long as the header says? (PCL may read past the end or garbage.)
/// \throws InvalidInput naming `shown` (truncated or corrupt).
void checkBody(const PcdHeader& h, const std::string& bytes, const std::string& shown);

/// The field names, space-separated, for messages.
std::string fieldList(const PcdHeader& h);  ///< the FIELDS names, escaped and capped (escapeInput)

}  // namespace pcd_detail
}  // namespace spherecal
