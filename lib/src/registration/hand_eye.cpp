// SPDX-License-Identifier: BSD-3-Clause
// Hand-eye solve from sphere centres (Liu 2021 eq. 1-2, 9-13), both setups: the public
// entry points. The pieces, and the model and noise model they share: hand_eye_solver.h.
#include "spherecal/registration/hand_eye.h"

#include <algorithm>

#include "hand_eye_solver.h"
#include "spherecal/error.h"

namespace spherecal {

HandEyeMethod parseHandEyeMethod(const std::string& name) {
  if (name == "paper-baseline") return HandEyeMethod::PaperBaseline;
  if (name == "paper") return HandEyeMethod::Paper;
  if (name == "best") return HandEyeMethod::Best;
  throw InvalidInput("unknown method '" + name + "', expected paper-baseline, paper or best");
}

std::string toString(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::PaperBaseline:
      return "paper-baseline";
    case HandEyeMethod::Paper:
      return "paper";
    case HandEyeMethod::Best:
      break;
  }
  return "best";
}

namespace detail {

Prepared prepare(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  Prepared pr;
  pr.noise = estimateNoise(obs, opt);
  pr.options = withRobotNoise(opt, pr.noise);
  pr.obs = withNoiseModel(obs, pr.noise);
  return pr;
}

HandEyeSolution solveMethod(const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt,
                            HandEyeMethod method, bool predict_only, const std::vector<Side>* sides,
                            const Eigen::Vector3d* closed_form_p, const Problem* problem) {
  HandEyeSolution sol;
  if (method == HandEyeMethod::Best)
    solveBest(obs, opt, sol, predict_only);
  else
    solvePaper(obs, opt, method, sol, sides, closed_form_p, predict_only, problem);
  return sol;
}

}  // namespace detail

HandEyeSolution solveHandEye(const AlignedVector<HandEyeObservation>& observations,
                             const HandEyeOptions& options) {
  detail::validate(observations, options);
  if (options.method != HandEyeMethod::Best) {
    HandEyeSolution sol = detail::solveMethod(observations, options, options.method, false);
    if (options.leave_one_out) detail::honestLeaveOneOut(observations, options, options.method, sol);
    return sol;
  }
  // The robot noise first (from the data unless given), then every solve with it: the
  // leave-one-out folds reuse the full set's estimate.
  const detail::Prepared pr = detail::prepare(observations, options);
  HandEyeSolution sol = detail::solveMethod(pr.obs, pr.options, HandEyeMethod::Best, false);
  if (pr.options.leave_one_out) detail::honestLeaveOneOut(pr.obs, pr.options, HandEyeMethod::Best, sol);
  sol.robot_noise = pr.noise;
  return sol;
}

double handEyeResidual(Setup setup, const ScannerTransform& transform,
                       const Eigen::Vector3d& sphere_center, const HandEyeObservation& obs) {
  auto one = [&](Side s) {
    const Eigen::Vector3d c = centerWithSide(obs, s);
    const Eigen::Vector3d mc = transform.apply(c);
    if (setup == Setup::EyeToHand) return (mc - obs.T_BE * sphere_center).norm();
    return (obs.T_BE * mc - sphere_center).norm();
  };
  if (obs.side == kSideAuto) return std::min(one(Side::Plus), one(Side::Minus));
  return one(obs.side);
}

}  // namespace spherecal
