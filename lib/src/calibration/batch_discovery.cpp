// SPDX-License-Identifier: BSD-3-Clause
// Batch: finding the dataset manifests under a root, sharding them, and what is up to date.
#include "spherecal/calibration/batch.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/text.h"

namespace spherecal {
namespace fs = std::filesystem;

namespace {

bool hasYamlExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".yaml" || ext == ".yml";
}

/// `p` without a trailing separator, so lexically_relative works on "archive/".
fs::path withoutTrailingSeparator(const fs::path& p) {
  return p.has_filename() || !p.has_parent_path() ? p : p.parent_path();
}
}  // namespace

bool BatchShard::contains(const std::string& relative_path) const {
  return count <= 1 || fnv1a64(relative_path) % count == index - 1;
}

BatchShard parseShard(const std::string& text, const std::string& what) {
  const auto slash = text.find('/');
  auto bad = [&](const std::string& why) {
    return InvalidInput(what + " " + text + ": " + why + " (expected K/N with 1 <= K <= N, e.g. 2/8)");
  };
  if (slash == std::string::npos) throw bad("no '/'");
  auto parse = [&](const std::string& s) -> unsigned {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
      throw bad(quoteInput(s) + " is not a positive integer");
    return static_cast<unsigned>(std::stoul(s));
  };
  BatchShard shard;
  shard.index = parse(text.substr(0, slash));
  shard.count = parse(text.substr(slash + 1));
  if (shard.count == 0) throw bad("N must be at least 1");
  if (shard.index < 1 || shard.index > shard.count) throw bad("K out of range");
  return shard;
}

bool looksLikeDatasetManifest(const fs::path& path) {
  if (isDatasetManifest(path)) return true;
  // The first 64 KiB only, read as one block: getline read a whole first line, 300 MB of a
  // one-line YAML file beside the datasets (a hostile-input review), before the limit applied.
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string head(65536, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  for (std::size_t begin = 0; begin < head.size();) {
    std::size_t end = head.find('\n', begin);
    if (end == std::string::npos) end = head.size();
    if (head.compare(begin, 17, "spherecal_dataset") == 0) {
      const auto colon = head.find_first_not_of(" \t", begin + 17);
      if (colon != std::string::npos && colon < end && head[colon] == ':') return true;
    }
    begin = end + 1;
  }
  return false;
}

std::vector<BatchDataset> discoverDatasets(const fs::path& root, const fs::path& out,
                                           const BatchShard& shard) {
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    throw IoError(root.string() + ": not a directory (batch ROOT)");
  const fs::path base = withoutTrailingSeparator(root);
  const bool out_exists = fs::exists(out, ec);

  std::vector<BatchDataset> found;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
  if (ec) throw IoError(root.string() + ": cannot list: " + ec.message());
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) throw IoError(root.string() + ": cannot list: " + ec.message());
    const fs::directory_entry& entry = *it;
    std::error_code e2;
    if (entry.is_directory(e2) && !entry.is_symlink(e2)) {
      if (out_exists && fs::equivalent(entry.path(), out, e2)) {
        it.disable_recursion_pending();
      } else if (::access(entry.path().c_str(), R_OK | X_OK) != 0) {
        // skip_permission_denied would pass over it without a word: its datasets would vanish.
        const std::string reason = std::strerror(errno);
        it.disable_recursion_pending();
        const std::string rel = entry.path().lexically_relative(base).generic_string() + "/";
        if (!shard.contains(rel)) continue;
        BatchDataset d;
        d.relative = rel;
        d.manifest = entry.path();
        d.unreadable = "cannot list this folder (" + reason + "): the datasets in it, if any, are not processed";
        found.push_back(std::move(d));
      }
      continue;
    }
    if (!hasYamlExtension(entry.path()) || !entry.is_regular_file(e2)) continue;
    const std::string rel = entry.path().lexically_relative(base).generic_string();
    if (!shard.contains(rel)) continue;
    // A *.yaml that cannot be read may be a manifest: listed, its row fails with the reason.
    if (::access(entry.path().c_str(), R_OK) == 0 && !looksLikeDatasetManifest(entry.path())) continue;
    BatchDataset d;
    d.relative = rel;
    // Absolute: the result's `dataset:` names it so, and a later run from another folder
    // compares it so (a relative one was resolved against the new working directory, so
    // another archive at the same relative path passed for this one's results).
    d.manifest = fs::absolute(entry.path(), e2).lexically_normal();
    if (e2) d.manifest = entry.path();
    const fs::path rel_path(rel);
    d.result = out / rel_path.parent_path() / (rel_path.stem().string() + ".result.yaml");
    found.push_back(std::move(d));
  }
  std::sort(found.begin(), found.end(),
            [](const BatchDataset& a, const BatchDataset& b) { return a.relative < b.relative; });
  // Two manifests in one folder with one stem (x.yaml, x.yml) share a result path: the first in
  // path order keeps it, the others fail, as in one unsharded run. The other one may be in
  // another shard, so each folder holding a dataset of this shard is listed for its siblings
  // (one folder at a time: memory stays that of the datasets found).
  // The manifests are absolute: their siblings are named against the absolute ROOT (against a
  // relative one lexically_relative gave "", the message lost the other's name, and the order
  // was not path order).
  std::error_code e_abs;
  fs::path abs_base = fs::absolute(base, e_abs).lexically_normal();
  if (e_abs) abs_base = base;
  for (std::size_t first = 0; first < found.size();) {
    const fs::path dir = found[first].manifest.parent_path();
    std::size_t last = first;
    while (last < found.size() && found[last].manifest.parent_path() == dir) ++last;
    std::map<std::string, std::vector<fs::path>> by_stem;  // YAML files of `dir` by stem
    std::error_code e3;
    for (fs::directory_iterator sib(dir, e3); !e3 && sib != fs::directory_iterator(); sib.increment(e3)) {
      std::error_code e4;
      if (hasYamlExtension(sib->path()) && sib->is_regular_file(e4)) by_stem[sib->path().stem().string()].push_back(sib->path());
    }
    for (std::size_t k = first; k < last; ++k) {
      BatchDataset& d = found[k];
      if (!d.unreadable.empty()) continue;  // a folder: no result to share
      std::vector<fs::path>& group = by_stem[d.manifest.stem().string()];
      if (group.size() < 2) continue;
      std::sort(group.begin(), group.end(), [&](const fs::path& a, const fs::path& b) {
        return a.lexically_relative(abs_base).generic_string() < b.lexically_relative(abs_base).generic_string();
      });
      for (const fs::path& other : group) {
        if (other.filename() == d.manifest.filename()) break;  // d is the first manifest: it keeps the result
        if (!looksLikeDatasetManifest(other)) continue;
        d.collision = "result path " + d.result.string() + " is also the result of " +
                      other.lexically_relative(abs_base).generic_string() + " (rename one manifest)";
        break;
      }
    }
    first = last;
  }
  return found;
}

