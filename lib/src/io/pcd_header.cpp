// SPDX-License-Identifier: BSD-3-Clause
// The PCD header (formats.md, "Scans"; pcd_header.h): its lines read, its fields' SIZE, TYPE
// and COUNT resolved, and the body's length checked against it, each problem one message
// naming the file.
#include "pcd_header.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"

namespace spherecal {
namespace pcd_detail {
namespace {

/// A PCD header is a few hundred bytes; this bounds the search for the DATA line.
constexpr std::size_t kMaxHeaderBytes = 64 * 1024;

/// A field's COUNT: PCL writes 1 for scalars and up to a few hundred for descriptors
/// (FPFH 33, VFH 308, SHOT 352); this bound keeps every size computation far from overflow.
constexpr std::size_t kMaxFieldCount = 1 << 16;
/// Fields per point: PCL's richest point types have about 20.
constexpr std::size_t kMaxFields = 1024;
/// LZF encodes at most 264 output bytes in 3 input bytes (a long back reference), so a block
/// of c compressed bytes decompresses to at most 88 c: a larger declared size is corrupt,
/// and nothing is allocated for it.
constexpr std::size_t kLzfMaxRatio = 88;
/// Points in one profile: line scanners give at most a few thousand per profile; 2^24 leaves
/// room for profiles concatenated by other tools.
constexpr std::size_t kMaxPoints = std::size_t{1} << 24;

/// The words of `line` that `istringstream >> std::string` gives in the classic locale (its
/// six ASCII white-space characters), as views into `line`, in `out` (cleared first; reused
/// from line to line, so a header costs no allocation per line).
void words(std::string_view line, std::vector<std::string_view>& out) {
  auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; };
  out.clear();
  for (std::size_t i = 0; i < line.size();) {
    if (space(line[i])) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < line.size() && !space(line[j])) ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
}

/// A header number: decimal digits only, no overflow (2^64 and beyond are refused, not
/// wrapped: "4294967297" must not read as 1).
bool parseCount(std::string_view s, std::size_t& out) {
  if (s.empty() || s.size() > 19) return false;
  std::size_t v = 0;  // at most 19 digits: below 10^19 < 2^64, no overflow
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::size_t>(c - '0');
  }
  out = v;
  return true;
}

InvalidInput malformed(const std::string& not_pcd, const std::string& what) {
  return InvalidInput(not_pcd + " (malformed header: " + what + ")");
}

/// What the header's lines say, up to DATA, before they are checked against each other.
struct HeaderLines {
  PcdHeader h;
  std::vector<std::string_view> size_words, type_words, count_words;  ///< views into the file's bytes
  bool have_fields = false, have_size = false, have_type = false, have_width = false, have_height = false,
       have_points = false;
};

HeaderLines readHeaderLines(const std::string& bytes, const std::string& not_pcd) {
  HeaderLines l;
  PcdHeader& h = l.h;
  const std::string_view all(bytes);
  std::vector<std::string_view> w;
  // A UTF-8 byte-order mark (Windows editors write one), as the poses CSV allows it.
  std::size_t pos = all.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;
  bool seen_any = false;
  for (;;) {
    if (pos >= bytes.size() || pos > kMaxHeaderBytes)
      throw InvalidInput(seen_any ? not_pcd + " (header has no DATA line)" : not_pcd);
    std::size_t eol = all.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view line = all.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.find('\0') != std::string_view::npos) throw InvalidInput(not_pcd);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    words(line, w);
    if (w.empty() || w[0][0] == '#') continue;
    // A comment after the values (`WIDTH 800 # rows`): PCL's reader stops at the value too.
    for (std::size_t k = 1; k < w.size(); ++k)
      if (w[k][0] == '#') {
        w.resize(k);
        break;
      }
    const std::string_view key = w[0];
    const std::size_t n_args = w.size() - 1;
    const auto args_begin = w.begin() + 1;
    if (!seen_any && key != "VERSION" && key != "FIELDS" && key != "COLUMNS")
      throw InvalidInput(not_pcd);
    seen_any = true;
    const auto bad = [&not_pcd](const std::string& what) { return malformed(not_pcd, what); };
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (n_args == 0) throw bad("FIELDS is empty");
      if (n_args > kMaxFields)
        throw bad(std::to_string(n_args) + " fields, at most " + std::to_string(kMaxFields));
      h.fields.clear();
      for (auto a = args_begin; a != w.end(); ++a) {
        // `_` is padding, as many times as the layout needs: PCL's PCLPointCloud2 writer names
        // each gap in a point (x y z _ intensity _ for PointXYZI) so.
        if (*a != "_")
          for (const PcdField& f : h.fields)
            if (f.name == *a) throw bad("field " + quoteInput(*a) + " appears twice in FIELDS");
        h.fields.push_back({std::string(*a), 0, 0, 1});
      }
      l.have_fields = true;
    } else if (key == "SIZE") {
      l.size_words.assign(args_begin, w.end());
      l.have_size = true;
    } else if (key == "TYPE") {
      l.type_words.assign(args_begin, w.end());
      l.have_type = true;
    } else if (key == "COUNT") {
      l.count_words.assign(args_begin, w.end());
    } else if (key == "WIDTH") {
      if (n_args != 1 || !parseCount(w[1], h.width)) throw bad("WIDTH " + quoteInput(line));
      l.have_width = true;
    } else if (key == "HEIGHT") {
      if (n_args != 1 || !parseCount(w[1], h.height)) throw bad("HEIGHT " + quoteInput(line));
      l.have_height = true;
    } else if (key == "POINTS") {
      if (n_args != 1 || !parseCount(w[1], h.points)) throw bad("POINTS " + quoteInput(line));
      l.have_points = true;
    } else if (key == "DATA") {
      std::string data = n_args == 1 ? std::string(w[1]) : std::string();
      for (char& c : data) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);  // `DATA ASCII` too
      if (data != "ascii" && data != "binary" && data != "binary_compressed")
        throw bad("DATA must be ascii, binary or binary_compressed, got " + quoteInput(line));
      h.data = data;
      h.data_offset = std::min(pos, bytes.size());
      break;
    } else {
      throw bad("unknown line " + quoteInput(line));
    }
  }
  return l;
}

