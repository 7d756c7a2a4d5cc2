// SPDX-License-Identifier: BSD-3-Clause
// The solve's decisions on real measured centres. Reads
// experiment/experiment_0430/eye_calib_64.txt of github.com/Ssz990220/Kinematic_Param_Calibration
// (64 poses of an ABB IRB4600: per pose "k[x,y,z][qw,qx,qy,qz]" of the flange in mm, a line of
// joint angles, and "[cx, cy, cz]", the ball centre measured by a 3D camera), extracted from a
// git mirror (never committed; MIRROR and WORK as in bench/README.md, "Real data"):
//
//   build/bin/realdata_centres MIRROR [-o WORK/abb-centres]
//
// (or the extracted eye_calib_64.txt instead of MIRROR). With -o it is also the converter:
// WORK/abb-centres/dataset.yaml + poses.csv, a centres-only dataset (docs/formats.md,
// "Measured centres") of the plausible hypothesis, eye-in-hand in mm, for `spherecal calibrate`.
// Last, the honest leave-one-out over all 64 poses (each fold solved without its pose, the pose
// predicted) of calibrate() on that dataset (method best, model rigid) against the plain floor,
// unweighted SE(3) least squares with the sphere centre estimated (bench/accuracy/plain_pipeline.h).
//
// The set states neither the setup nor the camera's length unit, so every hypothesis (setup
// eye-in-hand / eye-to-hand, centres in mm / cm / m) is solved with the library's rigid robust
// solve (method best, sphere centre estimated, noise model estimated) and held against the
// plausibility test; for the plausible ones: the robot noise and centre-noise scale the data
// ask for, the honest leave-one-out of every model and the guard's choice, and the same with
// the old fixed robot sigma (0.05 mm) and with the gate off.
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../accuracy/plain_pipeline.h"
#include "loo_folds.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/io/dataset.h"
#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/registration/observation.h"

using namespace spherecal;

namespace {

struct Pose {
  Eigen::Isometry3d T_BE = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
};

std::vector<double> numbers(const std::string& s) {
  std::vector<double> v;
  static const std::regex num(R"([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)");
  for (std::sregex_iterator it(s.begin(), s.end(), num), end; it != end; ++it) v.push_back(std::stod(it->str()));
  return v;
}

constexpr const char* kSetPath = "experiment/experiment_0430/eye_calib_64.txt";

/// The set's text: `path` itself, or from a git mirror (a directory) at HEAD.
std::string readText(const std::string& path) {
  namespace fs = std::filesystem;
  std::string text;
  if (fs::is_directory(path)) {
    const std::string cmd = "git --git-dir='" + path + "' show HEAD:" + kSetPath;
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (!pipe) throw std::runtime_error(cmd + ": cannot run");
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) text.append(buf, n);
    if (::pclose(pipe) != 0) throw std::runtime_error(cmd + ": failed");
    return text;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<Pose> readSet(const std::string& path) {
  std::istringstream in(readText(path));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    if (l.find('[') != std::string::npos) lines.push_back(l);
  std::vector<Pose> out;
  for (std::size_t i = 0; i + 2 < lines.size(); i += 3) {
    const std::vector<double> a = numbers(lines[i]), c = numbers(lines[i + 2]);
    if (a.size() != 8 || c.size() != 3)
      throw std::runtime_error(path + ": pose " + std::to_string(i / 3 + 1) + ": unexpected layout");
    Pose p;  // a[0] is the pose number
    p.T_BE.translation() = Eigen::Vector3d(a[1], a[2], a[3]);
    p.T_BE.linear() = Eigen::Quaterniond(a[4], a[5], a[6], a[7]).normalized().toRotationMatrix();
    p.centre = Eigen::Vector3d(c[0], c[1], c[2]);
    out.push_back(p);
  }
  return out;
}

AlignedVector<HandEyeObservation> observations(const std::vector<Pose>& poses, double scale) {
  AlignedVector<HandEyeObservation> obs;
  for (const Pose& p : poses) {
    HandEyeObservation o;
    const Eigen::Vector3d c = scale * p.centre;
    o.x = c.x();
    o.z = c.z();
    o.d = std::abs(c.y());
    o.side = c.y() < 0 ? Side::Minus : Side::Plus;
    o.covariance = Eigen::Matrix3d::Identity() * 0.1 * 0.1;  // a start: the noise model scales it
    o.T_BE = p.T_BE;
    obs.push_back(o);
  }
  return obs;
}

/// The plausible hypothesis as a centres-only dataset: eye-in-hand, mm, one row per pose. The
/// set does not state its ball's radius; a centres-only solve never uses it, and the manifest's
/// required sphere.radius is written as kUnstatedRadiusMm.
constexpr double kUnstatedRadiusMm = 20;
Dataset centresDataset(const std::vector<Pose>& poses, const std::filesystem::path& manifest) {
  Dataset ds;
  ds.manifest_path = manifest;
  ds.setup = Setup::EyeInHand;
  ds.sphere_radius = kUnstatedRadiusMm;
  ds.sensor = SensorKind::Cloud;  // a 3D camera measured the centres
  ds.centres_only = true;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    DatasetSample s;
    s.scan = "pose " + std::to_string(i + 1);
    s.T_BE = poses[i].T_BE;
    s.centre = poses[i].centre;
    ds.samples.push_back(s);
  }
  return ds;
}

struct Summary {
  double mean = 0, median = 0, max = 0;
};
Summary summarise(std::vector<double> v) {
  Summary s;
  for (double x : v) s.mean += x / static_cast<double>(v.size()), s.max = std::max(s.max, x);
  std::sort(v.begin(), v.end());
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  return s;
}

/// Honest leave-one-out of calibrate() (best, model rigid) and of the plain floor on `ds`.
void leaveOneOut(const Dataset& ds) {
  const std::vector<double> e_best = bench::looCalibrateRigid(ds);
  const std::vector<double> e_plain = bench::looPlainEyeInHand(ds);
  const Summary b = summarise(e_best), p = summarise(e_plain);
  int better = 0;
  for (std::size_t k = 0; k < e_best.size(); ++k) better += e_best[k] < e_plain[k];
  std::printf("\nHonest leave-one-out over all %zu poses (mm):\n\n", ds.samples.size());
  std::printf("| solve | mean | median | max |\n|---|---|---|---|\n");
  std::printf("| calibrate (best, rigid) | %.3f | %.3f | %.3f |\n", b.mean, b.median, b.max);
  std::printf("| plain SE(3) least squares | %.3f | %.3f | %.3f |\n", p.mean, p.median, p.max);
  std::printf("\nbest / plain mean %.3f; best lower on %d of %zu folds\n", b.mean / p.mean, better, e_best.size());
}

}  // namespace

