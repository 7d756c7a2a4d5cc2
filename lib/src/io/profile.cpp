// SPDX-License-Identifier: BSD-3-Clause
// PCD profiles (formats.md, "Scans"). The file is read once; the header is parsed and
// checked (pcd_header.cpp) and the body decoded here from the same bytes (ascii, binary, and
// binary_compressed through the LZF decoder of io/lzf.h), so that a bad file gives one precise
// InvalidInput naming the file (and line), and a good one costs one read: PCL's reader
// would read the file a second time (mmap) and re-parse the header, about a third of the
// load time in batch runs (bench/README.md).
#include "spherecal/io/profile.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <vector>

#include "pcd_header.h"
#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/lzf.h"
#include "spherecal/io/pcd_writer.h"

namespace spherecal {

using pcd_detail::PcdField;
using pcd_detail::PcdHeader;
using pcd_detail::checkBody;
using pcd_detail::fieldList;
using pcd_detail::parseHeader;

namespace {

namespace fs = std::filesystem;

// Neither reading nor writing goes through PCL's io library (io/pcd_writer.h writes the bytes
// its PCDWriter would), so nothing is printed through pcl::console, and the executable does
// not load libpcl_io and the VTK libraries it needs.

using PointVector = decltype(pcl::PointCloud<pcl::PointXYZI>::points);

/// One element of a PCD field, as its TYPE (F, I, U) and SIZE say.
double readTyped(const char* p, char type, std::size_t size) {
  switch (type) {
    case 'F':
      if (size == 4) { float v; std::memcpy(&v, p, 4); return v; }
      if (size == 8) { double v; std::memcpy(&v, p, 8); return v; }
      break;
    case 'I':
      if (size == 1) { std::int8_t v; std::memcpy(&v, p, 1); return v; }
      if (size == 2) { std::int16_t v; std::memcpy(&v, p, 2); return v; }
      if (size == 4) { std::int32_t v; std::memcpy(&v, p, 4); return v; }
      if (size == 8) { std::int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      break;
    case 'U':
      if (size == 1) { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
      if (size == 2) { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
      if (size == 4) { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
      if (size == 8) { std::uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      break;
    default: break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

/// The fields a profile needs: index into header.fields, or -1.
struct Wanted {
  int x = -1, y = -1, z = -1, intensity = -1;
  bool keep_y = false;  ///< a 3D cloud (loadCloud); a profile's y is ignored
};

Wanted wantedFields(const PcdHeader& h) {
  Wanted w;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const std::string& name = h.fields[i].name;
    if (h.fields[i].count == 0) continue;  // no values (PcdHeader::field)
    if (name == "x") w.x = static_cast<int>(i);
    if (name == "y") w.y = static_cast<int>(i);
    if (name == "z") w.z = static_cast<int>(i);
    if (name == "intensity") w.intensity = static_cast<int>(i);
  }
  return w;
}

/// The refusal of a point beyond kMaxLengthMm (x, y, z already scaled to mm); out of line, so
/// that emit's common path stays small enough to inline in the decode loops.
[[noreturn]] __attribute__((noinline, cold)) void throwImplausible(bool keep_y, double x, double y, double z,
                                                                   const std::string& shown, std::size_t index) {
  throw InvalidInput(shown + ": point " + std::to_string(index) + (keep_y ? ": (x, y, z) = (" : ": (x, z) = (") +
                     messageNumber(x) + ", " + (keep_y ? messageNumber(y) + ", " : std::string()) +
                     messageNumber(z) + ") mm, outside the plausible range +-" + messageNumber(kMaxLengthMm) +
                     " mm (docs/formats.md, \"Limits\")");
}

/// Appends point `index` of the file to `points` (NaN/inf skipped and counted in `skipped`)
/// in mm; a coordinate beyond kMaxLengthMm is refused (garbage or a unit mistake, not a
/// measurement).
inline void emit(PointVector& points, std::size_t& skipped, bool keep_y, double x, double y, double z,
                 double intensity, double unit_scale, const std::string& shown, std::size_t index) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    ++skipped;
    return;
  }
  x *= unit_scale;
  y *= unit_scale;
  z *= unit_scale;
  if (!(std::abs(x) <= kMaxLengthMm && std::abs(z) <= kMaxLengthMm && std::abs(y) <= kMaxLengthMm))
    throwImplausible(keep_y, x, y, z, shown, index);
  if (!std::isfinite(intensity)) intensity = 0;  // a NaN intensity of a valid point: no signal
  // formats.md: a profile's y is ignored (0 here), a cloud's kept. Straight into the points
  // (reserved by parsePcd), which sets width and height once at the end.
  points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z),
                      static_cast<float>(intensity));
}

/// Where one field's first element lies for every point: first + i * stride.
struct FieldColumn {
  const char* first = nullptr;
  std::size_t stride = 0;
  char type = 0;
  std::size_t size = 0;
  bool isFloat32() const { return type == 'F' && size == 4; }
  double read(std::size_t i) const { return readTyped(first + i * stride, type, size); }
};

/// The wanted fields as columns; a field not wanted (y of a profile) or absent (intensity)
/// is read as 0.
struct WantedColumns {
  FieldColumn x, y, z, intensity;
  bool keep_y = false, has_intensity = false;
  /// Each wanted field is F of SIZE 4 (what PCL and the simulator write): no type switch.
  bool allFloat32() const {
    return x.isFloat32() && z.isFloat32() && (!keep_y || y.isFloat32()) && (!has_intensity || intensity.isFloat32());
  }
};

/// The common layout: every wanted field a 4-byte float; the choices (y kept, intensity
/// present) fixed per instantiation, so the loop is a few loads, checks and one store.
template <bool KeepY, bool HasIntensity>
void decodeFloat32(const WantedColumns& c, std::size_t n, const std::string& shown, double unit_scale,
                   Profile& profile) {
  PointVector& points = profile.cloud->points;
  std::size_t skipped = 0;
  const FieldColumn x_col = c.x, y_col = c.y, z_col = c.z, i_col = c.intensity;  // locals: kept in registers
  const auto load = [](const FieldColumn& col, std::size_t i) {
    float v;
    std::memcpy(&v, col.first + i * col.stride, 4);
    return static_cast<double>(v);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double x = load(x_col, i);
    const double z = load(z_col, i);
    const double y = KeepY ? load(y_col, i) : 0.0;
    const double intensity = HasIntensity ? load(i_col, i) : 0.0;
    emit(points, skipped, KeepY, x, y, z, intensity, unit_scale, shown, i);
  }
  profile.skipped_nan += skipped;
}

/// Any other layout: each value through readTyped.
void decodeTyped(const WantedColumns& c, std::size_t n, const std::string& shown, double unit_scale, Profile& profile) {
  PointVector& points = profile.cloud->points;
  std::size_t skipped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = c.x.read(i);
    const double z = c.z.read(i);
    const double y = c.keep_y ? c.y.read(i) : 0.0;
    const double intensity = c.has_intensity ? c.intensity.read(i) : 0.0;
    emit(points, skipped, c.keep_y, x, y, z, intensity, unit_scale, shown, i);
  }
  profile.skipped_nan += skipped;
}

/// binary and binary_compressed bodies. binary is an array of packed point records;
/// binary_compressed is one LZF block holding, after decompression, each field's values
/// for all points one after the other (PCD v0.7).
void decodeBinary(const PcdHeader& h, const std::string& bytes, const std::string& shown,
                  const Wanted& w, double unit_scale, Profile& profile) {
  const std::size_t n = h.points;
  const std::size_t record = h.record;
  const char* base = bytes.data() + h.data_offset;
  std::vector<char> raw;
  const bool compressed = h.data == "binary_compressed";
  if (compressed) {
    std::uint32_t compressed_size = 0;
    std::memcpy(&compressed_size, base, 4);
    raw.resize(n * h.compressed_record);
    const unsigned got = detail::lzfDecompress(base + 8, compressed_size, raw.data(),
                                               static_cast<unsigned>(raw.size()));
    if (got != raw.size())
      throw InvalidInput(shown + ": corrupt PCD: the LZF block decompresses to " + std::to_string(got) +
                         " bytes, expected " + std::to_string(raw.size()));
    base = raw.data();
  }
  // Field f's first element for point i: packed records, or (compressed) one array per field.
  const auto column = [&](int f) {
    FieldColumn c;
    if (f < 0) return c;
    std::size_t before = 0;  // bytes before field f in a record
    for (std::size_t g = 0; g < static_cast<std::size_t>(f); ++g)
      if (!compressed || h.fields[g].name != "_")  // the compressed block has no `_` padding
        before += h.fields[g].size * h.fields[g].count;
    const PcdField& field = h.fields[static_cast<std::size_t>(f)];
    c.first = compressed ? base + n * before : base + before;
    c.stride = compressed ? field.size * field.count : record;
    c.type = field.type;
    c.size = field.size;
    return c;
  };
  WantedColumns c;
  c.keep_y = w.keep_y;
  c.has_intensity = w.intensity >= 0;
  c.x = column(w.x);
  c.z = column(w.z);
  if (c.keep_y) c.y = column(w.y);
  c.intensity = column(w.intensity);
  if (!c.allFloat32())
    decodeTyped(c, n, shown, unit_scale, profile);
  else if (c.keep_y)
    (c.has_intensity ? decodeFloat32<true, true> : decodeFloat32<true, false>)(c, n, shown, unit_scale, profile);
  else
    (c.has_intensity ? decodeFloat32<false, true> : decodeFloat32<false, false>)(c, n, shown, unit_scale, profile);
}

/// One token of an ascii body, all number (nan/inf included: PCL writes "nan" for invalid
/// points). std::from_chars first: correctly rounded like glibc's strtod, so the same double
/// for every finite decimal it takes whole (0 of 2e6 random tokens differed, 2026-12-24), at
/// ~0.4 of the cost. Anything else (a sign '+', hex, nan, inf, out of range, junk) goes to
/// strtod as before, so its results and refusals are unchanged.
double asciiNumber(const char* begin, const char* end, const std::string& shown, std::size_t line_no) {
  double value = 0;
  const std::from_chars_result r = std::from_chars(begin, end, value);
  if (r.ec == std::errc() && r.ptr == end && std::isfinite(value)) return value;
  // strtod stops at the first blank; the token must be all number.
  const std::string token(begin, end);
  // Old MSVC runtimes printed NaN and infinity as 1.#QNAN, -1.#IND, 1.#INF (with digits after
  // under %f: 1.#QNAN0): invalid points in ascii archives from Windows. PCL reads them as 1.
  if (const std::size_t hash = token.find(".#"); hash != std::string::npos) {
    std::size_t k = hash + 2, letters = k;
    while (letters < token.size() && token[letters] >= 'A' && token[letters] <= 'Z') ++letters;
    const std::string word = token.substr(k, letters - k);
    std::size_t digits = letters;
    while (digits < token.size() && token[digits] >= '0' && token[digits] <= '9') ++digits;
    const std::string head = token.substr(0, hash);
    if (digits == token.size() && (head == "1" || head == "-1" || head == "+1")) {
      if (word == "QNAN" || word == "SNAN" || word == "IND") return std::numeric_limits<double>::quiet_NaN();
      if (word == "INF") return head == "-1" ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
    }
  }
  // Hex floats (0x1p3): no PCD writer makes them, and the manifest and poses CSV refuse them.
  const std::size_t digits_at = token.find_first_not_of("+-");
  if (digits_at != std::string::npos && (token.compare(digits_at, 2, "0x") == 0 || token.compare(digits_at, 2, "0X") == 0))
    throw InvalidInput(shown + ":" + std::to_string(line_no) + ": " + quoteInput(token) +
                       " is a hexadecimal number, expected a decimal one");
  char* parsed_end = nullptr;
  errno = 0;
  value = std::strtod(token.c_str(), &parsed_end);
  if (parsed_end == token.c_str() || *parsed_end != '\0')
    throw InvalidInput(shown + ":" + std::to_string(line_no) + ": " + quoteInput(token) + " is not a number");
  // Digits that overflow (1e99999) are no "inf" the writer meant: a point beyond the limits, as
  // 1e308 is refused, not a missing point passed over without a word (a hostile-input review).
  if (errno == ERANGE && std::isinf(value))
    throw InvalidInput(shown + ":" + std::to_string(line_no) + ": " + quoteInput(token) +
                       " is out of range (beyond the largest double; formats.md, Limits)");
  return value;
}

/// ascii body: one line per point, one token per field element; checked while decoded.
void decodeAscii(const PcdHeader& h, const std::string& bytes, const std::string& shown,
                 const Wanted& w, double unit_scale, Profile& profile) {
  std::vector<std::size_t> column(h.fields.size(), 0);  // first token of field f
  std::size_t per_point = 0;
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    column[f] = per_point;
    per_point += h.fields[f].count;
  }
  std::vector<double> values(per_point);
  std::size_t line_no = static_cast<std::size_t>(
      std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(h.data_offset), '\n'));
  const char* p = bytes.data() + h.data_offset;
  const char* const end = bytes.data() + bytes.size();
  std::size_t got = 0;
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (got < h.points && p < end) {
    ++line_no;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (!eol) eol = end;
    std::size_t k = 0;
    for (const char* q = p;;) {
      while (q < eol && blank(*q)) ++q;
      if (q >= eol) break;
      const char* token_end = q;
      while (token_end < eol && !blank(*token_end)) ++token_end;
      if (k < per_point) values[k] = asciiNumber(q, token_end, shown, line_no);
      ++k;
      q = token_end;
    }
    p = eol + 1;
    if (k == 0) continue;  // blank line
    if (k != per_point)
      throw InvalidInput(shown + ":" + std::to_string(line_no) + ": " + std::to_string(k) +
                         " values, expected " + std::to_string(per_point));
    emit(profile.cloud->points, profile.skipped_nan, w.keep_y, values[column[static_cast<std::size_t>(w.x)]],
         w.keep_y ? values[column[static_cast<std::size_t>(w.y)]] : 0.0, values[column[static_cast<std::size_t>(w.z)]],
         w.intensity >= 0 ? values[column[static_cast<std::size_t>(w.intensity)]] : 0.0, unit_scale, shown, got);
    ++got;
  }
  if (got < h.points)
    throw InvalidInput(shown + ": truncated PCD: " + std::to_string(got) + " of " +
                       std::to_string(h.points) + " points present");
}


}  // namespace