/// Each field's SIZE, TYPE and COUNT from their lines; the record and value counts.
void resolveFields(HeaderLines& l, const std::string& not_pcd) {
  PcdHeader& h = l.h;
  const std::size_t n = h.fields.size();
  const auto bad = [&not_pcd](const std::string& what) { return malformed(not_pcd, what); };
  // Neither SIZE nor TYPE (old COLUMNS headers): every field a 4-byte float, as PCL reads them.
  const bool old_floats = !l.have_size && !l.have_type;
  if (!old_floats && (!l.have_size || l.size_words.size() != n)) throw bad("SIZE needs one entry per field");
  if (!old_floats && (!l.have_type || l.type_words.size() != n)) throw bad("TYPE needs one entry per field");
  if (!l.count_words.empty() && l.count_words.size() != n) throw bad("COUNT needs one entry per field");
  for (std::size_t i = 0; i < n; ++i) {
    PcdField& f = h.fields[i];
    std::size_t v = 0;
    const std::string_view size_word = old_floats ? std::string_view("4") : l.size_words[i];
    const std::string_view type_word = old_floats ? std::string_view("F") : l.type_words[i];
    if (!parseCount(size_word, v) || (v != 1 && v != 2 && v != 4 && v != 8))
      throw bad("SIZE of " + quoteInput(f.name) + " is " + quoteInput(size_word));
    f.size = v;
    // `f` as `F`: PCL reads the type letter either way.
    const char type = type_word.size() == 1 && type_word[0] >= 'a' && type_word[0] <= 'z'
                          ? static_cast<char>(type_word[0] - 'a' + 'A')
                          : (type_word.empty() ? '\0' : type_word[0]);
    if (type_word.size() != 1 || std::string_view("FIU").find(type) == std::string_view::npos)
      throw bad("TYPE of " + quoteInput(f.name) + " is " + quoteInput(type_word));
    f.type = type;
    if (f.type == 'F' && f.size != 4 && f.size != 8) throw bad("float field " + quoteInput(f.name) + " of size " + std::string(size_word));
    if (!l.count_words.empty()) {
      // COUNT 0: a field with no values (no bytes, no tokens), as PCL drops it.
      if (!parseCount(l.count_words[i], v) || v > kMaxFieldCount)
        throw bad("COUNT of " + quoteInput(f.name) + " is " + quoteInput(l.count_words[i]) + ", expected 0 to " +
                  std::to_string(kMaxFieldCount));
      f.count = v;
    }
    // Bounded above (SIZE <= 8, COUNT <= 2^16, fields <= 1024): no overflow.
    h.record += f.size * f.count;
    if (f.name != "_") h.compressed_record += f.size * f.count;
    h.values += f.count;
  }
}

}  // namespace

