// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Dataset trees for the `spherecal batch` CLI tests (test_cli_batch*.cpp): small simulated
// datasets copied into a tree with good and broken ones, and helpers to read what the run left.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "spherecal/calibration/batch.h"
#include "spherecal/sim/simulator.h"
#include "support/run_cli.h"

namespace spherecal::test::batch {

namespace fs = std::filesystem;

inline void writeText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

/// Small simulated datasets (8 profiles of 200 points) so the suite stays fast. Simulated
/// once per preset and seed, then copied.
inline const fs::path& baseDataset(const std::string& preset, std::uint64_t seed) {
  static TempDir cache;
  static std::map<std::string, fs::path> made;
  const std::string key = preset + "-" + std::to_string(seed);
  auto it = made.find(key);
  if (it != made.end()) return it->second;
  spherecal::SimConfig config = spherecal::simPreset(preset);
  config.n_calibrate = 8;
  config.n_verify = 2;
  config.scanner.points = 200;
  const spherecal::SimulatedDataset sim = spherecal::simulate(config, seed);
  const fs::path dir = cache / key;
  spherecal::writeSimulatedDataset(sim, dir, spherecal::PoseConvention::Quaternion,
                                   spherecal::PcdEncoding::Binary);
  return made.emplace(key, dir).first->second;
}

/// Copy a simulated dataset to `dir` (manifest renamed to `manifest_name`).
inline fs::path addDataset(const fs::path& dir, const std::string& manifest_name = "dataset.yaml",
                    const std::string& preset = "clean", std::uint64_t seed = 1) {
  fs::create_directories(dir);
  fs::copy(baseDataset(preset, seed), dir, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  if (manifest_name != "dataset.yaml") fs::rename(dir / "dataset.yaml", dir / manifest_name);
  return dir / manifest_name;
}

/// Every data line of poses.csv gets the rotation of the first (pure translations).
inline void sameRotation(const fs::path& poses) {
  std::ifstream in(poses);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  in.close();
  const auto& header = rows.at(0);
  std::ofstream out(poses);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const bool rot = header[c] == "qw" || header[c] == "qx" || header[c] == "qy" || header[c] == "qz";
      out << (c ? "," : "") << (r > 1 && rot ? rows[1][c] : rows[r][c]);
    }
    out << '\n';
  }
}

/// Expected status and a fragment of the message, per dataset.
struct Expect {
  std::string status, message_part;
};

/// The tree of the issue: good datasets and each kind of bad input.
inline std::map<std::string, Expect> makeTree(const fs::path& root) {
  std::map<std::string, Expect> e;
  addDataset(root / "cell_a/2024-01");
  e["cell_a/2024-01/dataset.yaml"] = {"ok", ""};
  addDataset(root / "cell_a/2024-02", "session.yml", "clean", 2);
  e["cell_a/2024-02/session.yml"] = {"ok", ""};
  addDataset(root / "cell_b", "dataset.yaml", "eye-in-hand", 3);
  e["cell_b/dataset.yaml"] = {"ok", ""};
  addDataset(root / "top", "top.yaml", "clean", 4);
  e["top/top.yaml"] = {"ok", ""};

  // Broken YAML (still recognisable by its key): failed, not silently ignored.
  writeText(root / "broken/yaml/dataset.yaml", "spherecal_dataset: 1\nsetup: [eye-to-hand\n");
  e["broken/yaml/dataset.yaml"] = {"failed", "dataset.yaml"};
  // Unknown key.
  fs::path m = addDataset(root / "broken/unknown_key");
  std::ofstream(m, std::ios::app) << "colour: blue\n";
  e["broken/unknown_key/dataset.yaml"] = {"failed", "colour"};
  // Missing poses CSV.
  m = addDataset(root / "broken/missing_poses");
  fs::remove(m.parent_path() / "poses.csv");
  e["broken/missing_poses/dataset.yaml"] = {"failed", "poses.csv"};
  // A PCD that is not one.
  m = addDataset(root / "broken/bad_pcd");
  writeText(m.parent_path() / "scans/000.pcd", "this is not a point cloud\n");
  e["broken/bad_pcd/dataset.yaml"] = {"failed", "000.pcd"};
  // A missing scan.
  m = addDataset(root / "broken/missing_scan");
  fs::remove(m.parent_path() / "scans/001.pcd");
  e["broken/missing_scan/dataset.yaml"] = {"failed", "001.pcd"};
  // A bad CSV row.
  m = addDataset(root / "broken/bad_row");
  {
    std::string text = readText(m.parent_path() / "poses.csv");
    const auto second_line = text.find('\n') + 1;
    const auto comma = text.find(',', second_line);
    text.insert(comma + 1, "x");  // the x column becomes "x<number>"
    writeText(m.parent_path() / "poses.csv", text);
  }
  e["broken/bad_row/dataset.yaml"] = {"failed", "poses.csv:2"};
  // Degenerate poses: one rotation for all samples, sphere centre unknown.
  m = addDataset(root / "broken/degenerate");
  sameRotation(m.parent_path() / "poses.csv");
  e["broken/degenerate/dataset.yaml"] = {"failed", "dataset.yaml"};

  // Not datasets: other YAML files are ignored.
  writeText(root / "notes/other.yaml", "foo: 1\n");
  writeText(root / "notes/readme.txt", "spherecal_dataset: 1\n");
  return e;
}

inline std::size_t column(const spherecal::SummaryTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.header.size(); ++i)
    if (t.header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

/// dataset -> row, without the timing column.
inline std::map<std::string, std::vector<std::string>> rowsByDataset(const spherecal::SummaryTable& t) {
  const std::size_t elapsed = column(t, "elapsed_s");
  std::map<std::string, std::vector<std::string>> out;
  for (auto row : t.rows) {
    row.erase(row.begin() + static_cast<long>(elapsed));
    out[row[0]] = row;
  }
  return out;
}

inline std::vector<fs::path> filesUnder(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(e.path());
  }
  return out;
}

inline std::vector<fs::path> temporariesUnder(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path());
  return out;
}

inline std::map<std::string, Expect> makeGoodTree(const fs::path& root, int n) {
  std::map<std::string, Expect> e;
  for (int i = 0; i < n; ++i) {
    const std::string rel = "site" + std::to_string(i % 3) + "/run" + std::to_string(i);
    addDataset(root / rel, "dataset.yaml", i % 4 == 3 ? "eye-in-hand" : "clean", 1 + i % 3);
    e[rel + "/dataset.yaml"] = {"ok", ""};
  }
  return e;
}

}  // namespace spherecal::test::batch
