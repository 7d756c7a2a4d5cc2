// SPDX-License-Identifier: BSD-3-Clause
// Profiles as text: OpenCV FileStorage YAML/JSON and delimited columns, readers and writers.
#include "spherecal/cell_io/profile_text.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "spherecal/error.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/text.h"

namespace spherecal::cell_io {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string at(const std::string& shown, int line) { return shown + ":" + std::to_string(line) + ": "; }

/// Names from the file, joined for a message: escaped and capped (they are input).
std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return escapeInput(s);
}

/// Canonical column name, or empty when unknown.
std::string canonicalColumn(const std::string& name) {
  const std::string n = toLowerAscii(trimBlanks(name));
  if (n == "x" || n == "y" || n == "z" || n == "label" || n == "intensity" || n == "-") return n;
  if (n == "class") return "label";
  if (n == "i" || n == "luminance") return "intensity";
  return {};
}

/// Checks a list of names (x and z required, each at most once) and returns them canonical.
std::vector<std::string> checkFields(const std::vector<std::string>& names, const std::string& where) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const std::string& name : names) {
    const std::string c = canonicalColumn(name);
    if (c.empty())
      throw InvalidInput(where + "unknown column " + quoteInput(name) +
                         " (expected x, y, z, label, intensity, or - to skip a column)");
    if (c != "-" && !seen.insert(c).second) throw InvalidInput(where + "column " + quoteInput(c) + " named twice");
    out.push_back(c);
  }
  if (!seen.count("x") || !seen.count("z"))
    throw InvalidInput(where + "columns " + quoteInput(joined(names)) + " lack x or z (both are required)");
  return out;
}

/// Value of one field: a finite number within bounds, or NaN for an invalid point's "nan".
double value(const std::string& token, const std::string& where, const std::string& field) {
  double v = 0;
  bool not_finite = false;
  const std::string t = trimBlanks(token);
  if (t.empty()) throw InvalidInput(where + field + ": empty, expected a number");
  if (!parseDecimal(t, v, not_finite)) {
    if (not_finite && toLowerAscii(t).find("nan") != std::string::npos && field != "label") return kNaN;
    throw InvalidInput(where + field + ": " + quoteInput(t) + " is not " + (not_finite ? "finite" : "a number"));
  }
  if ((field == "x" || field == "y" || field == "z") && std::abs(v) > kMaxAbsLength)
    throw InvalidInput(where + field + ": " + t + " is absurd (|value| > " + formatShortest(kMaxAbsLength) + ")");
  if (field == "label" && (v != std::floor(v) || std::abs(v) > 1e9))
    throw InvalidInput(where + "label: " + quoteInput(t) + " is not an integer class");
  return v;
}

/// Appends one point given its values in `fields` order.
void addPoint(ProfileText& p, const std::vector<std::string>& fields, const std::vector<std::string>& tokens,
              const std::string& where, int line) {
  double x = kNaN, y = kNaN, z = kNaN, intensity = 0;
  long label = 0;
  bool has_y = false, has_i = false, has_l = false;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const std::string& f = fields[k];
    if (f == "-") continue;
    const double v = value(tokens[k], where, f);
    if (f == "x") x = v;
    if (f == "y") { y = v; has_y = true; }
    if (f == "z") z = v;
    if (f == "intensity") { intensity = v; has_i = true; }
    if (f == "label") { label = static_cast<long>(v); has_l = true; }
  }
  p.x.push_back(x);
  p.z.push_back(z);
  if (has_y) p.y.push_back(y);
  if (has_i) p.intensity.push_back(intensity);
  if (has_l) p.label.push_back(label);
  p.line.push_back(line);
}

/// A profile without points is no export; one whose every point is nan is a capture where the
/// sphere was not seen, kept (as its NaN points) so that calibrate rejects that sample with its
/// reason and the pairing of the others by index is kept (formats.md: not an error).
void checkNotEmpty(const ProfileText& p, const std::string& shown) {
  if (p.size() == 0) throw InvalidInput(shown + ": no points in the profile");
}

// --- OpenCV FileStorage --------------------------------------------------------------------

std::string scalarText(const YAML::Node& n) { return n.IsScalar() ? n.Scalar() : std::string(); }

std::vector<std::string> defaultFields(std::size_t per_point, const std::vector<std::string>& given,
                                       const std::string& where) {
  if (!given.empty()) {
    if (given.size() != per_point)
      throw InvalidInput(where + std::to_string(per_point) + " values per point, but " +
                         std::to_string(given.size()) + " fields named (" + joined(given) + ")");
    return checkFields(given, where);
  }
  if (per_point == 3) return {"x", "y", "z"};
  if (per_point == 2) return {"x", "z"};
  throw InvalidInput(where + std::to_string(per_point) + " values per point: name them (e.g. x,y,z,intensity)");
}

