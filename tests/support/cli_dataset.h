// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// For CLI tests on bad input: a valid eye-to-hand dataset written to a folder (manifest,
// poses CSV, PCD arcs consistent with a known calibration) that a test breaks in one place,
// and the bad-input contract check (exit 2, one stderr line naming the culprit, no output).
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "support/temp_dir.h"
#include "spherecal/io/poses.h"
#include "spherecal/io/profile.h"

namespace spherecal::test {

namespace fs = std::filesystem;

using IoTempDir = TempDir;

inline std::string slurp(const fs::path& p) { return readText(p); }

inline void spit(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

inline std::string replaceOnce(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) throw std::logic_error("test bug: '" + from + "' not found");
  return text.replace(pos, from.size(), to);
}

inline std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

/// Runs the shell command `command` (the whole of it: binary and arguments) with `cwd` as
/// working directory; stdout and stderr are captured, stdin is empty.
inline CliResult runCommandIn(const fs::path& cwd, const std::string& command) {
  IoTempDir logs;
  const fs::path out = logs.path() / "out", err = logs.path() / "err";
  const std::string cmd = "cd " + shellQuote(cwd.string()) + " && " + command + " >" + shellQuote(out.string()) +
                          " 2>" + shellQuote(err.string()) + " </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

/// Runs `spherecal ARGS` with `cwd` as working directory.
inline CliResult runIn(const fs::path& cwd, const std::string& args) {
  return runCommandIn(cwd, shellQuote(SPHERECAL_BIN) + " " + args);
}

inline std::string fmt(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// A valid eye-to-hand dataset in `dir` (formats.md): sphere R = 15 mm at p_E on the flange,
/// scanner at a known T_BC; for sample i we pick the sphere centre c_i in the scanner frame
/// (|y| < R, +y side) and a flange rotation, and derive the flange position from
/// T_BC c_i = T_BE_i p_E. Each scan is ~200 points of the section circle's lit arc.
struct ValidDataset {
  static constexpr double kRadius = 15.0;
  static constexpr int kSamples = 12;
  fs::path dir;
  PoseConvention convention = PoseConvention::Quaternion;

  explicit ValidDataset(const fs::path& d, PoseConvention c = PoseConvention::Quaternion) : dir(d), convention(c) {
    fs::create_directories(dir / "scans");
    std::mt19937 rng(2021);
    std::uniform_real_distribution<double> ux(-12, 12), uy(3, 10), uz(180, 240), ua(-0.5, 0.5);
    const Eigen::Vector3d p_E(0, 0, 150);
    Eigen::Isometry3d T_BC = Eigen::Isometry3d::Identity();
    T_BC.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    T_BC.translation() = Eigen::Vector3d(800, -150, 400);

    std::string header = "scan,x,y,z";
    for (const std::string& col : rotationColumns(convention)) header += "," + col;
    std::string csv = header + "\n";
    for (int i = 0; i < kSamples; ++i) {
      const Eigen::Vector3d c(ux(rng), uy(rng), uz(rng));
      const Eigen::Matrix3d R = (Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(ua(rng), Eigen::Vector3d::UnitZ())).toRotationMatrix();
      const Eigen::Vector3d t = T_BC * c - R * p_E;
      char name[32];
      std::snprintf(name, sizeof name, "scans/%03d.pcd", i);
      csv += std::string(name) + "," + fmt(t.x()) + "," + fmt(t.y()) + "," + fmt(t.z());
      for (double v : rotationToValues(convention, R)) csv += "," + fmt(v);
      csv += "\n";
      writeProfile(arc(c), dir / name, PcdEncoding::Binary);
    }
    spit(dir / "poses.csv", csv);
    spit(dir / "dataset.yaml", manifest());
  }

  std::string manifest() const {
    return "spherecal_dataset: 1\n"
           "setup: eye-to-hand\n"
           "units: mm\n"
           "sphere:\n"
           "  radius: 15.0\n"
           "  center: [0.0, 0.0, 150.0]\n"
           "center_side: +y\n"
           "poses:\n"
           "  file: poses.csv\n"
           "  convention: " + toString(convention) + "\n";
  }

  /// The lit arc (facing the sensor at z = 0) of the section circle of centre c.
  static pcl::PointCloud<pcl::PointXYZ> arc(const Eigen::Vector3d& c) {
    const double r = std::sqrt(kRadius * kRadius - c.y() * c.y());
    pcl::PointCloud<pcl::PointXYZ> cloud;
    const int n = 200;
    const double kPi = 3.14159265358979323846;
    for (int k = 0; k < n; ++k) {
      const double t = kPi * (0.15 + 0.7 * k / (n - 1.0));
      cloud.push_back(pcl::PointXYZ(static_cast<float>(c.x() + r * std::cos(t)), 0.0f,
                                    static_cast<float>(c.z() - r * std::sin(t))));
    }
    return cloud;
  }

  /// Replace data row `row` (0-based, after the header) of the CSV by `text`.
  void setRow(int row, const std::string& text) const {
    std::istringstream in(slurp(dir / "poses.csv"));
    std::string line, out;
    for (int i = -1; std::getline(in, line); ++i) out += (i == row ? text : line) + "\n";
    spit(dir / "poses.csv", out);
  }
  std::vector<std::string> row(int r) const {
    std::istringstream in(slurp(dir / "poses.csv"));
    std::string line;
    for (int i = -1; std::getline(in, line); ++i)
      if (i == r) break;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    return cells;
  }
  static std::string join(const std::vector<std::string>& cells) {
    std::string s;
    for (const std::string& c : cells) s += (s.empty() ? "" : ",") + c;
    return s;
  }
};

/// Runs calibrate in the dataset folder on `manifest` (relative, as a user would) and checks
/// the bad-input contract: exit 2, one stderr line "spherecal: error: " containing every
/// one of `parts`, no result file (and no temporary left behind).
inline void expectRejected(const fs::path& dir, const std::vector<std::string>& parts,
                    const std::string& manifest = "dataset.yaml") {
  const CliResult r = runIn(dir, "calibrate " + shellQuote(manifest) + " -o out.result.yaml --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n');
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "stderr:\n" << r.err;
  EXPECT_THAT(r.err, ::testing::StartsWith("spherecal: error: "));
  for (const std::string& p : parts) EXPECT_THAT(r.err, ::testing::HasSubstr(p));
  EXPECT_FALSE(fs::exists(dir / "out.result.yaml"));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find("out.result.yaml"), std::string::npos) << e.path();
}

class CliIoErrors : public ::testing::Test {
protected:
  IoTempDir tmp_;
  ValidDataset ds_{tmp_.path()};
  void editManifest(const std::string& from, const std::string& to) const {
    spit(ds_.dir / "dataset.yaml", replaceOnce(ds_.manifest(), from, to));
  }
};

}  // namespace spherecal::test
