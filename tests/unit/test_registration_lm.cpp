// SPDX-License-Identifier: BSD-3-Clause
// The rigid hand-eye solve's Levenberg-Marquardt (spherecal/registration/detail/hand_eye_lm.h):
// the analytic Jacobian of the whitened residual against central finite differences along
// applyStep's increment, and the normal equations against that Jacobian and the cost.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "spherecal/registration/detail/hand_eye_lm.h"
#include "support/hand_eye_synth.h"

namespace {

namespace detail = spherecal::detail;
using detail::Mat9;
using detail::Vec9;
using Jac = Eigen::Matrix<double, 3, 9>;
using SetupKind = spherecal::Setup;

struct Case {
  detail::Problem pb;
  detail::Rigid x;
  double scale = 1;  ///< |W| |u|: size of the whitened terms, for the rounding bound
  double w_max = 1;  ///< max |W_i|, 1/mm
};

/// A noisy synthetic problem, evaluated away from the truth (rotation off by ~1 deg, t and p
/// by ~1 mm) so that residuals are large and every Jacobian block matters.
Case makeCase(SetupKind setup, unsigned seed) {
  spherecal::test::SynthConfig cfg;
  cfg.setup = setup;
  cfg.n = 12;
  cfg.random_sides = true;
  const spherecal::test::SynthData s = spherecal::test::makeHandEye(cfg, seed);
  Case c;
  c.pb = detail::buildProblem(s.obs, s.true_sides, setup, 0.05);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  c.x.R = s.T_true.linear() *
          Eigen::AngleAxisd(0.02, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized())
              .toRotationMatrix();
  c.x.t = s.T_true.translation() + Eigen::Vector3d(n(rng), n(rng), n(rng));
  c.x.p = s.p_true + Eigen::Vector3d(n(rng), n(rng), n(rng));
  double w = 0, u = 0;
  for (int i = 0; i < c.pb.n; ++i) {
    w = std::max(w, c.pb.W[static_cast<std::size_t>(i)].norm());
    u = std::max(u, c.pb.b[static_cast<std::size_t>(i)].norm() + c.x.p.norm() + c.x.t.norm());
  }
  c.scale = w * u;
  c.w_max = w;
  return c;
}

Vec9 unit(int j, double h) {
  Vec9 d = Vec9::Zero();
  d(j) = h;
  return d;
}

// Central differences: truncation h^2 |r'''| / 6 and rounding eps |r| / h. Steps: 1e-6 rad
// (|r'''| ~ |W| |u| ~ 1e5 whitened units: 2e-8) and 1e-4 mm (r is linear in t and p:
// truncation 0, rounding ~1e-16 x 1e5 / 1e-4 = 1e-7); the bound is 10x the larger term.
constexpr double kStepRotation = 1e-6, kStepLinear = 1e-4;
double stepOf(int j) { return j < 3 ? kStepRotation : kStepLinear; }
double tolerance(const Case& c, int j) {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const double h = stepOf(j);
  const double truncation = j < 3 ? h * h * c.scale / 6 : 0.0;
  return 10 * std::max(truncation, eps * c.scale / h);
}

class HandEyeLm : public ::testing::TestWithParam<SetupKind> {};

TEST_P(HandEyeLm, JacobianMatchesFiniteDifferences) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Case c = makeCase(GetParam(), seed);
    for (int i = 0; i < c.pb.n; ++i) {
      Jac J;
      const Eigen::Vector3d r = detail::whitenedJacobian(c.pb, i, c.x, &J);
      // the same residual (whitened() multiplies by R^T unmaterialised: other rounding)
      EXPECT_LE((r - detail::whitened(c.pb, i, c.x)).norm(),
                64 * std::numeric_limits<double>::epsilon() * c.scale);
      for (int j = 0; j < 9; ++j) {
        SCOPED_TRACE("sample " + std::to_string(i) + ", unknown " + std::to_string(j));
        const double h = stepOf(j);
        const Eigen::Vector3d fd = (detail::whitened(c.pb, i, detail::applyStep(c.x, unit(j, h))) -
                                    detail::whitened(c.pb, i, detail::applyStep(c.x, unit(j, -h)))) /
                                   (2 * h);
        EXPECT_LE((J.col(j) - fd).norm(), tolerance(c, j)) << "analytic " << J.col(j).transpose()
                                                            << ", finite difference " << fd.transpose();
      }
    }
  }
}