ProfileText openCv(const std::string& raw, const std::string& shown, const OpenCvOptions& options) {
  std::string text = raw;
  const std::string head = trimBlanks(text.substr(0, std::min<std::size_t>(text.size(), 64)));
  if (head.rfind("<?xml", 0) == 0 || head.rfind("<opencv_storage", 0) == 0)
    throw InvalidInput(shown + ":1: OpenCV XML FileStorage is not supported; save as YAML or JSON");
  if (text.rfind("%YAML", 0) == 0) text[0] = '#';  // OpenCV's "%YAML:1.0" is not YAML 1.2
  {
    int depth = 0;
    char quote = 0;
    for (std::size_t i = 0; i < text.size(); ++i) {
      const char c = text[i];
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '[' || c == '{') {
        if (++depth > kMaxNesting)
          throw InvalidInput(at(shown, lineOfOffset(text, i)) + "brackets nested deeper than " +
                             std::to_string(kMaxNesting) + ": not a profile");
      } else if (c == ']' || c == '}') {
        depth = std::max(0, depth - 1);
      } else if (c == '\n') {
        quote = 0;  // quotes do not span lines in OpenCV files
      }
    }
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(shown + (e.mark.is_null() ? "" : ":" + std::to_string(e.mark.line + 1)) +
                       ": YAML/JSON syntax error: " + escapeInput(e.msg));
  }
  if (!root.IsMap()) throw InvalidInput(shown + ": expected an OpenCV FileStorage map of keys (profile: [...])");
  // yaml-cpp keeps the first of two equal keys and reads one document: a second `profile:` or a
  // second document (`---`) would be dropped without a word.
  {
    std::set<std::string> seen;
    for (const auto& kv : root)
      if (kv.first.IsScalar() && !seen.insert(kv.first.Scalar()).second)
        throw InvalidInput(at(shown, kv.first.Mark().line + 1) + escapeInput(kv.first.Scalar(), kMaxQuotedChars) +
                           ": key given twice");
    const std::size_t documents = yamlDocumentCount(text);
    if (documents > 1)
      throw InvalidInput(shown + ": " + std::to_string(documents) + " YAML documents, expected one profile");
  }
  auto isPoints = [](const YAML::Node& n) { return (n.IsSequence() && n.size() > 0) || (n.IsMap() && n["data"]); };
  std::string key = options.key;
  if (key.empty()) {
    if (root["profile"]) {
      key = "profile";
    } else {
      std::vector<std::string> candidates, all;
      for (const auto& kv : root) {
        all.push_back(scalarText(kv.first));
        if (isPoints(kv.second)) candidates.push_back(scalarText(kv.first));
      }
      if (candidates.size() != 1)
        throw InvalidInput(shown + ": no 'profile' key and " + std::to_string(candidates.size()) +
                           " lists of numbers (keys: " + joined(all) + "); name the key (" + options.key_name + ")");
      key = candidates[0];
    }
  }
  const YAML::Node node = root[key];
  if (!node) throw InvalidInput(shown + ": no key " + quoteInput(key));
  const std::string key_text = escapeInput(key, kMaxQuotedChars);  // the key is input
  const std::string where = at(shown, node.Mark().line + 1) + key_text + ": ";
  ProfileText p;
  auto flat = [&](const YAML::Node& seq, std::size_t stride_hint) {
    const std::vector<std::string> fields =
        defaultFields(options.fields.empty() ? stride_hint : options.fields.size(), options.fields, where);
    const std::size_t stride = fields.size();
    if (seq.size() % stride != 0)
      throw InvalidInput(where + std::to_string(seq.size()) + " values, not a multiple of " +
                         std::to_string(stride) + " (" + joined(fields) + ")");
    std::vector<std::string> tokens(stride);
    for (std::size_t i = 0; i < seq.size(); i += stride) {
      for (std::size_t k = 0; k < stride; ++k) {
        const YAML::Node v = seq[i + k];
        if (!v.IsScalar())
          throw InvalidInput(at(shown, v.Mark().line + 1) + key_text + "[" + std::to_string(i + k) + "]: expected a number");
        tokens[k] = v.Scalar();
      }
      const int line = seq[i].Mark().line + 1;
      addPoint(p, fields, tokens, at(shown, line) + key_text + "[" + std::to_string(i / stride) + "].", line);
    }
  };
  if (node.IsSequence()) {
    if (node.size() == 0) throw InvalidInput(where + "empty list");
    if (node[0].IsSequence()) {  // [[x, y, z], ...]
      const std::vector<std::string> fields = defaultFields(node[0].size(), options.fields, where);
      std::vector<std::string> tokens(fields.size());
      for (std::size_t i = 0; i < node.size(); ++i) {
        const YAML::Node pt = node[i];
        const int line = pt.Mark().line + 1;
        const std::string w = at(shown, line) + key_text + "[" + std::to_string(i) + "]";
        if (!pt.IsSequence() || pt.size() != fields.size())
          throw InvalidInput(w + ": expected a point of " + std::to_string(fields.size()) + " numbers (" + joined(fields) + ")");
        for (std::size_t k = 0; k < fields.size(); ++k) {
          if (!pt[k].IsScalar()) throw InvalidInput(w + ": expected numbers");
          tokens[k] = pt[k].Scalar();
        }
        addPoint(p, fields, tokens, w + ".", line);
      }
    } else {
      flat(node, 3);
      // A flat list with no --fields reads as x, y, z triples. A profile's y is 0 (the laser
      // plane): a "y" that spreads like x and z means the list held something else (x, z
      // pairs whose count is a multiple of 3), which would otherwise be read without a word.
      if (options.fields.empty() && !p.y.empty() && ySpreadsOutOfPlane(p.x, p.y, p.z))
        throw InvalidInput(where + "read as x, y, z triples its y spreads like x or z, but a profile's y is 0: "
                           "if the list holds x, z pairs, give " + options.fields_name + " x,z");
    }
  } else if (node.IsMap() && node["data"]) {  // !!opencv-matrix {rows, cols, dt, data}
    auto count = [&](const char* k) -> std::size_t {
      const YAML::Node n = node[k];
      double v = 0;
      bool nf = false;
      if (!n || !n.IsScalar() || !parseDecimal(n.Scalar(), v, nf) || v < 1 || v != std::floor(v) || v > 1e8)
        throw InvalidInput(where + "opencv-matrix " + quoteInput(k) + " must be a positive integer");
      return static_cast<std::size_t>(v);
    };
    const std::size_t rows = count("rows"), cols = count("cols");
    const std::string dt = node["dt"] && node["dt"].IsScalar() ? node["dt"].Scalar() : "d";
    std::size_t channels = 1;
    if (!dt.empty() && std::isdigit(static_cast<unsigned char>(dt[0]))) channels = static_cast<std::size_t>(dt[0] - '0');
    if (channels < 1) throw InvalidInput(where + "opencv-matrix dt " + quoteInput(dt) + " has 0 channels");
    const YAML::Node data = node["data"];
    if (!data.IsSequence()) throw InvalidInput(where + "opencv-matrix 'data' must be a list of numbers");
    if (data.size() != rows * cols * channels)
      throw InvalidInput(where + "opencv-matrix data has " + std::to_string(data.size()) + " values, expected rows x cols x channels = " +
                         std::to_string(rows * cols * channels));
    if (channels > 1) flat(data, channels);
    else if (rows == 1 || cols == 1) flat(data, 3);
    else flat(data, cols);
  } else {
    throw InvalidInput(where + "expected a list of numbers or an opencv-matrix");
  }
  checkNotEmpty(p, shown);
  return p;
}