namespace {

/// A profile (keep_y false: y ignored, as formats.md says) or a 3D cloud (y kept, required).
Profile parsePcd(const std::string& bytes, const std::string& shown, double unit_scale, bool keep_y) {
  const PcdHeader header = parseHeader(bytes, shown);
  for (const char* name : {"x", "y", "z"}) {
    if (!keep_y && std::string(name) == "y") continue;
    const PcdField* f = header.field(name);
    if (!f)
      throw InvalidInput(shown + ": no field " + quoteInput(name) + " (fields: " + fieldList(header) +
                         "), expected float fields x, y, z");
    if (f->type != 'F')
      throw InvalidInput(shown + ": field " + quoteInput(name) + " has TYPE " + f->type + ", expected F (float)");
  }
  checkBody(header, bytes, shown);
  if (header.points == 0)  // PCL's reader would print "No points to read" and fail
    throw EmptyProfile(shown + ": no finite point (0 points in the file)");

  Wanted wanted = wantedFields(header);
  wanted.keep_y = keep_y;
  Profile profile;
  profile.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  profile.points_in_file = header.points;
  profile.has_intensity = wanted.intensity >= 0;
  profile.cloud->reserve(header.points);
  if (header.data == "ascii")
    decodeAscii(header, bytes, shown, wanted, unit_scale, profile);
  else
    decodeBinary(header, bytes, shown, wanted, unit_scale, profile);
  if (profile.cloud->empty())
    throw EmptyProfile(shown + ": no finite point (" + std::to_string(header.points) +
                       " points in the file, all NaN or inf)");
  profile.cloud->width = static_cast<std::uint32_t>(profile.cloud->size());
  profile.cloud->height = 1;
  profile.cloud->is_dense = true;
  return profile;
}

void checkScale(double unit_scale, const char* who) {
  if (!(unit_scale > 0) || !std::isfinite(unit_scale))
    throw InvalidOption("unit_scale", std::string(who) + ": unit_scale " + messageNumber(unit_scale) +
                                          ", expected finite and > 0");
}

}  // namespace