PcdHeader parseHeader(const std::string& bytes, const std::string& shown) {
  const std::string not_pcd = shown + ": not a PCD file";
  HeaderLines l = readHeaderLines(bytes, not_pcd);
  if (!l.have_fields) throw InvalidInput(not_pcd + " (malformed header: no FIELDS)");
  resolveFields(l, not_pcd);
  PcdHeader& h = l.h;
  const auto bad = [&not_pcd](const std::string& what) { return malformed(not_pcd, what); };
  if (!l.have_points) throw bad("no POINTS");  // PCL's reader requires it too
  // Neither WIDTH nor HEIGHT (PCD before v0.7): POINTS in one row, as PCL reads it.
  if (!l.have_width && !l.have_height)
    h.width = h.points, h.height = 1;
  else if (!l.have_width)
    throw bad("no WIDTH (HEIGHT " + std::to_string(h.height) + " is given)");
  if (h.points > kMaxPoints)
    throw bad("POINTS " + std::to_string(h.points) + ", at most " + std::to_string(kMaxPoints) +
              " in one profile (docs/formats.md, \"Limits\")");
  std::size_t wh = 0;
  if (!checkedMultiply(h.width, h.height, wh) || h.points != wh)
    throw bad("POINTS " + std::to_string(h.points) + " but WIDTH x HEIGHT = " + std::to_string(h.width) +
              " x " + std::to_string(h.height));
  return std::move(l.h);
}

/// Is the body as long as the header says? (PCL may read past the end or garbage.)
void checkBody(const PcdHeader& h, const std::string& bytes, const std::string& shown) {
  const std::size_t available = bytes.size() - h.data_offset;
  const auto pts = [&h] { return std::to_string(h.points) + " points"; };  // for messages only
  std::size_t expected = 0;
  if (!checkedMultiply(h.points, h.record, expected))
    throw InvalidInput(shown + ": corrupt PCD: the header's " + pts() + " x " + std::to_string(h.record) +
                       " bytes per point overflow");
  if (h.data == "binary") {
    if (available < expected)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(available) +
                         " bytes of binary point data, the header (" + pts() + ") needs " +
                         std::to_string(expected));
  } else if (h.data == "binary_compressed") {
    if (h.points == 0) return;
    if (available < 8)
      throw InvalidInput(shown + ": truncated PCD: compressed block header missing");
    std::uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, bytes.data() + h.data_offset, 4);
    std::memcpy(&uncompressed, bytes.data() + h.data_offset + 4, 4);
    // The block holds every field but the `_` padding (PCL's layout, reader and writer).
    if (!checkedMultiply(h.points, h.compressed_record, expected))
      throw InvalidInput(shown + ": corrupt PCD: the header's " + pts() + " overflow");
    if (uncompressed != expected)
      throw InvalidInput(shown + ": corrupt PCD: compressed block holds " + std::to_string(uncompressed) +
                         " bytes, the header (" + pts() + ") needs " + std::to_string(expected));
    if (available - 8 < compressed)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(available - 8) +
                         " bytes of compressed data, expected " + std::to_string(compressed));
    if (uncompressed / kLzfMaxRatio > compressed)
      throw InvalidInput(shown + ": corrupt PCD: " + std::to_string(compressed) +
                         " bytes of LZF data cannot hold the " + std::to_string(uncompressed) +
                         " bytes the header (" + pts() + ") needs");
  } else {
    // ascii: every value takes at least one character and a separator (checked again while
    // decoded); this bounds what is reserved for the points.
    std::size_t least = 0;
    if (!checkedMultiply(h.points, 2 * h.values, least) || available + 1 < least)
      throw InvalidInput(shown + ": truncated PCD: " + std::to_string(available) +
                         " bytes of ascii point data cannot hold the header's " + pts());
    if (std::memchr(bytes.data() + h.data_offset, '\0', available) != nullptr)
      throw InvalidInput(shown + ": NUL byte in the ascii point data");
  }
}

std::string fieldList(const PcdHeader& h) {
  std::string s;
  for (const PcdField& f : h.fields) s += (s.empty() ? "" : " ") + f.name;
  // The names are the file's bytes: escaped and capped like every quoted input (a FIELDS line
  // of 1,800 bytes of control characters made a message over the readers' length contract,
  // found by fuzz_pcd 2026-12-25).
  return escapeInput(s, kMaxQuotedChars);
}

}  // namespace pcd_detail
}  // namespace spherecal