bool isResultUpToDate(const Dataset& dataset, const fs::path& result) {
  std::error_code ec;
  const fs::file_time_type t_result = fs::last_write_time(result, ec);
  if (ec) return false;
  auto older = [&](const fs::path& input) {
    std::error_code e;
    const fs::file_time_type t = fs::last_write_time(input, e);
    return !e && t < t_result;
  };
  if (!older(dataset.manifest_path) || !older(dataset.poses_path)) return false;
  if (dataset.centres_only) return true;  // its centres are in the poses CSV: no scans
  for (const DatasetSample& s : dataset.samples)
    if (!older(s.scan_path)) return false;
  return true;
}

std::size_t removeStaleTemporaries(const std::vector<BatchDataset>& datasets,
                                   const fs::path& summary) {
  std::map<fs::path, std::set<std::string>> prefixes;  // dir -> ".NAME.tmp." (temporaryPrefix)
  for (const BatchDataset& d : datasets) {
    if (d.result.empty()) continue;  // an unreadable folder's row: no result
    prefixes[d.result.parent_path()].insert(temporaryPrefix(d.result));
    // its row record's (batch.cpp, .NAME.row)
    prefixes[d.result.parent_path()].insert(temporaryPrefix(d.result.parent_path() / ("." + d.result.filename().string() + ".row")));
  }
  prefixes[summary.parent_path()].insert(temporaryPrefix(summary));
  std::size_t removed = 0;
  for (const auto& [dir, names] : prefixes) {
    std::error_code ec;
    fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec);
    if (ec) continue;  // not created yet: nothing stale
    for (; it != fs::directory_iterator(); it.increment(ec)) {
      if (ec) break;
      const std::string name = it->path().filename().string();
      if (name.empty() || name[0] != '.') continue;
      // One of our prefixes, whole (a stem holding ".tmp." itself, x.tmp.y.yaml, was missed
      // when the name was cut at its first ".tmp.").
      bool ours = false;
      for (const std::string& prefix : names) ours |= name.compare(0, prefix.size(), prefix) == 0;
      if (!ours) continue;
      std::error_code e2;
      if (fs::remove(it->path(), e2)) ++removed;
    }
  }
  return removed;
}
}  // namespace spherecal
