// SPDX-License-Identifier: BSD-3-Clause
// What a reported hand-eye solution adds to a prediction, for every configuration of the
// solver: the residuals with the gate's thresholds and reasons, and the covariance's inputs.
// Overview: hand_eye_solver.h.
#include <cmath>
#include <limits>
#include <string>

#include "hand_eye_solver.h"
#include "spherecal/geometry/section.h"

namespace spherecal::detail {

void reportGate(const Problem& pb, const RobustFit& f, double gate, bool predict_only, const std::string& model,
                HandEyeSolution& sol) {
  const std::string suffix = model.empty() ? ")" : ", model " + model + ")";
  for (int i = 0; i < pb.n; ++i) {
    const std::size_t si = static_cast<std::size_t>(i);
    const double e = residualMm(pb, i, f.x);
    sol.residuals.push_back(e);
    const bool in = f.inlier[si];
    sol.weights.push_back(in ? 1.0 : 0.0);
    if (predict_only) continue;
    const double s = f.s[si];
    sol.thresholds_mm.push_back(s > 0 ? gate * e / s : std::numeric_limits<double>::quiet_NaN());
    if (in) {
      sol.reasons.emplace_back();
    } else {
      const double thr_mm = s > 0 ? gate * e / s : 0;
      sol.reasons.push_back("residual " + formatFixed(e, 3) + " mm > threshold " + formatFixed(thr_mm, 3) + " mm (whitened " + formatFixed(s, 2) +
                            " > gate " + formatFixed(gate, 2) + suffix);
    }
  }
}

CovarianceInput covarianceInput(const Problem& pb, const std::vector<char>& mask, const Rigid& x,
                                const AlignedVector<HandEyeObservation>& obs, const HandEyeOptions& opt) {
  // The rigid model's 9 columns lose p's when it is given; with extras the columns are the
  // problem's unknowns already.
  const int k = pb.extra == Extra::None ? (pb.estimate_p ? 9 : 6) : pb.unknowns();
  CovarianceInput in;
  bool capped = false;
  for (int i = 0; i < pb.n; ++i) {
    const std::size_t si = static_cast<std::size_t>(i);
    if (!mask[si]) continue;
    if (pb.extra == Extra::None) {
      Jac9 J;
      in.r.push_back(whitenedJacobian(pb, i, x, &J));
      in.J.push_back(J.leftCols(k));
    } else {
      Eigen::MatrixXd J;
      in.r.push_back(whitenedJacobian(pb, i, x, &J));
      in.J.push_back(J);
      if (pb.extra == Extra::Radius) {
        // A section cannot tell R better than its own radius r does: a change of R by sigma_r
        // moves the model's d by (R / d) sigma_r, about d's own sd r sigma_r / d while that is
        // linear. Towards the equator sectionToSphereCenter floors d's sd at sqrt(2 N sigma_r)
        // (N: the radius the observation was made at), where R / d keeps growing; there the
        // map to the unknowns takes the slope at most floor / sigma_r, which meets the linear
        // one where the floor begins. The scales are still fitted through J itself, whose
        // residual maker is what the residuals are.
        const HandEyeObservation& o = obs[si];
        const double r = pb.r[si], R = x.radius, d2 = R * R - r * r;
        const double d = d2 > 0 ? std::sqrt(d2) : 0.0;  // the Jacobian's (depthAt)
        Eigen::MatrixXd Jm = J;
        if (o.sigma_r > 0 && o.sphere_radius > 0 && r > 0 && d > 0) {
          const double floor = sectionDepthFloor(o.sphere_radius, o.sigma_r);
          const bool floored = sectionDepthSd(r, o.d, o.sphere_radius, o.sigma_r) == floor;
          const double f = d * floor / (r * o.sigma_r);
          if (floored && f < 1) {
            Jm.col(pb.extraColumn()) *= f;
            capped = true;
          }
        }
        in.J_map.push_back(Jm);
      }
    }
    in.G.push_back(robotErrorGain(opt.setup, pb.W[si], x.R, obs[si].T_BE.linear()));
    in.T_BE.push_back(obs[si].T_BE);
    in.c.push_back(modelCentre(pb, i, x));
    in.W.push_back(pb.W[si]);
    in.r_section.push_back(obs[si].r);
    in.bow.push_back(obs[si].bow_response);
  }
  in.bow_prior = opt.bow_curvature_sd;
  if (!capped) in.J_map.clear();  // J maps as it is: the covariance as before, bit for bit
  return in;
}

}  // namespace spherecal::detail
