// SPDX-License-Identifier: BSD-3-Clause
// PCD profiles (formats.md, "Scans"). The header is checked here before PCL sees the file,
// so that a bad file gives one precise InvalidInput and PCL has nothing to print; PCL's
// reader then decodes the body (ascii, binary, binary_compressed/LZF).
#include "spherecal/io/profile.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/exceptions.h>
#include <pcl/io/pcd_io.h>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

/// A PCD header is a few hundred bytes; this bounds the search for the DATA line.
constexpr std::size_t kMaxHeaderBytes = 64 * 1024;

// PCL's reader and writer report their rare failures through pcl::console as well as their
// return code. We validate the header and body size ourselves first, so those messages are
// rare; the level is process-global, so a library must not flip it per call (a data race
// between threads, and a mutex would serialise every load): the spherecal CLI silences
// pcl::console once at start, embedders choose for their process.

struct PcdField {
  std::string name;
  int size = 0;
  char type = 0;
  int count = 1;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t width = 0, height = 1, points = 0;
  std::string data;       ///< ascii | binary | binary_compressed
  std::size_t data_offset = 0;  ///< first byte after the DATA line
  std::size_t pointBytes() const {
    std::size_t n = 0;
    for (const PcdField& f : fields) n += static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);
    return n;
  }
  const PcdField* field(const std::string& name) const {
    for (const PcdField& f : fields)
      if (f.name == name) return &f;
    return nullptr;
  }
};

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool parseCount(const std::string& s, std::size_t& out) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 12) return false;
  out = static_cast<std::size_t>(std::strtoull(s.c_str(), nullptr, 10));
  return true;
}

bool isFiniteOrNanNumber(const std::string& token) {
  const char* begin = token.c_str();
  char* end = nullptr;
  std::strtod(begin, &end);
  return end != begin && *end == '\0';  // strtod accepts nan/inf spellings: PCL writes "nan"
}

/// Parse and check the header. `shown` is the path as given, for messages.
PcdHeader parseHeader(const std::string& bytes, const std::string& shown) {
  const std::string not_pcd = shown + ": not a PCD file";
  PcdHeader h;
  std::size_t pos = 0;
  bool seen_any = false, have_fields = false, have_size = false, have_type = false,
       have_width = false, have_points = false;
  std::vector<std::string> size_words, type_words, count_words;
  for (;;) {
    if (pos >= bytes.size() || pos > kMaxHeaderBytes)
      throw InvalidInput(seen_any ? not_pcd + " (header has no DATA line)" : not_pcd);
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.find('\0') != std::string::npos) throw InvalidInput(not_pcd);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::vector<std::string> w = words(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string& key = w[0];
    const std::vector<std::string> args(w.begin() + 1, w.end());
    if (!seen_any && key != "VERSION" && key != "FIELDS" && key != "COLUMNS")
      throw InvalidInput(not_pcd);
    seen_any = true;
    auto bad = [&](const std::string& what) {
      return InvalidInput(not_pcd + " (malformed header: " + what + ")");
    };
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (args.empty()) throw bad("FIELDS is empty");
      h.fields.clear();
      for (const std::string& a : args) h.fields.push_back({a, 0, 0, 1});
      have_fields = true;
    } else if (key == "SIZE") {
      size_words = args;
      have_size = true;
    } else if (key == "TYPE") {
      type_words = args;
      have_type = true;
    } else if (key == "COUNT") {
      count_words = args;
    } else if (key == "WIDTH") {
      if (args.size() != 1 || !parseCount(args[0], h.width)) throw bad("WIDTH '" + line + "'");
      have_width = true;
    } else if (key == "HEIGHT") {
      if (args.size() != 1 || !parseCount(args[0], h.height)) throw bad("HEIGHT '" + line + "'");
    } else if (key == "POINTS") {
      if (args.size() != 1 || !parseCount(args[0], h.points)) throw bad("POINTS '" + line + "'");
      have_points = true;
    } else if (key == "DATA") {
      if (args.size() != 1 || (args[0] != "ascii" && args[0] != "binary" && args[0] != "binary_compressed"))
        throw bad("DATA must be ascii, binary or binary_compressed, got '" + line + "'");
      h.data = args[0];
      h.data_offset = std::min(pos, bytes.size());
      break;
    } else {
      throw bad("unknown line '" + line + "'");
    }
  }
  if (!have_fields) throw InvalidInput(not_pcd + " (malformed header: no FIELDS)");
  const std::size_t n = h.fields.size();
  auto bad = [&](const std::string& what) { return InvalidInput(not_pcd + " (malformed header: " + what + ")"); };
  if (!have_size || size_words.size() != n) throw bad("SIZE needs one entry per field");
  if (!have_type || type_words.size() != n) throw bad("TYPE needs one entry per field");
  if (!count_words.empty() && count_words.size() != n) throw bad("COUNT needs one entry per field");
  for (std::size_t i = 0; i < n; ++i) {
    PcdField& f = h.fields[i];
    std::size_t v = 0;
    if (!parseCount(size_words[i], v) || (v != 1 && v != 2 && v != 4 && v != 8))
      throw bad("SIZE of '" + f.name + "' is '" + size_words[i] + "'");
    f.size = static_cast<int>(v);
    if (type_words[i].size() != 1 || std::string("FIU").find(type_words[i][0]) == std::string::npos)
      throw bad("TYPE of '" + f.name + "' is '" + type_words[i] + "'");
    f.type = type_words[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8) throw bad("float field '" + f.name + "' of size " + size_words[i]);
    if (!count_words.empty()) {
      if (!parseCount(count_words[i], v) || v == 0) throw bad("COUNT of '" + f.name + "' is '" + count_words[i] + "'");
      f.count = static_cast<int>(v);
    }
  }
  if (!have_width) throw bad("no WIDTH");
  if (!have_points) throw bad("no POINTS");  // PCL's reader requires it too
  if (h.points != h.width * h.height)
    throw bad("POINTS " + std::to_string(h.points) + " but WIDTH x HEIGHT = " +
              std::to_string(h.width * h.height));
  return h;
}