// --- delimited columns -----------------------------------------------------------------------

ProfileText columns(const std::string& text, const std::string& shown, const ColumnsOptions& options) {
  std::istringstream in(text);
  std::vector<std::string> fields;  // canonical names, once known
  if (!options.columns.empty()) fields = checkFields(options.columns, shown + ": " + options.columns_name + ": ");
  std::optional<Delimiter> delim = options.delimiter;
  bool first_data_line = true;
  ProfileText p;
  std::vector<std::string> tokens;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string t = trimBlanks(line);
    if (t.empty()) continue;
    const std::string where = at(shown, line_no);
    if (t[0] == '#' || t.rfind("//", 0) == 0) {
      // A comment naming the columns ("# x, z, label") is a header when nothing else names them.
      if (fields.empty() && first_data_line) {
        std::string body = t.substr(t[0] == '#' ? 1 : 2);
        for (char& c : body)
          if (c == ',' || c == ';' || c == '\t') c = ' ';
        std::istringstream words(body);
        std::vector<std::string> names;
        bool all_known = true;
        for (std::string w; words >> w;) {
          names.push_back(w);
          all_known = all_known && !canonicalColumn(w).empty() && canonicalColumn(w) != "-";
        }
        if (all_known && names.size() >= 2) {
          try {
            fields = checkFields(names, where);
          } catch (const InvalidInput&) {
            fields.clear();  // a comment after all
          }
        }
      }
      continue;
    }
    if (!delim) delim = detectDelimiter(t);
    if (!splitDelimited(line, *delim, tokens)) throw InvalidInput(where + "unterminated quoted field");
    if (first_data_line) {
      first_data_line = false;
      if (!allNumbers(tokens)) {  // a header row
        if (options.columns.empty()) fields = checkFields(tokens, where);
        else if (tokens.size() != fields.size())
          throw InvalidInput(where + "header has " + std::to_string(tokens.size()) + " columns, " + options.columns_name + " names " +
                             std::to_string(fields.size()));
        continue;
      }
      if (fields.empty()) {
        if (tokens.size() != 2)
          throw InvalidInput(where + std::to_string(tokens.size()) +
                             " columns and no header: name them (" + options.columns_name +
                             " x,y,z or x,z,label; - skips one)");
        fields = {"x", "z"};
      }
    }
    if (tokens.size() != fields.size())
      throw InvalidInput(where + std::to_string(tokens.size()) + " fields, expected " + std::to_string(fields.size()) +
                         " (" + joined(fields) + ")");
    addPoint(p, fields, tokens, where, line_no);
  }
  checkNotEmpty(p, shown);
  return p;
}