int main(int argc, char** argv) {
  std::string output;
  if (argc == 4 && std::string(argv[2]) == "-o") output = argv[3];
  if (argc != 2 && output.empty()) {
    std::cerr << "usage: realdata_centres MIRROR|eye_calib_64.txt [-o DIR]\n";
    return 2;
  }
  std::vector<Pose> poses;
  try {
    poses = readSet(argv[1]);
  } catch (const std::exception& e) {
    std::cerr << e.what() << '\n';
    return 2;
  }
  std::printf("%zu poses\n\n", poses.size());
  std::printf("| setup | centre unit | rms (mm) | plausible (chi2 / limit) | robot sigma (mm) | centre-noise scale | used |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  struct Hyp {
    Setup setup;
    double scale;
    const char* unit;
  };
  std::vector<Hyp> plausible;
  for (const Setup setup : {Setup::EyeInHand, Setup::EyeToHand})
    for (const auto& [scale, unit] : {std::pair<double, const char*>{1.0, "mm"}, {10.0, "cm"}, {1000.0, "m"}}) {
      const AlignedVector<HandEyeObservation> obs = observations(poses, scale);
      HandEyeOptions o;
      o.setup = setup;
      o.leave_one_out = false;
      try {
        const HandEyeSolution s = solveHandEye(obs, o);
        const PlausibilityTest t = testPlausibility(obs, s, setup, o.max_robot_sigma, 9);
        double sum = 0;
        int m = 0;
        for (std::size_t i = 0; i < s.residuals.size(); ++i)
          if (s.weights[i] > 0) sum += s.residuals[i] * s.residuals[i], ++m;
        std::printf("| %s | %s | %.3f | %s (%.1f / %.1f) | %.3f | %.3g | %d of %zu |\n", toString(setup).c_str(), unit,
                    std::sqrt(sum / std::max(m, 1)), t.plausible ? "yes" : "no", t.chi2, t.limit,
                    s.robot_noise->sigma_mm, s.robot_noise->profile_scale, m, obs.size());
        if (t.plausible) plausible.push_back({setup, scale, unit});
      } catch (const std::exception& e) {
        std::printf("| %s | %s | - | refused: %s | | | |\n", toString(setup).c_str(), unit, e.what());
      }
    }
  for (const Hyp& h : plausible) {
    std::printf("\n%s, centres in %s: honest leave-one-out per model (mm)\n\n", toString(h.setup).c_str(), h.unit);
    std::printf("| solve | rigid | rigid+scale | affine | chosen | robot sigma | used |\n|---|---|---|---|---|---|---|\n");
    const AlignedVector<HandEyeObservation> obs = observations(poses, h.scale);
    struct Variant {
      const char* name;
      bool estimate;
      double gate;
    };
    for (const Variant& v : {Variant{"default (noise estimated)", true, 4.03}, Variant{"robot sigma 0.05 fixed", false, 4.03},
                             Variant{"noise estimated, no gate", true, 1e9}}) {
      HandEyeOptions o;
      o.setup = h.setup;
      o.estimate_robot_sigma = v.estimate;
      o.outlier_gate = v.gate;
      try {
        const HandEyeModelSolution s = solveHandEyeModels(obs, o);
        auto loo = [&](HandEyeModel m) {
          for (const HandEyeModelScore& sc : s.scores)
            if (sc.model == m && sc.available) return sc.loo_mean;
          return std::numeric_limits<double>::quiet_NaN();
        };
        int used = 0;
        for (double w : s.solution.weights) used += w > 0;
        std::printf("| %s | %.3f | %.3f | %.3f | %s | %.3f | %d |\n", v.name, loo(HandEyeModel::Rigid),
                    loo(HandEyeModel::RigidScale), loo(HandEyeModel::Affine), toString(s.model).c_str(),
                    s.solution.robot_noise ? s.solution.robot_noise->sigma_mm : 0.0, used);
      } catch (const std::exception& e) {
        std::printf("| %s | refused: %s |\n", v.name, e.what());
      }
    }
  }
  try {
    const std::filesystem::path manifest =
        output.empty() ? std::filesystem::path("abb-centres.yaml") : std::filesystem::path(output) / "dataset.yaml";
    const Dataset ds = centresDataset(poses, manifest);
    if (!output.empty()) {
      std::filesystem::create_directories(output);
      writeDatasetFiles(ds, manifest, "poses.csv");
      std::printf("\nwrote %s (%zu measured centres, eye-in-hand, mm)\n", manifest.string().c_str(), ds.samples.size());
    }
    leaveOneOut(ds);
  } catch (const std::exception& e) {
    std::cerr << e.what() << '\n';
    return 1;
  }
  return 0;
}