/// Is the body as long as the header says? (PCL may read past the end or garbage.)
void checkBody(const PcdHeader& h, const std::string& bytes, const std::string& shown) {
  const std::size_t available = bytes.size() - h.data_offset;
  const std::size_t expected = h.points * h.pointBytes();
  const std::string pts = std::to_string(h.points) + " points";
  if (h.data == "binary") {
    if (available < expected)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(available) +
                         " bytes of binary point data, the header (" + pts + ") needs " +
                         std::to_string(expected));
  } else if (h.data == "binary_compressed") {
    if (h.points == 0) return;
    if (available < 8)
      throw InvalidInput(shown + ": truncated PCD: compressed block header missing");
    std::uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, bytes.data() + h.data_offset, 4);
    std::memcpy(&uncompressed, bytes.data() + h.data_offset + 4, 4);
    if (uncompressed != expected)
      throw InvalidInput(shown + ": corrupt PCD: compressed block holds " + std::to_string(uncompressed) +
                         " bytes, the header (" + pts + ") needs " + std::to_string(expected));
    if (available - 8 < compressed)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(available - 8) +
                         " bytes of compressed data, expected " + std::to_string(compressed));
  } else {  // ascii: one line per point, one token per field element
    std::size_t per_point = 0;
    for (const PcdField& f : h.fields) per_point += static_cast<std::size_t>(f.count);
    std::istringstream in(bytes.substr(h.data_offset));
    std::string line;
    std::size_t got = 0;
    std::size_t line_no = static_cast<std::size_t>(std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(h.data_offset), '\n'));
    while (got < h.points && std::getline(in, line)) {
      ++line_no;
      const std::vector<std::string> w = words(line);
      if (w.empty()) continue;
      if (w.size() != per_point)
        throw InvalidInput(shown + ":" + std::to_string(line_no) + ": " + std::to_string(w.size()) +
                           " values, expected " + std::to_string(per_point));
      for (const std::string& t : w)
        if (!isFiniteOrNanNumber(t))
          throw InvalidInput(shown + ":" + std::to_string(line_no) + ": '" + t + "' is not a number");
      ++got;
    }
    if (got < h.points)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(got) + " of " + pts + " present");
  }
}

double readValue(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, p, 8); return v; }
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

const pcl::PCLPointField* findField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const pcl::PCLPointField& f : cloud.fields)
    if (f.name == name) return &f;
  return nullptr;
}

std::string fieldList(const PcdHeader& h) {
  std::string s;
  for (const PcdField& f : h.fields) s += (s.empty() ? "" : " ") + f.name;
  return s;
}

}  // namespace