std::string nanOr(double v) { return std::isnan(v) ? ".Nan" : formatShortest(v); }

}  // namespace

ProfileTextFormat parseProfileTextFormat(const std::string& name, const std::string& what) {
  if (name == "auto") return ProfileTextFormat::Auto;
  if (name == "opencv") return ProfileTextFormat::OpenCv;
  if (name == "csv" || name == "columns") return ProfileTextFormat::Columns;
  throw InvalidInput(what + ": unknown profile format " + quoteInput(name) + ", expected auto, opencv or csv");
}

std::optional<ProfileTextFormat> profileTextFormatFromPath(const fs::path& path) {
  const std::string ext = toLowerAscii(path.extension().string());
  if (ext == ".yml" || ext == ".yaml" || ext == ".json") return ProfileTextFormat::OpenCv;
  if (ext == ".csv" || ext == ".txt" || ext == ".xyz" || ext == ".asc") return ProfileTextFormat::Columns;
  return std::nullopt;
}

ProfileText parseOpenCvProfile(const std::string& text, const std::string& shown, const OpenCvOptions& options) {
  return openCv(text, shown, options);
}

ProfileText parseColumnsProfile(const std::string& text, const std::string& shown, const ColumnsOptions& options) {
  return columns(text, shown, options);
}

ProfileText readProfileText(const fs::path& path, const ProfileTextOptions& options) {
  ProfileTextFormat format = options.format;
  if (format == ProfileTextFormat::Auto) {
    const std::optional<ProfileTextFormat> f = profileTextFormatFromPath(path);
    if (!f)
      throw InvalidInput(path.string() + ": cannot tell the profile format from the extension '" +
                         path.extension().string() + "' (.yml/.yaml/.json: opencv; .csv/.txt: csv); set it");
    format = *f;
  }
  const std::string text = readInputText(path, "profile");
  return format == ProfileTextFormat::OpenCv ? openCv(text, path.string(), options.opencv)
                                             : columns(text, path.string(), options.columns);
}

std::string formatOpenCvProfile(const ProfileText& p, const std::string& key, bool json) {
  std::ostringstream o;
  o << (json ? "{\n    \"" + key + "\": [" : "%YAML:1.0\n---\n" + key + ": [");
  for (std::size_t i = 0; i < p.size(); ++i) {
    o << (i ? ",\n    " : " ") << nanOr(p.x[i]) << ", " << (p.y.empty() ? std::string("0.") : nanOr(p.y[i]))
      << ", " << nanOr(p.z[i]);
  }
  o << (json ? " ]\n}\n" : " ]\n");
  return o.str();
}

std::string formatColumnsProfile(const ProfileText& p, const std::vector<std::string>& cols, char delimiter) {
  std::ostringstream o;
  for (std::size_t k = 0; k < cols.size(); ++k) o << (k ? std::string(1, delimiter) : "") << cols[k];
  o << '\n';
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (k) o << delimiter;
      const std::string& c = cols[k];
      if (c == "x") o << nanOr(p.x[i]);
      else if (c == "y") o << (p.y.empty() ? "0" : nanOr(p.y[i]));
      else if (c == "z") o << nanOr(p.z[i]);
      else if (c == "intensity") o << (p.intensity.empty() ? "0" : formatShortest(p.intensity[i]));
      else if (c == "label") o << (p.label.empty() ? 0 : p.label[i]);
      else SPHERECAL_ASSERT(false);
    }
    o << '\n';
  }
  return o.str();
}

}  // namespace spherecal::cell_io
