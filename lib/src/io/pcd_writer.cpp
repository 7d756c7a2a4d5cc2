// SPDX-License-Identifier: BSD-3-Clause
// PCD v0.7 files, byte for byte as pcl::PCDWriter 1.13 writes them (pcl/io/impl/pcd_io.hpp:
// generateHeader, writeASCII, writeBinary, writeBinaryCompressed), without its file locks
// and memory maps: the file is built in memory and written once, atomically.
#include "spherecal/io/pcd_writer.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <locale>
#include <sstream>

#include "spherecal/error.h"
#include "spherecal/io/lzf.h"

namespace spherecal::detail {
namespace {

bool isPadding(const pcl::PCLPointField& f) { return f.name == "_"; }

/// Bytes of one field in a record: COUNT values of the type's size.
std::size_t fieldBytes(const pcl::PCLPointField& f) {
  return static_cast<std::size_t>(f.count) * static_cast<std::size_t>(pcl::getFieldSize(f.datatype));
}

std::string header(const PcdCloudView& c, const char* data) {
  std::ostringstream names, sizes, types, counts;
  for (std::ostringstream* s : {&names, &sizes, &types, &counts}) s->imbue(std::locale::classic());
  for (const pcl::PCLPointField& f : c.fields) {
    if (isPadding(f)) continue;
    names << ' ' << f.name;
    sizes << ' ' << pcl::getFieldSize(f.datatype);
    types << ' ' << (f.name == "rgb" ? 'U' : pcl::getFieldType(f.datatype));
    int count = std::abs(static_cast<int>(f.count));
    if (count == 0) count = 1;  // as PCL: a 0 count (old converters) is written as 1
    counts << ' ' << count;
  }
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS" << names.str() << "\nSIZE"
      << sizes.str() << "\nTYPE" << types.str() << "\nCOUNT" << counts.str() << "\nWIDTH " << c.width
      << "\nHEIGHT " << c.height << "\nVIEWPOINT " << c.sensor_origin[0] << ' ' << c.sensor_origin[1] << ' '
      << c.sensor_origin[2] << ' ' << c.sensor_orientation.w() << ' ' << c.sensor_orientation.x() << ' '
      << c.sensor_orientation.y() << ' ' << c.sensor_orientation.z() << "\nPOINTS " << c.size << "\nDATA "
      << data << '\n';
  return out.str();
}

template <typename T>
T valueAt(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

/// One value as writeASCII prints it (integers as numbers, NaN as "nan", rgb as its bits).
void printValue(std::ostream& s, const pcl::PCLPointField& f, const unsigned char* p) {
  switch (f.datatype) {
    case pcl::PCLPointField::BOOL: s << static_cast<std::int32_t>(valueAt<bool>(p)); break;
    case pcl::PCLPointField::INT8: s << static_cast<std::int32_t>(valueAt<std::int8_t>(p)); break;
    case pcl::PCLPointField::UINT8: s << static_cast<std::uint32_t>(valueAt<std::uint8_t>(p)); break;
    case pcl::PCLPointField::INT16: s << valueAt<std::int16_t>(p); break;
    case pcl::PCLPointField::UINT16: s << valueAt<std::uint16_t>(p); break;
    case pcl::PCLPointField::INT32: s << valueAt<std::int32_t>(p); break;
    case pcl::PCLPointField::UINT32: s << valueAt<std::uint32_t>(p); break;
    case pcl::PCLPointField::INT64: s << valueAt<std::int64_t>(p); break;
    case pcl::PCLPointField::UINT64: s << valueAt<std::uint64_t>(p); break;
    case pcl::PCLPointField::FLOAT32: {
      if (f.name == "rgb") {
        s << valueAt<std::uint32_t>(p);
        break;
      }
      const float v = valueAt<float>(p);
      if (std::isnan(v)) s << "nan";
      else s << v;
      break;
    }
    case pcl::PCLPointField::FLOAT64: {
      const double v = valueAt<double>(p);
      if (std::isnan(v)) s << "nan";
      else s << v;
      break;
    }
    default: break;  // PCL warns and prints nothing
  }
}

std::string asciiBody(const PcdCloudView& c, int precision) {
  std::string body;
  std::ostringstream line;
  line.precision(precision);
  line.imbue(std::locale::classic());
  const std::size_t nf = c.fields.size();
  for (std::size_t i = 0; i < c.size; ++i) {
    const unsigned char* record = c.points + i * c.point_step;
    line.str("");
    for (std::size_t d = 0; d < nf; ++d) {
      const pcl::PCLPointField& f = c.fields[d];
      if (isPadding(f)) continue;
      const int count = f.count == 0 ? 1 : static_cast<int>(f.count);
      const std::size_t size = static_cast<std::size_t>(pcl::getFieldSize(f.datatype));
      for (int k = 0; k < count; ++k) {
        printValue(line, f, record + f.offset + static_cast<std::size_t>(k) * size);
        if (d + 1 < nf || k < static_cast<int>(f.count - 1)) line << ' ';
      }
    }
    // PCL trims the line (a padding field last leaves a separator behind).
    std::string text = line.str();
    const std::size_t first = text.find_first_not_of(" \t\n\v\f\r");
    const std::size_t last = text.find_last_not_of(" \t\n\v\f\r");
    body += first == std::string::npos ? std::string() : text.substr(first, last - first + 1);
    body += '\n';
  }
  return body;
}

std::vector<pcl::PCLPointField> dataFields(const PcdCloudView& c) {
  std::vector<pcl::PCLPointField> out;
  for (const pcl::PCLPointField& f : c.fields)
    if (!isPadding(f)) out.push_back(f);
  return out;
}

/// Records with only the named fields, packed (writeBinary).
std::string binaryBody(const PcdCloudView& c) {
  const std::vector<pcl::PCLPointField> fields = dataFields(c);
  std::size_t record = 0;
  for (const pcl::PCLPointField& f : fields) record += fieldBytes(f);
  std::string body(c.size * record, '\0');
  char* out = body.data();
  for (std::size_t i = 0; i < c.size; ++i) {
    const unsigned char* point = c.points + i * c.point_step;
    for (const pcl::PCLPointField& f : fields) {
      const std::size_t n = fieldBytes(f);
      std::memcpy(out, point + f.offset, n);
      out += n;
    }
  }
  return body;
}

/// Each field's values for all points one after the other, LZF-compressed, after the
/// compressed and the uncompressed size as two 32-bit words (writeBinaryCompressed).
std::string compressedBody(const PcdCloudView& c, const std::string& shown) {
  const std::vector<pcl::PCLPointField> fields = dataFields(c);
  std::size_t record = 0;
  for (const pcl::PCLPointField& f : fields) record += fieldBytes(f);
  const std::size_t data_size = c.size * record;
  if (data_size * 3 / 2 > std::numeric_limits<std::uint32_t>::max())
    throw IoError(shown + ": cannot write PCD: " + std::to_string(data_size) +
                  " bytes of points exceed what a binary_compressed file holds");
  std::string body(8, '\0');
  if (data_size == 0) return body;  // both sizes 0
  std::vector<unsigned char> planes(data_size);
  std::size_t plane = 0;
  for (const pcl::PCLPointField& f : fields) {
    const std::size_t n = fieldBytes(f);
    unsigned char* out = planes.data() + plane;
    for (std::size_t i = 0; i < c.size; ++i, out += n) std::memcpy(out, c.points + i * c.point_step + f.offset, n);
    plane += n * c.size;
  }
  // PCL's output bound: 1.5 x the input, computed in float.
  const auto capacity = static_cast<std::uint32_t>(static_cast<float>(data_size) * 1.5f);
  std::vector<unsigned char> packed(capacity);
  const unsigned got =
      lzfCompress(planes.data(), static_cast<std::uint32_t>(data_size), packed.data(), capacity);
  if (got == 0) throw IoError(shown + ": cannot write PCD: LZF compression failed");
  const auto raw_size = static_cast<std::uint32_t>(data_size);
  std::memcpy(body.data(), &got, 4);
  std::memcpy(body.data() + 4, &raw_size, 4);
  body.append(reinterpret_cast<const char*>(packed.data()), got);
  return body;
}

}  // namespace

std::string pcdFileBytes(const PcdCloudView& cloud, PcdEncoding encoding, int ascii_precision,
                         const std::string& shown) {
  switch (encoding) {
    case PcdEncoding::Ascii: return header(cloud, "ascii") + asciiBody(cloud, ascii_precision);
    case PcdEncoding::Binary: return header(cloud, "binary") + binaryBody(cloud);
    case PcdEncoding::BinaryCompressed:
      return header(cloud, "binary_compressed") + compressedBody(cloud, shown);
  }
  SPHERECAL_ASSERT(false);
  return {};
}

}  // namespace spherecal::detail