Profile loadProfile(const fs::path& path, double unit_scale) {
  if (!(unit_scale > 0) || !std::isfinite(unit_scale))
    throw std::invalid_argument("loadProfile: unit_scale must be finite and > 0");
  const std::string shown = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(shown + ": scan file not found");
  if (fs::is_directory(path, ec)) throw IoError(shown + ": cannot read scan: is a directory");
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(shown + ": cannot open scan: " + std::strerror(errno));
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw IoError(shown + ": cannot read scan");
    bytes = ss.str();
  }

  const PcdHeader header = parseHeader(bytes, shown);
  for (const char* name : {"x", "z"}) {
    const PcdField* f = header.field(name);
    if (!f)
      throw InvalidInput(shown + ": no field '" + name + "' (fields: " + fieldList(header) +
                         "), expected float fields x, y, z");
    if (f->type != 'F')
      throw InvalidInput(shown + ": field '" + name + "' has TYPE " + f->type + ", expected F (float)");
  }
  checkBody(header, bytes, shown);
  if (header.points == 0)  // PCL's reader would print "No points to read" and fail
    throw InvalidInput(shown + ": no finite point (0 points in the file)");

  pcl::PCLPointCloud2 cloud;
  {
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    int rc = -1;
    try {
      rc = pcl::PCDReader().read(path.string(), cloud, origin, orientation, version);
    } catch (const std::exception& e) {
      throw InvalidInput(shown + ": corrupt PCD: " + e.what());
    }
    if (rc < 0) throw InvalidInput(shown + ": corrupt PCD (PCL's reader failed on the point data)");
  }
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (cloud.data.size() < n * cloud.point_step)
    throw InvalidInput(shown + ": corrupt PCD: " + std::to_string(cloud.data.size()) +
                       " bytes decoded, expected " + std::to_string(n * cloud.point_step));

  const pcl::PCLPointField* fx = findField(cloud, "x");
  const pcl::PCLPointField* fz = findField(cloud, "z");
  const pcl::PCLPointField* fi = findField(cloud, "intensity");
  SPHERECAL_ASSERT(fx && fz);

  Profile profile;
  profile.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
  profile.points_in_file = n;
  profile.has_intensity = fi != nullptr;
  profile.cloud->reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = cloud.data.data() + i * cloud.point_step;
    const double x = readValue(p + fx->offset, fx->datatype);
    const double z = readValue(p + fz->offset, fz->datatype);
    if (!std::isfinite(x) || !std::isfinite(z)) {
      ++profile.skipped_nan;
      continue;
    }
    pcl::PointXYZI q;
    q.x = static_cast<float>(x * unit_scale);
    q.y = 0.0f;  // formats.md: points are in the laser plane, y is ignored
    q.z = static_cast<float>(z * unit_scale);
    q.intensity = fi ? static_cast<float>(readValue(p + fi->offset, fi->datatype)) : 0.0f;
    profile.cloud->push_back(q);
  }
  if (profile.cloud->empty())
    throw InvalidInput(shown + ": no finite point (" + std::to_string(n) +
                       " points in the file, all NaN or inf)");
  profile.cloud->width = static_cast<std::uint32_t>(profile.cloud->size());
  profile.cloud->height = 1;
  profile.cloud->is_dense = true;
  return profile;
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
  replaceFileAtomic(path, [&](const fs::path& tmp) {
    int rc = -1;
    try {
      pcl::PCDWriter writer;
      switch (encoding) {
        // 9 significant digits: a float survives the text round trip exactly.
        case PcdEncoding::Ascii: rc = writer.writeASCII(tmp.string(), cloud, 9); break;
        case PcdEncoding::Binary: rc = writer.writeBinary(tmp.string(), cloud); break;
        case PcdEncoding::BinaryCompressed:
          // PCL cannot compress an empty cloud; an empty binary body is equivalent.
          rc = cloud.empty() ? writer.writeBinary(tmp.string(), cloud)
                             : writer.writeBinaryCompressed(tmp.string(), cloud);
          break;
      }
    } catch (const pcl::PCLException& e) {
      throw IoError(shown + ": cannot write profile: " + e.detailedMessage());
    }
    if (rc != 0) throw IoError(shown + ": cannot write profile (PCL writer returned " + std::to_string(rc) + ")");
  });
}

template void writeProfile<pcl::PointXYZ>(const pcl::PointCloud<pcl::PointXYZ>&, const fs::path&, PcdEncoding);
template void writeProfile<pcl::PointXYZI>(const pcl::PointCloud<pcl::PointXYZI>&, const fs::path&, PcdEncoding);

}  // namespace spherecal
