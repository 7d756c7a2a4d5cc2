// SPDX-License-Identifier: BSD-3-Clause
// The solve's decisions on real measured centres. Reads
// experiment/experiment_0430/eye_calib_64.txt of github.com/Ssz990220/Kinematic_Param_Calibration
// (64 poses of an ABB IRB4600: per pose "k[x,y,z][qw,qx,qy,qz]" of the flange in mm, a line of
// joint angles, and "[cx, cy, cz]", the ball centre measured by a 3D camera), extracted from a
// git mirror (never committed; MIRROR and WORK as in bench/README.md, "Real data"):
//
//   git --git-dir=MIRROR show HEAD:experiment/experiment_0430/eye_calib_64.txt > WORK/eye_calib_64.txt
//   build/bin/realdata_centres WORK/eye_calib_64.txt
//
// The set states neither the setup nor the camera's length unit, so every hypothesis (setup
// eye-in-hand / eye-to-hand, centres in mm / cm / m) is solved with the library's rigid robust
// solve (method best, sphere centre estimated, noise model estimated) and held against the
// plausibility test; for the plausible ones: the robot noise and centre-noise scale the data
// ask for, the honest leave-one-out of every model and the guard's choice, and the same with
// the old fixed robot sigma (0.05 mm) and with the gate off.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/hand_eye_models.h"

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

std::vector<Pose> readSet(const char* path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(std::string(path) + ": cannot open");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    if (l.find('[') != std::string::npos) lines.push_back(l);
  std::vector<Pose> out;
  for (std::size_t i = 0; i + 2 < lines.size(); i += 3) {
    const std::vector<double> a = numbers(lines[i]), c = numbers(lines[i + 2]);
    if (a.size() != 8 || c.size() != 3)
      throw std::runtime_error(std::string(path) + ": pose " + std::to_string(i / 3 + 1) + ": unexpected layout");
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

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: realdata_centres eye_calib_64.txt\n";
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
  return 0;
}