Profile loadProfile(const fs::path& path, double unit_scale) {
  checkScale(unit_scale, "loadProfile");
  // Binary bodies may hold NUL bytes; the header and ascii bodies are checked for them.
  return parseProfile(readInputFile(path, "scan file", kMaxScanBytes, InputText::No), path.string(), unit_scale);
}

Profile parseProfile(const std::string& bytes, const std::string& shown, double unit_scale) {
  checkScale(unit_scale, "parseProfile");
  return parsePcd(bytes, shown, unit_scale, false);
}

Profile loadCloud(const fs::path& path, double unit_scale) {
  checkScale(unit_scale, "loadCloud");
  return parseCloud(readInputFile(path, "scan file", kMaxScanBytes, InputText::No), path.string(), unit_scale);
}

Profile parseCloud(const std::string& bytes, const std::string& shown, double unit_scale) {
  checkScale(unit_scale, "parseCloud");
  return parsePcd(bytes, shown, unit_scale, true);
}

template <typename PointT>
void writeProfile(const pcl::PointCloud<PointT>& cloud, const fs::path& path, PcdEncoding encoding) {
  const std::string shown = path.string();
  if (static_cast<std::size_t>(cloud.width) * cloud.height != cloud.size())
    throw IoError(shown + ": cannot write profile: width x height (" + std::to_string(cloud.width) + " x " +
                  std::to_string(cloud.height) + ") differs from the point count " + std::to_string(cloud.size()));
  std::error_code ec;
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(dir, ec)) throw IoError(shown + ": cannot write profile: no such directory");
  // binary_compressed of an empty cloud: an empty binary body is equivalent (what this wrote
  // when it went through PCL's writer, which cannot compress an empty cloud).
  writePcd(cloud, path, cloud.empty() && encoding == PcdEncoding::BinaryCompressed ? PcdEncoding::Binary : encoding);
}

template void writeProfile<pcl::PointXYZ>(const pcl::PointCloud<pcl::PointXYZ>&, const fs::path&, PcdEncoding);
template void writeProfile<pcl::PointXYZI>(const pcl::PointCloud<pcl::PointXYZI>&, const fs::path&, PcdEncoding);

namespace {

/// The spread of `v` from its 5th to its 95th percentile (a few stray points do not set it).
double centralSpread(std::vector<double>& v) {
  if (v.empty()) return 0;
  const std::size_t lo = v.size() / 20, hi = v.size() - 1 - v.size() / 20;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double a = v[lo];
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(hi), v.end());
  return v[hi] - a;
}

}  // namespace

bool ySpreadsOutOfPlane(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z) {
  std::vector<double> fx, fy, fz;
  for (std::size_t i = 0; i < x.size() && i < y.size() && i < z.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))
      fx.push_back(x[i]), fy.push_back(y[i]), fz.push_back(z[i]);
  const double sy = centralSpread(fy);
  return sy > 0 && sy >= kCloudSpreadRatio * std::max(centralSpread(fx), centralSpread(fz));
}

}  // namespace spherecal