TEST_P(HandEyeLm, NormalEquationsAreTheJacobiansAndTheCostGradient) {
  const Case c = makeCase(GetParam(), 7);
  std::vector<char> mask(static_cast<std::size_t>(c.pb.n), 1);
  mask[2] = 0;  // a masked sample takes no part
  for (const detail::Loss loss : {detail::Loss::Squared, detail::Loss::Cauchy}) {
    SCOPED_TRACE(loss == detail::Loss::Squared ? "squared" : "cauchy");
    const double k2 = 4.0;  // Cauchy constant^2, whitened units: residuals here are >> 2
    Mat9 H;
    Vec9 g;
    const double cost = detail::normalEquations(c.pb, mask, c.x, loss, k2, &H, &g);
    Mat9 H_ref = Mat9::Zero();
    Vec9 g_ref = Vec9::Zero();
    double cost_ref = 0;
    for (int i = 0; i < c.pb.n; ++i) {
      if (!mask[static_cast<std::size_t>(i)]) continue;
      Jac J;
      const Eigen::Vector3d r = detail::whitenedJacobian(c.pb, i, c.x, &J);
      const double s2 = r.squaredNorm();
      const bool sq = loss == detail::Loss::Squared;
      const double w = sq ? 1.0 : 1.0 / (1.0 + s2 / k2);  // rho'(s2): IRLS weight
      cost_ref += sq ? s2 : k2 * std::log1p(s2 / k2);
      H_ref += w * J.transpose() * J;
      g_ref += w * J.transpose() * r;
    }
    // Same sums in the same order: rounding of a few ulps of the largest term at most.
    constexpr double eps = std::numeric_limits<double>::epsilon();
    EXPECT_LE(std::abs(cost - cost_ref), 64 * eps * cost_ref);
    EXPECT_LE((H - H_ref).norm(), 64 * eps * H_ref.norm());
    EXPECT_LE((g - g_ref).norm(), 64 * eps * g_ref.norm());
    // The cost's gradient along the increment is 2 g (d rho(|r|^2) = 2 rho' J^T r). Central
    // differences of the cost: rounding of r is eps x scale, so of the cost 2 sum |r_i| eps
    // scale <= 2 sqrt(n cost) eps scale, over h; truncation (h / L)^2 of the derivative, L the
    // length over which it changes: 1 rad for rotations, for t and p the Cauchy kernel's
    // width k / |W| (the squared loss is exactly quadratic there: truncation 0).
    for (int j = 0; j < 9; ++j) {
      SCOPED_TRACE("unknown " + std::to_string(j));
      const double h = stepOf(j);
      const double cp = detail::normalEquations(c.pb, mask, detail::applyStep(c.x, unit(j, h)), loss, k2,
                                                nullptr, nullptr);
      const double cm = detail::normalEquations(c.pb, mask, detail::applyStep(c.x, unit(j, -h)), loss,
                                                k2, nullptr, nullptr);
      const double fd = (cp - cm) / (2 * h);
      const double rounding = 2 * std::sqrt(c.pb.n * cost_ref) * eps * c.scale / h;
      const double L = j < 3 ? 1.0 : std::sqrt(k2) / c.w_max;
      const double block = 2 * g.segment<3>(3 * (j / 3)).norm();
      const double tol = 10 * (rounding + (h / L) * (h / L) * block);
      EXPECT_NEAR(2 * g(j), fd, tol);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(BothSetups, HandEyeLm,
                         ::testing::Values(SetupKind::EyeToHand, SetupKind::EyeInHand),
                         [](const ::testing::TestParamInfo<SetupKind>& info) {
                           return info.param == SetupKind::EyeToHand ? std::string("EyeToHand")
                                                                     : std::string("EyeInHand");
                         });

}  // namespace
